#!/usr/bin/env python3
"""What the scheduler does with lanecastd's and the load generator's threads, minute by minute,
beside a soak (bench/README.md): every 10 s it reads each thread's /proc/PID/task/TID/sched
(migrations between CPUs, voluntary and involuntary switches) and schedstat (time on a CPU, time
waiting on a run queue), and prints per minute and process: migrations/s, switches/s, and the
run-queue wait per switch (how long a woken thread waited for a CPU). If the wait or the
migrations climb through a run as the soak's p99 does, the scheduler's placement is what drifts.

  python3 bench/sched_by_minute.py [MINUTES=12]
"""
import glob
import re
import subprocess
import time

from drift_probes import arguments

PROCESSES = {"lanecastd": "service/lanecastd", "loadgen": "lanecast loadgen"}


def pid_of(pattern):
    out = subprocess.run(["pgrep", "-n", "-f", pattern], capture_output=True, text=True).stdout
    return out.strip() or None


def read_process(pid):
    """Sums over the process's threads: migrations, voluntary and involuntary switches, ns on a
    CPU, ns waiting on a run queue."""
    totals = [0, 0, 0, 0, 0]
    for task in glob.glob(f"/proc/{pid}/task/*"):
        try:
            sched = open(task + "/sched").read()
            run_ns, wait_ns, _ = map(int, open(task + "/schedstat").read().split())
        except OSError:
            continue  # the thread ended between the listing and the read
        for i, key in enumerate(("se.nr_migrations", "nr_voluntary_switches",
                                 "nr_involuntary_switches")):
            m = re.search(rf"^{re.escape(key)}\s*:\s*(\d+)", sched, re.M)
            totals[i] += int(m.group(1)) if m else 0
        totals[3] += run_ns
        totals[4] += wait_ns
    return totals


def main():
    (minutes,) = arguments(12)
    start = time.monotonic()
    samples = {name: [] for name in PROCESSES}  # (t, pid, totals)
    while time.monotonic() - start < minutes * 60:
        t = time.monotonic() - start
        for name, pattern in PROCESSES.items():
            pid = pid_of(pattern)
            if pid:
                samples[name].append((t, pid, read_process(pid)))
        time.sleep(10)
    print("minute  process    migrations/s  voluntary/s  involuntary/s  CPU (cores)  "
          "run-queue wait per switch (us)")
    for name, rows in samples.items():
        for a, b in zip(rows[0::6], rows[6::6]):  # a minute apart (every sixth sample)
            if a[1] != b[1]:
                continue  # another process of that name started in between
            dt = b[0] - a[0]
            d = [y - x for x, y in zip(a[2], b[2])]
            switches = d[1] + d[2]
            wait_us = d[4] / 1e3 / switches if switches else float("nan")
            print(f"{int(a[0] // 60) + 1:6d}  {name:9s}  {d[0] / dt:12.0f}  {d[1] / dt:11.0f}  "
                  f"{d[2] / dt:13.0f}  {d[3] / 1e9 / dt:11.2f}  {wait_us:12.1f}")


if __name__ == "__main__":
    main()
