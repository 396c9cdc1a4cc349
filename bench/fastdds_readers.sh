#!/usr/bin/env bash
# A Fast DDS reader beside a Cyclone one under load: lanecastd serves a `lanecast loadgen` fleet
# while `lanecast monitor` (Cyclone DDS) and clients/examples/fastdds/intent_subscriber_fastdds
# (Fast DDS, deploy/fastdds/loopback.xml) read every intent on loopback. Prints what lanecastd
# published and what each reader received.
#   bash bench/fastdds_readers.sh [BUILD_DIR] [VEHICLES] [DURATION_S]
# Flags for lanecastd from FLAGS (default: the paper's CACC model on the INT8 path); the Fast DDS
# reader's reliability from RELIABILITY (best-effort, the default, or reliable); more loadgen
# flags from LOADGEN_FLAGS (e.g. --rate 15); another Fast DDS profile from FASTDDS_PROFILE (e.g. a
# larger receiveBufferSize, with net.core.rmem_max raised to allow it).
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build/release}
vehicles=${2:-2000}
duration=${3:-20}
subscriber=$build/clients/examples/intent_subscriber_fastdds
[ -x "$subscriber" ] || { echo "fastdds_readers: no $subscriber (needs libfastrtps-dev, fastddsgen)" >&2; exit 2; }
source bench/load_env.sh
export FASTRTPS_DEFAULT_PROFILES_FILE="${FASTDDS_PROFILE:-$PWD/deploy/fastdds/loopback.xml}"
out=out/fastdds_readers
mkdir -p "$out"
port=$((19600 + domain))

# shellcheck disable=SC2086  # the flags are words
"$build/service/lanecastd" --model models/cacc.json --domain "$domain" --http-port "$port" \
  --log-level warn ${FLAGS:---service.precision=int8} > "$out/lanecastd.log" 2>&1 &
pids+=($!)
for _ in $(seq 100); do curl -sf "localhost:$port/healthz" >/dev/null && break; sleep 0.1; done
"$build/cli/lanecast" monitor --domain "$domain" --duration $((duration + 30)) --idle-exit 4 --quiet \
  --json "$out/monitor.json" > "$out/monitor.log" 2>&1 &
monitor=$!
"$subscriber" --domain "$domain" --seconds $((duration + 60)) --reliability "${RELIABILITY:-best-effort}" \
  > "$out/fastdds.log" 2>&1 &
fastdds=$!
pids+=("$monitor" "$fastdds")
for _ in $(seq 100); do grep -q "writers matched" "$out/fastdds.log" && break; sleep 0.1; done
# shellcheck disable=SC2086  # the flags are words
"$build/cli/lanecast" loadgen --vehicles "$vehicles" --duration "$duration" --domain "$domain" \
  ${LOADGEN_FLAGS:-} --json "$out/loadgen.json" > "$out/loadgen.log" 2>&1 || true
wait "$monitor" || true
published=$(curl -sf "localhost:$port/metrics" | awk '$1 == "lanecast_intents_published_total" {print $2}')
kill -INT "$fastdds" && wait "$fastdds" || true
grep -E "^  (sent|achieved)" "$out/loadgen.log" || true
echo "lanecastd published: $published"
echo "Cyclone monitor:     $(python3 -c "import json; print(json.load(open('$out/monitor.json'))['intents'])") intents"
echo "Fast DDS reader:     $(grep '^received:' "$out/fastdds.log")"
