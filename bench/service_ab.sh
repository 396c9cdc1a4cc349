#!/usr/bin/env bash
# Two lanecastd builds (or one build with two sets of flags), alternated run by run under the same
# load, so that the machine's slow phases fall on both: PAIRS pairs of `lanecast loadgen` runs,
# each against a freshly started lanecastd. Keeps each run's loadgen report, /metrics and each
# lanecastd thread's CPU time (from /proc) in out/ab/, then prints bench/ab_summary.py's
# comparison: CPU per state received by thread (medians and per-pair ratios, also against
# Cyclone's receive thread, whose code neither side changes: the control for the machine's
# speed), p99 of every run, loss, shedding and deadline misses.
#   bash bench/service_ab.sh BUILD_A BUILD_B [PAIRS] [VEHICLES] [DURATION_S]
# Flags for lanecastd from A_FLAGS and B_FLAGS (FLAGS for both), e.g.
#   FLAGS=--service.precision=int8 bash bench/service_ab.sh /tmp/before/build build/release 10
# The load generator is BUILD_A's for both sides (LOADGEN=path to choose another). A_PREFIX and
# B_PREFIX run one side's lanecastd under a command (e.g. "taskset -c 1 chrt -f 1"),
# LOADGEN_PREFIX the load generator (e.g. "taskset -c 0"). A_MODEL and B_MODEL choose each side's
# model (default models/cacc.json).
set -euo pipefail
cd "$(dirname "$0")/.."
[ $# -ge 2 ] || { sed -n '2,15p' "$0"; exit 2; }
build_a=$1
build_b=$2
pairs=${3:-6}
vehicles=${4:-2000}
duration=${5:-20}
loadgen=${LOADGEN:-$build_a/cli/lanecast}
read -r -a loadgen_prefix <<< "${LOADGEN_PREFIX:-}"
for b in "$build_a" "$build_b"; do
  [ -x "$b/service/lanecastd" ] || { echo "service_ab: no $b/service/lanecastd" >&2; exit 2; }
done
source bench/load_env.sh
out=out/ab
rm -rf "$out" && mkdir -p "$out"
port=$((19500 + domain))

thread_cpu() {  # one line per thread: name and utime + stime in clock ticks
  for t in /proc/"$1"/task/*; do
    echo "$(tr ' ' '_' < "$t/comm") $(awk '{print $14 + $15}' "$t/stat")"
  done
}

run() {  # run NAME BUILD MODEL PREFIX FLAGS...
  local name=$1 build=$2 model=$3 prefix
  read -r -a prefix <<< "$4"
  shift 4
  "${prefix[@]}" "$build/service/lanecastd" --model "$model" --domain "$domain" --http-port "$port" \
    --log-level warn "$@" > "$out/$name.log" 2>&1 &
  local service=$!
  sleep 1
  thread_cpu "$service" > "$out/$name.cpu0"
  "${loadgen_prefix[@]}" "$loadgen" loadgen --vehicles "$vehicles" --duration "$duration" --domain "$domain" \
    --json "$out/$name.json" > "$out/$name.loadgen.txt" 2>&1 || true
  thread_cpu "$service" > "$out/$name.cpu1"
  curl -sf "localhost:$port/metrics" > "$out/$name.metrics" || true
  kill -TERM "$service"
  wait "$service" || true
  echo "  $name: $(grep -E '^  achieved' "$out/$name.loadgen.txt" | sed 's/^ *//')"
}

echo "== $pairs pairs, $vehicles vehicles, ${duration} s each: A = ${A_PREFIX:-}${A_PREFIX:+ }$build_a" \
  "${A_MODEL:-models/cacc.json} ${FLAGS:-} ${A_FLAGS:-}, B = ${B_PREFIX:-}${B_PREFIX:+ }$build_b" \
  "${B_MODEL:-models/cacc.json} ${FLAGS:-} ${B_FLAGS:-}" \
  "${LOADGEN_PREFIX:+, the load generator under $LOADGEN_PREFIX}"
for i in $(seq 1 "$pairs"); do
  # shellcheck disable=SC2086  # the flags are words
  run "$i.a" "$build_a" "${A_MODEL:-models/cacc.json}" "${A_PREFIX:-}" ${FLAGS:-} ${A_FLAGS:-}
  # shellcheck disable=SC2086
  run "$i.b" "$build_b" "${B_MODEL:-models/cacc.json}" "${B_PREFIX:-}" ${FLAGS:-} ${B_FLAGS:-}
done
python3 bench/ab_summary.py "$out" "$(getconf CLK_TCK)"
