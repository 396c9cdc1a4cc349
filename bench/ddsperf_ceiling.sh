#!/usr/bin/env bash
# The Cyclone DDS message path's ceiling on this machine, for the load benchmarks to quote beside
# their figures: one-way throughput (ddsperf pub/sub, K256 samples of 256 bytes, 2000 keys,
# reliable, two processes) and the ping/pong round trip. Uses CYCLONEDDS_URI as set by the caller.
#   bash bench/ddsperf_ceiling.sh OUT_DIR
set -euo pipefail
out=${1:?usage: ddsperf_ceiling.sh OUT_DIR}
mkdir -p "$out"
echo "== ddsperf ceiling (K256 samples, 2000 keys, reliable, two processes)"
timeout 20 ddsperf -D 10 -T K256 -n 2000 sub >"$out/ddsperf-sub.txt" 2>&1 &
sleep 0.5
timeout 20 ddsperf -D 9 -T K256 -n 2000 pub >/dev/null 2>&1 || true
wait || true
grep -E "^\[[0-9]+\] [0-9.]+ +size" "$out/ddsperf-sub.txt" |
  awk '{for(i=1;i<=NF;i++) if($i=="rate") print $(i+1)}' | sort -n |
  awk '{a[NR]=$1} END {if (NR) print "  sub throughput, median of " NR " seconds: " a[int((NR+1)/2)]}' || true
grep -E " size .* rate" "$out/ddsperf-sub.txt" | tail -2 | sed 's/^/  /'
echo "== ddsperf round trip (ping/pong, K256)"
timeout 20 ddsperf -D 9 -T K256 pong >/dev/null 2>&1 &
sleep 0.5
timeout 20 ddsperf -D 8 -T K256 ping 25000Hz 2>&1 | grep -E " 50% " | tail -3 | sed 's/^/  /'
wait || true
