#!/usr/bin/env bash
# The load test's headline figure: the highest fleet at 25 Hz that one lanecastd holds with
# p99 <= 5 ms (state written to intent received), zero loss, zero out-of-order intents and zero
# deadline misses counted by the service, found by `lanecast loadgen --sweep` (the fleet grows by
# STEP vehicles per round until a round misses a target), with the DDS path's ceiling (ddsperf)
# measured in the same run. With the service's defaults (FP32, batches of up to 64), with BF16 and
# with INT8 (service.precision).
#   bash bench/service_sweep.sh [BUILD_DIR] [START] [STEP] [DURATION_S] [MAX_P99_MS]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build/release}
start=${2:-300}
step=${3:-100}
duration=${4:-20}
max_p99=${5:-5}
source bench/load_env.sh
out=out/bench
mkdir -p "$out"

bash bench/ddsperf_ceiling.sh "$out"

for settings in "" "--service.precision=bf16" "--service.precision=int8"; do
  name=$(echo "${settings:-fp32}" | tr -c "a-z0-9" "-")
  echo "== lanecastd ${settings:-defaults (FP32, a worker per CPU)}: sweep from $start by $step"
  "$build/service/lanecastd" --model models/cacc.json --domain "$domain" --http-port 0 \
    --log-level warn $settings &
  service=$!
  sleep 0.5
  "$build/cli/lanecast" loadgen --vehicles "$start" --sweep --sweep-step "$step" \
    --duration "$duration" --domain "$domain" --max-p99-ms "$max_p99" \
    --json "$out/sweep-$name.json" | grep -E "^(loadgen|  sent|  achieved|  publisher)" || true
  kill -TERM "$service"
  wait "$service" || true
done
