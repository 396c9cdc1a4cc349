#!/usr/bin/env bash
# A against B: two lanecastd builds (or one build with two sets of flags or loads), alternated run
# by run under the same load so that the machine's slow phases fall on both: PAIRS pairs of
# `lanecast loadgen` runs, each against a freshly started lanecastd. Keeps each run's loadgen
# report, /metrics, each lanecastd thread's CPU time (from /proc) and the time its stop took in
# out/ab/, then prints bench/lib/ab_summary.py's comparison: CPU per state received by thread
# (medians and per-pair ratios, also against Cyclone's receive thread, whose code neither side
# changes: the control for the machine's speed), p99, loss, shedding, deadline misses, ids refused,
# the stop's time, and what the options below add.
#   bash bench/ab.sh BUILD_A BUILD_B [PAIRS] [VEHICLES] [DURATION_S]
# Each side:  A_FLAGS / B_FLAGS (FLAGS for both) lanecastd's flags; A_MODEL / B_MODEL its model
#             (models/cacc.json); A_LOADGEN_FLAGS / B_LOADGEN_FLAGS (LOADGEN_FLAGS for both) the
#             load generator's (e.g. a flood of new ids: --flood-ids-per-s 25000); A_PREFIX /
#             B_PREFIX a command lanecastd runs under (e.g. "taskset -c 1").
# The load:   LOADGEN the load generator (BUILD_A's), LOADGEN_PREFIX a command it runs under;
#             A_LOADGEN / B_LOADGEN one per side (each build's own, where their intent types differ).
# Faults:     PAUSE_MS: stop (SIGSTOP) PAUSE_TARGET (service, loadgen or both) for PAUSE_MS every
#             PAUSE_EVERY_S seconds (5), the first after PAUSE_EVERY_S; A_PAUSE_MS / B_PAUSE_MS for
#             one side only (e.g. what a backlog leaves in memory, against a run without).
#             STOP_DURING_LOAD=N: the stop's SIGTERM comes 0.6 s after a new model file, while it
#             loads beside N busy loops (model loads run at background priority).
# Readers:    FASTDDS=best-effort|reliable: a Fast DDS reader (clients/examples, FASTDDS_PROFILE or
#             deploy/fastdds/loopback.xml) beside the load generator; the count it received.
# Memory:     MEMORY=1: lanecastd's resident set and heap in use every 0.5 s, and AFTER_S seconds
#             of idling after the load (a heap trim period: 12, with --service.heap_trim_period_s=10).
# e.g.  FLAGS=--service.precision=int8 bash bench/ab.sh /tmp/before/build build/release 10
set -euo pipefail
cd "$(dirname "$0")/.."
[ $# -ge 2 ] || { sed -n '2,26p' "$0"; exit 2; }
build_a=$1
build_b=$2
pairs=${3:-6}
vehicles=${4:-2000}
duration=${5:-20}
loadgen=${LOADGEN:-$build_a/cli/lanecast}
read -r -a loadgen_prefix <<< "${LOADGEN_PREFIX:-}"
for b in "$build_a" "$build_b"; do
  [ -x "$b/service/lanecastd" ] || { echo "ab: no $b/service/lanecastd" >&2; exit 2; }
done
source bench/lib/load_env.sh
out=out/ab
rm -rf "$out" && mkdir -p "$out"
port=$((19500 + domain))
if [ -n "${FASTDDS:-}" ]; then
  fastdds=$build_a/clients/examples/intent_subscriber_fastdds
  [ -x "$fastdds" ] || { echo "ab: no $fastdds (needs libfastrtps-dev, fastddsgen)" >&2; exit 2; }
  export FASTRTPS_DEFAULT_PROFILES_FILE="${FASTDDS_PROFILE:-$PWD/deploy/fastdds/loopback.xml}"
fi

thread_cpu() {  # one line per thread: name and utime + stime in clock ticks
  for t in /proc/"$1"/task/*; do
    echo "$(tr ' ' '_' < "$t/comm") $(awk '{print $14 + $15}' "$t/stat")"
  done
}

# Stops PIDS for PAUSE_MS every PAUSE_EVERY_S while the load generator runs; the count in FILE.
pauses() {  # pauses FILE LOADGEN_PID PAUSE_MS PIDS...
  local file=$1 loadgen_pid=$2 pause_ms=$3 n=0
  shift 3
  sleep "${PAUSE_EVERY_S:-5}"
  while kill -0 "$loadgen_pid" 2>/dev/null; do
    kill -STOP "$@"
    sleep "$(awk -v ms="$pause_ms" 'BEGIN { printf "%.3f", ms / 1000 }')"
    kill -CONT "$@"
    n=$((n + 1))
    echo "$n" > "$file"
    sleep "${PAUSE_EVERY_S:-5}"
  done
}

memory() {  # memory FILE URL: resident set and heap in use every 0.5 s, until killed
  while :; do
    curl -sf "$2" | awk -v t="$EPOCHREALTIME" \
      '/^(process_resident_memory_bytes|lanecast_heap_in_use_bytes) / { print t, $1, $2 }' >> "$1" || true
    sleep 0.5
  done
}

# SIGTERM, and the milliseconds to the exit in FILE; with STOP_DURING_LOAD, during a model load
# beside busy loops.
stop_service() {  # stop_service FILE PID MODEL_DIR
  local file=$1 pid=$2 models=$3 busy=()
  if [ -n "${STOP_DURING_LOAD:-}" ]; then
    for _ in $(seq 1 "$STOP_DURING_LOAD"); do timeout 60 sh -c 'while :; do :; done' & busy+=($!); done
    sleep 0.5
    cp models/acc.json "$models/.next.tmp" && mv "$models/.next.tmp" "$models/z-next.json"
    sleep 0.6
  fi
  local start=$EPOCHREALTIME
  kill -TERM "$pid"
  wait "$pid" || true
  awk -v a="$start" -v b="$EPOCHREALTIME" 'BEGIN { printf "%.0f\n", 1e3 * (b - a) }' > "$file"
  for p in "${busy[@]}"; do kill "$p" 2>/dev/null || true; done
}

run() {  # run NAME BUILD MODEL PREFIX LOADGEN_FLAGS PAUSE_MS FLAGS...
  local name=$1 build=$2 model=$3 prefix loadgen_flags pause_ms=$6
  read -r -a prefix <<< "$4"
  read -r -a loadgen_flags <<< "$5"
  shift 6
  local models="$out/$name.models"
  mkdir -p "$models" && cp "$model" "$models/model.json"
  "${prefix[@]}" "$build/service/lanecastd" --model "$models" --domain "$domain" --http-port "$port" \
    --log-level info "$@" > "$out/$name.log" 2>&1 &
  local service=$! helpers=() reader="" pausing=""
  pids+=("$service")
  for _ in $(seq 100); do curl -sf "localhost:$port/healthz" > /dev/null && break; sleep 0.1; done
  [ "${MEMORY:-0}" = 1 ] && { memory "$out/$name.memory" "http://localhost:$port/metrics" & helpers+=($!); }
  if [ -n "${FASTDDS:-}" ]; then
    "$fastdds" --domain "$domain" --seconds $((duration + 120)) --reliability "$FASTDDS" \
      > "$out/$name.fastdds" 2>&1 &
    reader=$!
    for _ in $(seq 100); do grep -q "writers matched" "$out/$name.fastdds" && break; sleep 0.1; done
  fi
  thread_cpu "$service" > "$out/$name.cpu0"
  local generator=$loadgen
  case $name in
    *.a) generator=${A_LOADGEN:-$loadgen} ;;
    *.b) generator=${B_LOADGEN:-$loadgen} ;;
  esac
  "${loadgen_prefix[@]}" "$generator" loadgen --vehicles "$vehicles" --duration "$duration" \
    --domain "$domain" "${loadgen_flags[@]}" --json "$out/$name.json" > "$out/$name.loadgen.txt" 2>&1 &
  local load=$!
  if [ -n "$pause_ms" ]; then
    local victims=$service
    [ "${PAUSE_TARGET:-service}" = loadgen ] && victims=$load
    [ "${PAUSE_TARGET:-service}" = both ] && victims="$service $load"
    # shellcheck disable=SC2086  # one or two pids
    pauses "$out/$name.pauses" "$load" "$pause_ms" $victims &
    pausing=$!
  fi
  wait "$load" || true
  # The pauses end by themselves after the load (killed, one could leave a process stopped).
  [ -n "$pausing" ] && { wait "$pausing" || true; kill -CONT "$service" 2>/dev/null || true; }
  thread_cpu "$service" > "$out/$name.cpu1"
  [ "${MEMORY:-0}" = 1 ] && sleep "${AFTER_S:-12}"
  curl -sf "localhost:$port/metrics" > "$out/$name.metrics" || true
  # The Fast DDS reader gets 2 s for what is still in flight, then prints what it received.
  [ -n "$reader" ] && { sleep 2; kill -INT "$reader" 2>/dev/null || true; wait "$reader" || true; }
  for h in "${helpers[@]}"; do kill "$h" 2>/dev/null || true; wait "$h" 2>/dev/null || true; done
  stop_service "$out/$name.stop_ms" "$service" "$models"
  echo "  $name: $(grep -E '^  achieved' "$out/$name.loadgen.txt" | sed 's/^ *//')"
}

a_pause=${A_PAUSE_MS:-${PAUSE_MS:-}}
b_pause=${B_PAUSE_MS:-${PAUSE_MS:-}}
pausing=$a_pause$b_pause
echo "== $pairs pairs, $vehicles vehicles, ${duration} s each: A = ${A_PREFIX:-}${A_PREFIX:+ }$build_a" \
  "${A_MODEL:-models/cacc.json} ${FLAGS:-} ${A_FLAGS:-} ${LOADGEN_FLAGS:-} ${A_LOADGEN_FLAGS:-}," \
  "B = ${B_PREFIX:-}${B_PREFIX:+ }$build_b ${B_MODEL:-models/cacc.json} ${FLAGS:-} ${B_FLAGS:-}" \
  "${LOADGEN_FLAGS:-} ${B_LOADGEN_FLAGS:-}${LOADGEN_PREFIX:+, the load generator under $LOADGEN_PREFIX}" \
  "${pausing:+, ${PAUSE_TARGET:-service} stopped every ${PAUSE_EVERY_S:-5} s for A ${a_pause:-0} ms, B ${b_pause:-0} ms}" \
  "${STOP_DURING_LOAD:+, each stop during a model load beside $STOP_DURING_LOAD busy loops}" \
  "${FASTDDS:+, a $FASTDDS Fast DDS reader beside}"
for i in $(seq 1 "$pairs"); do
  # shellcheck disable=SC2086  # the flags are words
  run "$i.a" "$build_a" "${A_MODEL:-models/cacc.json}" "${A_PREFIX:-}" \
    "${LOADGEN_FLAGS:-} ${A_LOADGEN_FLAGS:-}" "$a_pause" ${FLAGS:-} ${A_FLAGS:-}
  # shellcheck disable=SC2086
  run "$i.b" "$build_b" "${B_MODEL:-models/cacc.json}" "${B_PREFIX:-}" \
    "${LOADGEN_FLAGS:-} ${B_LOADGEN_FLAGS:-}" "$b_pause" ${FLAGS:-} ${B_FLAGS:-}
done
python3 bench/lib/ab_summary.py "$out" "$(getconf CLK_TCK)"
