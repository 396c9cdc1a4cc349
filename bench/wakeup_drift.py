#!/usr/bin/env python3
"""Does this machine's wake-up latency climb under sustained load by itself? LOAD processes, no
lanecast and no DDS, each busy for DUTY of every 10 ms (about LOAD x DUTY cores, in bursts like a
service's) for MINUTES, then REST minutes idle. Throughout, every 10 s: `perf bench sched pipe`
(two threads waking each other through a pipe, 20,000 round trips: microseconds per round trip)
and 2,000 sleeps of 1 ms timed on the wall clock (how late a sleeping thread wakes, p50 and p99).
Printed per minute: the medians of those probes. If they climb through the loaded minutes as
lanecastd's p99 does over a run (bench/README.md) and fall back at rest, the climb is the machine's.

  python3 bench/wakeup_drift.py [MINUTES=10] [REST=3] [LOAD=2] [DUTY=0.65]
"""
import multiprocessing
import re
import subprocess
import time

from drift_probes import arguments, print_by_minute, probe_by_minute


def busy(duty, stop_at):
    period = 0.010
    while time.monotonic() < stop_at:
        start = time.monotonic()
        while time.monotonic() - start < duty * period:
            pass
        time.sleep(max(0.0, period - (time.monotonic() - start)))


def pipe_us_per_round_trip():
    out = subprocess.run(["perf", "bench", "sched", "pipe", "-l", "20000"], capture_output=True,
                         text=True, check=True).stdout
    return float(re.search(r"([0-9.]+) usecs/op", out).group(1))


def sleep_lateness_us(count=2000):
    late = []
    for _ in range(count):
        t = time.perf_counter()
        time.sleep(0.001)
        late.append((time.perf_counter() - t - 0.001) * 1e6)
    late.sort()
    return late[len(late) // 2], late[int(len(late) * 0.99)]


def main():
    minutes, rest, load, duty = arguments(10, 3, 2, 0.65)
    print(f"== wake-up drift: {load} processes busy {duty:.0%} of every 10 ms for {minutes} min, "
          f"then {rest} min idle; probes every 10 s")
    start = time.monotonic()
    stop_load = start + minutes * 60
    loaders = [multiprocessing.Process(target=busy, args=(duty, stop_load)) for _ in range(load)]
    for p in loaders:
        p.start()
    by_minute = probe_by_minute(start, stop_load + rest * 60,
                                lambda: (pipe_us_per_round_trip(), *sleep_lateness_us()))
    for p in loaders:
        p.join()
    print_by_minute(by_minute, minutes, [("pipe round trip us", 2, True),
                                         ("1 ms sleep late by us: p50", 1, False),
                                         ("p99", 1, True)])


if __name__ == "__main__":
    main()
