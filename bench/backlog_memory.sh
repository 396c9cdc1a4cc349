#!/usr/bin/env bash
# What a backlog leaves in lanecastd's memory: 800 vehicles (ids for life), lanecastd stopped
# (SIGSTOP) for STALL_S at 60 s so that its input piles up, then served on for two minutes more.
# /metrics every 5 s: the vehicles held, the resident set, glibc's heap in use and free, and the
# heap in use less 5.4 KB per vehicle held (what a vehicle costs under id churn), so that the
# fleet's drift does not hide what the backlog left. TRIM_S is service.heap_trim_period_s: the
# period at which lanecastd frees the pools a backlog filled (0: never) and trims the heap.
#   bash bench/backlog_memory.sh [BUILD_DIR] [TRIM_S] [STALL_S] [EXTRA LANECASTD FLAGS...]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build/release}
trim_s=${2:-10}
stall_s=${3:-0.6}
shift $(($# < 3 ? $# : 3))
source bench/load_env.sh
out=out/backlog_memory
rm -rf "$out" && mkdir -p "$out"

"$build/service/lanecastd" --model models/cacc.json --domain "$domain" --http-port -1 \
  --log-level info --service.precision=int8 --service.heap_trim_period_s="$trim_s" "$@" \
  > "$out/lanecastd.log" 2>&1 &
service=$!
pids+=("$service")
sleep 1
metrics_url=$(metrics_url_from_log "$out/lanecastd.log")
"$build/cli/lanecast" loadgen --vehicles 800 --duration 200 --domain "$domain" > "$out/loadgen.log" 2>&1 &
loadgen=$!
pids+=("$loadgen")
echo "== backlog memory: 800 vehicles, lanecastd stopped for $stall_s s at 60 s, trim period $trim_s s"
for i in $(seq 0 44); do
  t=$((i * 5))
  curl -s "$metrics_url" | awk -v t="$t" '/^(process_resident_memory_bytes|lanecast_heap_in_use_bytes|lanecast_heap_free_bytes|lanecast_active_vehicles) / {
      printf "%s %s %s\n", t, $1, $2 }' >> "$out/metrics.txt" || true
  if [ "$t" = 60 ]; then
    kill -STOP "$service"; sleep "$stall_s"; kill -CONT "$service"
  fi
  sleep 5
done
wait "$loadgen" || true  # a stall loses intents: the load generator reports it and fails
tail -n 4 "$out/loadgen.log"

python3 - "$out/metrics.txt" <<'PY'
import collections, sys
rows = collections.defaultdict(dict)
for line in open(sys.argv[1]):
    t, name, value = line.split()
    rows[int(t)][name] = float(value)
print("t s, vehicles held, resident MiB / heap in use / heap free / in use less 5.4 KB per vehicle, MB")
for t in sorted(rows):
    r = rows[t]
    vehicles = r.get("lanecast_active_vehicles", 0.0)
    in_use = r.get("lanecast_heap_in_use_bytes", float("nan")) / 1e6
    print(f"{t:4d} {vehicles:5.0f}  {r.get('process_resident_memory_bytes', 0.0) / 2**20:5.1f} / "
          f"{in_use:5.2f} / {r.get('lanecast_heap_free_bytes', float('nan')) / 1e6:5.2f} / "
          f"{in_use - 0.0054 * vehicles:5.2f}" + ("   <- stopped after this scrape" if t == 60 else ""))
PY
