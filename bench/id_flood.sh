#!/usr/bin/env bash
# A flood of new vehicle ids beside a known fleet: lanecastd (its defaults and the default model)
# serves a load generator's fleet while the same process writes new ids that send one state each
# and fall silent into the fleet's segment (`lanecast loadgen --flood-ids-per-s`). Three runs, each
# against a fresh lanecastd: the fleet alone (control), a burst flood, and a slow trickle of
# silent newcomers. For each: the fleet's lost intents and p99, the service's deadline misses,
# the ids it refused for the budget (session.new_vehicles_per_s) and its memory before, at the
# peak and after (a heap trim period after the load: 10 s here, 60 s by default). Figures go to
# bench/README.md by hand. SERVICE_FLAGS="--key=value ...": more flags for lanecastd.
#   bash bench/id_flood.sh [BUILD_DIR] [FLEET] [FLOOD_IDS_PER_S] [FLOOD_S]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build/release}
fleet=${2:-300}
flood_rate=${3:-25000}
flood_s=${4:-2}
source bench/load_env.sh
out=out/id_flood
mkdir -p "$out"
read -r -a service_flags <<< "${SERVICE_FLAGS:-}"

run() {  # name, loadgen flags...
  local name=$1
  shift
  "$build/service/lanecastd" --domain "$domain" --http-port -1 --log-level info \
    --log.reject_log_period_ms=10000 --service.heap_trim_period_s=10 "${service_flags[@]}" \
    >"$out/$name-lanecastd.log" 2>&1 &
  local service=$!
  pids+=("$service")
  for _ in $(seq 100); do grep -q " up: " "$out/$name-lanecastd.log" && break; sleep 0.1; done
  local url
  url=$(metrics_url_from_log "$out/$name-lanecastd.log")
  # The service's memory and vehicles every 0.5 s, for the peak and what is given back.
  (while kill -0 "$service" 2>/dev/null; do
     curl -sf "$url" | awk -v t="$(date +%s.%N)" '/^(process_resident_memory_bytes|lanecast_active_vehicles) /{printf "%s %s %s\n", t, $1, $2}'
     sleep 0.5
   done) >"$out/$name-memory.txt" &
  local sampler=$!
  "$build/cli/lanecast" loadgen --vehicles "$fleet" --duration 40 --warmup 3 --domain "$domain" \
    "$@" --json "$out/$name.json" >"$out/$name-loadgen.log" || true
  sleep 12  # a vehicle timeout (2 s) and a heap trim (every 10 s here; 60 s by default) after it
  curl -sf "$url" >"$out/$name-metrics.txt" || true
  kill -TERM "$service"
  wait "$service" || true
  kill "$sampler" 2>/dev/null || true
}

run control
run burst --flood-ids-per-s "$flood_rate" --flood-start 10 --flood-duration "$flood_s"
run trickle --flood-ids-per-s 25 --flood-start 5 --flood-duration 30

python3 - "$out" <<'EOF'
import json, sys
out = sys.argv[1]
def metric(name, key):
    for line in open(f"{out}/{name}-metrics.txt"):
        if line.startswith(key + " "):
            return float(line.split()[1])
    return float("nan")
print(f"{'run':8} {'sent':>7} {'flood':>7} {'lost':>5} {'misses':>6} {'p50 ms':>7} {'p99 ms':>7} "
      f"{'refused':>8} {'newcomer':>8} {'vehicles':>8} {'MB start':>8} {'MB peak':>8} {'MB end':>7}")
control_p99 = None
for name in ("control", "burst", "trickle"):
    r = json.load(open(f"{out}/{name}.json"))
    mem = [l.split() for l in open(f"{out}/{name}-memory.txt")]
    rss = [float(v) / 2**20 for _, k, v in mem if k == "process_resident_memory_bytes"]
    veh = [float(v) for _, k, v in mem if k == "lanecast_active_vehicles"]
    refused = metric(name, 'lanecast_samples_rejected_total{reason="admission"}')
    newcomer = metric(name, "lanecast_steps_without_newcomers_total")
    p99 = r["latency_ms"]["p99"]
    control_p99 = control_p99 or p99
    print(f"{name:8} {r['sent']:7d} {r['flood_sent']:7d} {r['lost']:5d} "
          f"{r['service_deadline_missed']:6d} {r['latency_ms']['p50']:7.2f} {p99:7.2f} "
          f"{refused:8.0f} {newcomer:8.0f} {max(veh or [0]):8.0f} {rss[0] if rss else 0:8.1f} "
          f"{max(rss or [0]):8.1f} {rss[-1] if rss else 0:7.1f}   p99 / control {p99 / control_p99:.2f}")
EOF
