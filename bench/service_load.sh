#!/usr/bin/env bash
# lanecastd under load on this machine: the DDS message path's ceiling (ddsperf, same run), then
# `lanecast loadgen` against lanecastd for a list of fleet sizes, with the service's default
# settings and with the BF16 path. The load source runs in its own process, everything on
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

for settings in "--workers 1" "" "--service.bf16=true"; do
  echo "== lanecastd ${settings:-defaults (FP32, a worker per core)}"
  "$build/service/lanecastd" --model models/cacc.json --domain "$domain" --http-port 0 \
    --log-level warn $settings &
  service=$!
  sleep 0.5
  for n in "${fleets[@]}"; do
    "$build/cli/lanecast" loadgen --vehicles "$n" --duration "$duration" --domain "$domain" \
      --json "$out/loadgen-${n}$(echo "$settings" | tr -c "a-z0-9" "-").json" | grep -E "^(loadgen|  sent|  achieved|  publisher)" || true
  done
  kill -TERM "$service"
  wait "$service" || true
done
