#!/usr/bin/env python3
"""Does this machine slow down under sustained load by itself? One process per vCPU repeats a fixed
unit of pure computation for MINUTES and times each on the wall clock; printed per minute: the
median wall time of a unit on each vCPU, against the first minute. No DDS, no lanecast: if these
climb as the service's p99 does over a run (bench/README.md), the climb is the machine's.

  python3 bench/machine_drift.py [MINUTES] [PROCESSES]
"""
import multiprocessing
import os
import statistics
import time

from drift_probes import arguments


def unit():
    x = 0
    for i in range(200_000):
        x = (x * 31 + i) & 0xFFFFFFFF
    return x


def worker(cpu, seconds, queue):
    os.sched_setaffinity(0, {cpu})
    end = time.monotonic() + seconds
    start = time.monotonic()
    times = []
    while time.monotonic() < end:
        t = time.perf_counter()
        unit()
        times.append((time.monotonic() - start, time.perf_counter() - t))
    queue.put((cpu, times))


def main():
    minutes, processes = arguments(10, os.cpu_count())
    cpus = sorted(os.sched_getaffinity(0))[:processes]
    queue = multiprocessing.Queue()
    procs = [multiprocessing.Process(target=worker, args=(c, minutes * 60, queue)) for c in cpus]
    for p in procs:
        p.start()
    results = dict(queue.get() for _ in procs)
    for p in procs:
        p.join()
    print(f"machine drift: {len(cpus)} processes, a fixed unit's median wall time per minute, ms")
    first = {}
    for m in range(minutes):
        cells = []
        for c in cpus:
            v = [d for t, d in results[c] if m * 60 <= t < (m + 1) * 60]
            med = statistics.median(v) * 1e3 if v else float("nan")
            first.setdefault(c, med)
            cells.append(f"vCPU {c} {med:.2f} ({100 * (med / first[c] - 1):+.0f}%)")
        print(f"  minute {m}: " + ", ".join(cells))


if __name__ == "__main__":
    main()
