#!/usr/bin/env bash
# Is a p99 that climbs through a long run the programs' state or the machine's? Four runs of
# `lanecast loadgen` at VEHICLES, each printed as per-minute p99 end to end / in lanecastd / in
# transit (medians of the seconds):
#   A: lanecastd and the load generator, A_S seconds;
#   B: a fresh load generator against the same lanecastd, B_S seconds;
#   C: both fresh, B_S seconds;
#   D: both fresh again after REST_S seconds of an idle machine, B_S seconds.
# State in lanecastd would fall back in C; in the load generator, in B; a machine that slows under
# sustained load and recovers at rest keeps C high and brings D down.
#   bash bench/restart_control.sh [BUILD_DIR] [VEHICLES] [A_S] [B_S] [REST_S]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build/release}
vehicles=${2:-2000}
a_s=${3:-360}
b_s=${4:-150}
rest_s=${5:-120}
source bench/load_env.sh
out=out/restart_control
rm -rf "$out" && mkdir -p "$out"
start_service() {
  "$build/service/lanecastd" --model models/cacc.json --domain "$domain" --http-port 0 \
    --log-level warn --service.precision=int8 > "$out/lanecastd-$1.log" 2>&1 &
  service=$!
  pids+=("$service")  # killed on exit (load_env.sh)
  sleep 1
}
stop_service() { kill "$service"; wait "$service" || true; }
run() {  # NAME SECONDS
  "$build/cli/lanecast" loadgen --vehicles "$vehicles" --duration "$2" --domain "$domain" \
    --json "$out/$1.json" > "$out/$1.log" 2>&1 || true  # a missed target is a figure here
  python3 - "$out/$1.json" "$1" <<'PY'
import json, statistics, sys
timeline = json.load(open(sys.argv[1]))["timeline"]
minutes = []
for m in range(0, 60):
    span = [x for x in timeline if m * 60 <= x["t_s"] < (m + 1) * 60]
    if len(span) < 20:
        continue
    def med(key):
        v = [x[key] for x in span if x[key] > 0.0]  # 0: no report that second
        return statistics.median(v) if v else float("nan")
    minutes.append(f"{med('p99_ms'):.2f}/{med('service_p99_ms'):.2f}/{med('transit_p99_ms'):.2f}")
print(f"{sys.argv[2]}: per-minute p99 end to end / in lanecastd / in transit, ms: "
      + ", ".join(minutes))
PY
}

echo "== restart control: $vehicles vehicles; A ${a_s} s, then B, C, D ${b_s} s each, ${rest_s} s idle before D"
start_service A
run A "$a_s"
run B "$b_s"
stop_service
start_service C
run C "$b_s"
stop_service
sleep "$rest_s"
start_service D
run D "$b_s"
stop_service
