#!/usr/bin/env bash
# lanecastd under load on this machine: the DDS message path's ceiling (ddsperf, same run), then
# `lanecast loadgen` against lanecastd for a list of fleet sizes, with the service's default
# settings and on the BF16 and INT8 paths, and after each run lanecastd's latency by stage over that run
# (its /metrics, bench/stage_latency.py). The load source runs in its own process, everything on
# loopback. Figures go to bench/README.md by hand.
#   bash bench/service_load.sh [BUILD_DIR] [DURATION_S] [FLEETS...]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build/release}
duration=${2:-20}
shift 2 2>/dev/null || true
fleets=("$@")
[ ${#fleets[@]} -eq 0 ] && fleets=(500 1000 1500 2000)
source bench/load_env.sh
out=out/bench
mkdir -p "$out"

bash bench/ddsperf_ceiling.sh "$out"

for settings in "--workers 1" "" "--service.precision=bf16" "--service.precision=int8"; do
  echo "== lanecastd ${settings:-defaults (FP32, a worker per CPU)}"
  port=$((19000 + domain))
  "$build/service/lanecastd" --model models/cacc.json --domain "$domain" --http-port "$port" \
    --log-level warn $settings &
  service=$!
  sleep 0.5
  for n in "${fleets[@]}"; do
    name="${n}$(echo "$settings" | tr -c "a-z0-9" "-")"
    curl -sf "localhost:$port/metrics" > "$out/metrics-$name-before.txt" || true
    "$build/cli/lanecast" loadgen --vehicles "$n" --duration "$duration" --domain "$domain" \
      --json "$out/loadgen-$name.json" | grep -E "^(loadgen|  sent|  achieved|  publisher)" || true
    if curl -sf "localhost:$port/metrics" > "$out/metrics-$name.txt"; then
      python3 bench/stage_latency.py "$out/metrics-$name.txt" "$out/metrics-$name-before.txt" || true
    fi
  done
  kill -TERM "$service"
  wait "$service" || true
done
