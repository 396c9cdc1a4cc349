#!/usr/bin/env bash
# What a short pause costs: lanecastd under `lanecast loadgen`, stopped (SIGSTOP) for PAUSE_MS
# every EVERY_S seconds (or the load generator, TARGET=loadgen, or both as a pause of the whole
# machine would, TARGET=both), then continued. After the pause
# the states written meanwhile (or the load generator's late frames) arrive back to back, so each
# ego's windows come closer together than a frame period. Runs alternate two sets of lanecastd
# flags, A_FLAGS and B_FLAGS (FLAGS for both), so the machine's phases fall on both, and prints
# per run what the load generator received, lost (shed, or later than its 200 ms) and its p99.
#   bash bench/pause_catchup.sh [PAIRS] [VEHICLES] [DURATION_S]
# e.g. (superseding always against the default, service.supersede_backlog_ms=100):
#   A_FLAGS=--service.supersede_backlog_ms=0 FLAGS=--service.precision=int8 bash bench/pause_catchup.sh 4
set -euo pipefail
cd "$(dirname "$0")/.."
pairs=${1:-4}
vehicles=${2:-2000}
duration=${3:-30}
pause_ms=${PAUSE_MS:-100}
every_s=${EVERY_S:-5}
target=${TARGET:-service}
build=${BUILD:-build/release}
source bench/load_env.sh
out=out/pause
rm -rf "$out" && mkdir -p "$out"
port=$((19600 + domain))

run() {  # run NAME FLAGS...
  local name=$1
  shift
  "$build/service/lanecastd" --model models/cacc.json --domain "$domain" --http-port "$port" \
    --log-level warn "$@" > "$out/$name.log" 2>&1 &
  local service=$!
  sleep 1
  "$build/cli/lanecast" loadgen --vehicles "$vehicles" --duration "$duration" --domain "$domain" \
    --json "$out/$name.json" > "$out/$name.loadgen.txt" 2>&1 &
  local loadgen=$!
  local victims=$service
  [ "$target" = loadgen ] && victims=$loadgen
  [ "$target" = both ] && victims="$service $loadgen"
  # The load generator warms up for a few seconds first; the pauses fall in the measured period.
  sleep "$every_s"
  local pauses=0
  while kill -0 "$loadgen" 2> /dev/null; do
    # shellcheck disable=SC2086  # one or two pids
    kill -STOP $victims
    sleep "$(awk -v ms="$pause_ms" 'BEGIN { printf "%.3f", ms / 1000 }')"
    # shellcheck disable=SC2086
    kill -CONT $victims
    pauses=$((pauses + 1))
    sleep "$every_s"
  done
  wait "$loadgen" || true
  curl -sf "localhost:$port/metrics" > "$out/$name.metrics" || true
  kill -TERM "$service"
  wait "$service" || true
  python3 - "$out/$name.json" "$name" "$pauses" << 'EOF'
import json, sys
r = json.load(open(sys.argv[1]))
lat = r["latency_ms"]
print(f"  {sys.argv[2]}: {sys.argv[3]} pauses; {r['predicted']:,} of {r['expected']:,} received in "
      f"time, {r['lost']:,} lost ({r['late']:,} late, {r['service_superseded']:,} shed by lanecastd), "
      f"p99 {lat['p99']:.2f} ms, max {lat['max']:.1f} ms, "
      f"deadline misses {r['service_deadline_missed']}")
EOF
}

echo "== $pairs pairs, $vehicles vehicles, ${duration} s each, $target stopped for ${pause_ms} ms" \
  "every ${every_s} s: A = ${FLAGS:-} ${A_FLAGS:-}, B = ${FLAGS:-} ${B_FLAGS:-}"
for i in $(seq 1 "$pairs"); do
  # shellcheck disable=SC2086  # the flags are words
  run "$i.a" ${FLAGS:-} ${A_FLAGS:-}
  # shellcheck disable=SC2086
  run "$i.b" ${FLAGS:-} ${B_FLAGS:-}
done
