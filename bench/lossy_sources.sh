#!/usr/bin/env bash
# The early warning live from sources that lose states: for each build, a fresh lanecastd serving
# models/default.json (or LANECAST_MODEL), the monitor scoring its intents per alarm against the recording, and
# `lanecast replay --drop-states SHARE` (each state not written with that probability, a
# vehicle's first one always written) of a held-out recording at 10x. Prints, per build, the
# monitor's figures (intents, recall, median lead, false alarms per vehicle-hour) and lanecastd's
# counters of restarted windows and bridged frames; keeps the reports in out/lossy/.
#   bash bench/lossy_sources.sh BUILD_A BUILD_B [SHARE] [MINUTES]
# e.g.  bash bench/lossy_sources.sh /tmp/before/build build/release 0.01 6
set -euo pipefail
cd "$(dirname "$0")/.."
[ $# -ge 2 ] || { sed -n '2,9p' "$0"; exit 2; }
builds=("$1" "$2")
share=${3:-0.01}
minutes=${4:-6}
data=${LANECAST_DATA:-data/sim}
recording=${LANECAST_RECORDING:-13}  # location 1, which models/default.json never saw
model=${LANECAST_MODEL:-models/default.json}
lanecast=${builds[1]}/cli/lanecast  # the replay and monitor of the second build, for both
for b in "${builds[@]}"; do
  [ -x "$b/service/lanecastd" ] || { echo "lossy_sources: no $b/service/lanecastd" >&2; exit 2; }
done
[ -f "$data/01_tracks.csv" ] || { echo "lossy_sources: no dataset in $data" >&2; exit 2; }
source bench/lib/load_env.sh
out=out/lossy
rm -rf "$out" && mkdir -p "$out"
frames=$((minutes * 60 * 25))

run() {  # run NAME BUILD
  local name=$1 build=$2
  "$build/service/lanecastd" --model "$model" --domain "$domain" --http-port -1 \
    --instance "lossy-$name" > "$out/$name.lanecastd.log" 2>&1 &
  local service=$!
  pids+=("$service")
  "$lanecast" monitor --domain "$domain" --recording "$data/$recording" --idle-exit 3 --wait 60 \
    --json "$out/$name.monitor.json" --quiet > "$out/$name.monitor.txt" 2>&1 &
  local monitor=$!
  "$lanecast" replay "$data" --recording "$recording" --speed 10 --domain "$domain" \
    --to-frame "$frames" --drop-states "$share" > "$out/$name.replay.txt"
  wait "$monitor"
  curl -sf "$(metrics_url_from_log "$out/$name.lanecastd.log")" > "$out/$name.metrics" || true
  kill -TERM "$service"
  wait "$service" || true
}

for i in 0 1; do
  run "$([ "$i" = 0 ] && echo a || echo b)" "${builds[$i]}"
  domain=$((domain + 1))
done
python3 - "$out" "$share" "${builds[@]}" <<'PY'
import json, re, sys
out, share, builds = sys.argv[1], sys.argv[2], sys.argv[3:]
def metric(name, text):
    m = re.search(r'^' + name + r' (\S+)$', text, re.M)
    return int(float(m.group(1))) if m else None
replay = open(f"{out}/b.replay.txt").read()
print(re.search(r'dropped \d+ states.*', replay).group(0) if 'dropped' in replay else 'no states dropped')
for side, build in zip('ab', builds):
    r = json.load(open(f"{out}/{side}.monitor.json"))
    m = open(f"{out}/{side}.metrics").read()
    for model, s in r['scores'].items():
        a = s['alarms']
        print(f"{side} ({build}): {r['intents']} intents; recall {a['recall']:.3f} of "
              f"{a['lane_changes']} lane changes, median lead {a['median_lead_s']:.2f} s, "
              f"{a['false_alarms_per_vehicle_hour']:.2f} false alarms per vehicle-hour; windows "
              f"restarted {metric('lanecast_window_resets_total', m)}, frames bridged "
              f"{metric('lanecast_frames_bridged_total', m)}")
        if a.get('time_to_crossing_error_s'):
            t = a['time_to_crossing_error_s']
            print(f"   the seconds to the crossing estimated at the warnings off by a median of "
                  f"{t['p50']:.2f} s (p90 {t['p90']:.2f}) over {t['lane_changes']}")
PY
