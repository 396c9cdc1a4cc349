#!/usr/bin/env python3
"""Compares the alternated runs bench/service_ab.sh left in DIR (N.a, N.b for each pair N): each
lanecastd thread's CPU per state received (the threads of a kind summed: lc-worker-* as
"workers"), as medians and as the median of the per-pair ratios B/A, and again after dividing by
the ratio of Cyclone's receive thread (recvUC), which neither side changes: the control for the
machine's speed, which drifts between runs. Then the p99 of every run, how many met 5 ms, loss,
shedding and deadline misses.

  python3 bench/ab_summary.py out/ab [CLK_TCK]
"""
import collections
import json
import re
import statistics
import sys
from pathlib import Path


def thread_cpu(path):
    ticks = collections.Counter()
    for line in path.read_text().splitlines():
        name, value = line.rsplit(None, 1)
        kind = "workers" if name.startswith("lc-worker") else name
        ticks[kind] += int(value)
    return ticks


def samples_received(metrics):
    m = re.search(r"^lanecast_samples_received_total (\S+)$", metrics, re.M)
    return float(m.group(1)) if m else 0.0


def load(directory, name, clk_tck):
    report = json.loads((directory / f"{name}.json").read_text())
    samples = samples_received((directory / f"{name}.metrics").read_text())
    before = thread_cpu(directory / f"{name}.cpu0")
    after = thread_cpu(directory / f"{name}.cpu1")
    us = {k: (after[k] - before[k]) / clk_tck / samples * 1e6 for k in after} if samples else {}
    us["lanecastd"] = sum(v for v in us.values())
    return report, us


def main():
    directory = Path(sys.argv[1])
    clk_tck = float(sys.argv[2]) if len(sys.argv) > 2 else 100.0
    pairs = []
    for a in sorted(directory.glob("*.a.json"), key=lambda p: int(p.name.split(".")[0])):
        n = a.name.split(".")[0]
        if not (directory / f"{n}.b.json").exists():
            continue
        try:
            pairs.append((load(directory, f"{n}.a", clk_tck), load(directory, f"{n}.b", clk_tck)))
        except (OSError, ValueError, KeyError) as e:
            print(f"pair {n} left out: {e}")
    if not pairs:
        sys.exit("ab_summary: no complete pair in " + str(directory))
    med = statistics.median
    print(f"{len(pairs)} pairs; CPU per state received (us), median of A, of B, of the ratios B/A")
    control = [b[1].get("recvUC", 0) / a[1]["recvUC"] for a, b in pairs if a[1].get("recvUC")]
    kinds = [k for k in ("lc-ingest", "workers", "recvUC", "tev", "lanecastd") if k in pairs[0][0][1]]
    for k in kinds:
        ratios = [b[1][k] / a[1][k] for a, b in pairs if a[1].get(k) and k in b[1]]
        line = (f"  {k:<10} A {med(a[1][k] for a, _ in pairs):6.2f}  B {med(b[1][k] for _, b in pairs):6.2f}"
                f"  B/A {med(ratios):.3f} ({min(ratios):.2f}-{max(ratios):.2f})")
        if k != "recvUC" and len(control) == len(ratios):
            line += f"  against recvUC {med(r / c for r, c in zip(ratios, control)):.3f}"
        print(line)
    for side, i in (("A", 0), ("B", 1)):
        p99 = sorted(p[i][0]["latency_ms"]["p99"] for p in pairs)
        reports = [p[i][0] for p in pairs]
        print(f"  {side} p99 (ms): " + ", ".join(f"{x:.2f}" for x in p99) +
              f"; within 5 ms {sum(x <= 5.0 for x in p99)} of {len(p99)}, median {med(p99):.2f};"
              f" lost {sum(r['lost'] for r in reports)}, shed {sum(r['service_superseded'] for r in reports)},"
              f" deadline misses {sum(r['service_deadline_missed'] for r in reports)}")


if __name__ == "__main__":
    main()
