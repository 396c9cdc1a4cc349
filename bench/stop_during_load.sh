#!/usr/bin/env bash
# How long lanecastd takes to stop when SIGTERM comes in the middle of a model load on a saturated
# host. Model loads run at background priority (nice 10, service/ops/scheduling.hpp): beside BUSY
# busy loops at nice 0 on this 2-core VM, a ~40 ms load takes a second or more of wall time.
# Each of RUNS runs starts lanecastd on a model directory, starts the busy loops, renames a new
# model into the directory (the load begins after the watcher's 200 ms debounce), sends SIGTERM
# DELAY_S later, and times the exit.
# Prints, per run, the wall time from SIGTERM to exit, lanecastd's own "stopped in" figure, and
# whether the stop cancelled the load, waited for it, or came after it (with the time from the
# rename to the swap when there was one); then the median exit time. A long DELAY_S (10) times
# loads to the end instead.
# CONTROL=1: the same without the new model file (the stop's own time beside the busy loops).
#   bash bench/stop_during_load.sh [BUILD_DIR] [BUSY=3] [RUNS=5] [DELAY_S=0.6]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build/release}
busy=${2:-3}
runs=${3:-5}
delay_s=${4:-0.6}
source bench/load_env.sh
out=out/stop_during_load
rm -rf "$out" && mkdir -p "$out/models"

echo "== SIGTERM ${delay_s} s after a new model file, beside $busy busy loops: $runs runs"
for run in $(seq 1 "$runs"); do
  rm -f "$out"/models/*.json
  cp models/cacc.json "$out/models/a.json"
  log="$out/lanecastd.$run.log"
  "$build/service/lanecastd" --model "$out/models" --domain "$domain" --http-port -1 \
    --log-level info > "$log" 2>&1 &
  service=$!
  pids=("$service")
  for _ in $(seq 1 100); do grep -q "' up:" "$log" && break; sleep 0.1; done
  for _ in $(seq 1 "$busy"); do
    timeout 60 sh -c 'while :; do :; done' &
    pids+=("$!")
  done
  sleep 0.5
  if [ "${CONTROL:-0}" != 1 ]; then
    cp models/acc.json "$out/models/.b.json.tmp" && mv "$out/models/.b.json.tmp" "$out/models/b.json"
  fi
  renamed=$EPOCHREALTIME
  sleep "$delay_s"
  start=$EPOCHREALTIME
  kill -TERM "$service"
  rc=0
  wait "$service" || rc=$?
  end=$EPOCHREALTIME
  for p in "${pids[@]:1}"; do kill "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  outcome=$(awk '/SIGTERM: stopping/ { term = 1 }
    /model load cancelled/ { o = "the load was cancelled" }
    /swapped in model/ { o = term ? "the stop waited for the load (swapped in)" : "the load was done before SIGTERM" }
    END { print o ? o : "no load seen" }' "$log")
  stopped=$(sed -n 's/.*lanecastd stopped in \([0-9]*\) ms.*/\1/p' "$log")
  # The log's wall-clock stamp of the swap, less the rename: how long the load took.
  swapped_at=$(sed -n 's/^\([0-9-]* [0-9:.]*\) info  swapped in model.*/\1/p' "$log")
  load=""
  if [ -n "$swapped_at" ]; then
    load=$(awk -v a="$renamed" -v b="$(date -u -d "$swapped_at" +%s.%N)" \
      'BEGIN { printf ", the swap %.0f ms after the rename", 1e3 * (b - a) }')
  fi
  awk -v a="$start" -v b="$end" -v r="$run" -v s="${stopped:-?}" -v o="$outcome$load" -v rc="$rc" \
    'BEGIN { printf "run %d: exit %.0f ms after SIGTERM (rc %s), stopped in %s ms, %s\n", r, 1e3 * (b - a), rc, s, o }' |
    tee -a "$out/runs.txt"
done
sort -t' ' -k4 -n "$out/runs.txt" | awk '{ ms[NR] = $4 } END {
  printf "median exit after SIGTERM: %.0f ms over %d runs\n", (NR % 2) ? ms[(NR + 1) / 2] : (ms[NR / 2] + ms[NR / 2 + 1]) / 2, NR }'
