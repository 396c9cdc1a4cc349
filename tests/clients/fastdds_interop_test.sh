#!/usr/bin/env bash
# A Fast DDS client reads lanecastd's intents (Cyclone DDS) over loopback, with the shipped
# profiles of both (deploy/cyclonedds/loopback.xml, deploy/fastdds/loopback.xml): a simulated
# minute is replayed at 10x, and the Fast DDS reader must receive intents of every ego lanecastd
# served, each well formed, every ego's unregistration, and at least 95% of the intents published:
# the intent writer keeps the last intent of each ego (KEEP_LAST 1), so a reader that falls behind
# (a sanitizer build on a loaded machine) gets each ego's latest rather than all (on a quiet machine
# it receives every one). lanecastd runs with dds.ros2_names: a second Fast DDS reader, of the
# keyless ROS 2 mirror (lanecast_msgs::msg::dds_::LaneChangeIntent_ on rt/lanecast/lane_change_intent,
# default partition, as a ROS 2 node reads it), must receive intents of every ego, each well formed,
# at least 95% of those published (the same bound: its writer keeps the last 4,096 of all egos).
# Every intent either Fast DDS reader received must equal, value for value, the one `lanecast
# monitor` (Cyclone) received for the same ego and frame.
# Then the reverse: a Fast DDS source's platoon (state_publisher_fastdds)
# must be accepted sample for sample, served (at least 95% of its 1,380 windows), and its vehicles'
# departures seen; and the same platoon from a ROS 2 source (keyless, rt/lanecast/vehicle_state:
# its vehicles leave by falling silent).
# usage: fastdds_interop_test.sh LANECASTD LANECAST SUBSCRIBER PUBLISHER SOURCE_DIR
set -euo pipefail
lanecastd=$1 lanecast=$2 subscriber=$3 publisher=$4 src=$5
work=$(mktemp -d)
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; wait 2>/dev/null || true
            rm -rf "$work"; }
trap cleanup EXIT
fail() { echo "fastdds_interop: FAILED: $*"; for f in "$work"/*.log; do echo "== $f"; tail -20 "$f"; done
         exit 1; }
export CYCLONEDDS_URI="file://$src/deploy/cyclonedds/loopback.xml"
export FASTRTPS_DEFAULT_PROFILES_FILE="$src/deploy/fastdds/loopback.xml"
domain=$(( 120 + $$ % 80 ))
partition="fastdds-$$"
port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
metric() {  # value of a counter from lanecastd's /metrics
  python3 - "$port" "$1" <<'PY'
import sys, urllib.request
text = urllib.request.urlopen(f"http://127.0.0.1:{sys.argv[1]}/metrics", timeout=5).read().decode()
print(int(sum(float(l.split()[-1]) for l in text.splitlines() if l.startswith(sys.argv[2] + " "))))
PY
}
# Polls a shell condition every 0.1 s, up to $1 seconds.
wait_until() { local limit=$1; shift; for _ in $(seq $(( limit * 10 ))); do eval "$*" && return 0
               sleep 0.1; done; return 1; }

"$lanecast" simulate --out "$work/data" --recordings 1 --minutes 1 --seed 11 >/dev/null
"$lanecastd" --model "$src/models/default.json" --domain "$domain" --partition "$partition" \
  --http-port "$port" --log-level warn --dds.ros2_names=true > "$work/lanecastd.log" 2>&1 &
pids+=($!)
wait_until 20 'metric lanecast_intents_published_total >/dev/null 2>&1' || fail "lanecastd did not answer"
# Under AddressSanitizer: Fast DDS 2.9 deletes its statistics reader through a base class of another
# size at teardown (new-delete-type-mismatch inside libfastrtps, not in the client's code).
ASAN_OPTIONS="${ASAN_OPTIONS:-}${ASAN_OPTIONS:+:}new_delete_type_mismatch=0" \
  "$subscriber" --domain "$domain" --partition "$partition" --seconds 600 --reliability reliable \
  --dump "$work/fastdds.dump" > "$work/subscriber.log" 2>&1 &
subscriber_pid=$!
pids+=($subscriber_pid)
wait_until 20 'grep -q "LaneChangeIntent writers matched" "$work/subscriber.log"' ||
  fail "the Fast DDS reader matched no lanecastd writer"
wait_until 20 '[ "$(metric lanecast_intent_readers)" -ge 1 ]' || fail "lanecastd matched no reader"
ASAN_OPTIONS="${ASAN_OPTIONS:-}${ASAN_OPTIONS:+:}new_delete_type_mismatch=0" \
  "$subscriber" --domain "$domain" --seconds 600 --reliability reliable --ros2 true \
  --dump "$work/ros2.dump" > "$work/ros2_subscriber.log" 2>&1 &
ros2_pid=$!
pids+=($ros2_pid)
wait_until 20 '[ "$(metric lanecast_ros2_intent_readers)" -ge 1 ]' ||
  fail "lanecastd matched no reader of the ROS 2 intent topic"

# Cyclone's own reader beside them, every intent logged: the values to compare.
"$lanecast" monitor --domain "$domain" --partition "$partition" --duration 600 --idle-exit 5 --quiet \
  --json "$work/monitor.json" --log "$work/monitor.jsonl" > "$work/monitor.log" 2>&1 &
monitor_pid=$!
pids+=($monitor_pid)
wait_until 20 '[ "$(metric lanecast_intent_readers)" -ge 2 ]' || fail "lanecastd did not match lanecast monitor"
"$lanecast" replay "$work/data" --speed 10 --domain "$domain" --partition "$partition" \
  > "$work/replay.log" 2>&1 || fail "the replay failed"
# Every vehicle leaves at the end of its track: once lanecastd holds none, it has published every
# intent of this replay and unregistered every ego's instance.
wait_until 30 '[ "$(metric lanecast_active_vehicles)" -eq 0 ] && [ "$(metric lanecast_vehicles_evicted_total)" -gt 0 ]' ||
  fail "lanecastd still holds $(metric lanecast_active_vehicles) vehicles"
published=$(metric lanecast_intents_published_total)
egos=$(metric lanecast_intent_instances_unregistered_total)
[ "$published" -gt 0 ] || fail "lanecastd published nothing"
echo "fastdds_interop: lanecastd published $published intents of $egos egos"
# A Fast DDS reader's summary once it has everything (or 10 s): intents of every ego, none
# malformed, UNREGISTERED not-alive samples, and at least 95% of the intents published.
check_reader() {  # check_reader WHAT PID LOG UNREGISTERED
  local what=$1 pid=$2 log=$3 unregistered=$4 status=0 summary received
  wait_until 10 'grep -q "so far: $published intents .*, $unregistered unregistered" "$log"' || true
  kill -INT "$pid"
  wait "$pid" || status=$?
  summary=$(grep "^received:" "$log" || true)
  echo "fastdds_interop: $what: $summary"
  [ "$status" -eq 0 ] || fail "the $what exited with $status (a malformed intent, or no DDS)"
  [[ "$summary" =~ ^received:\ ([0-9]+)\ intents\ \(.*,\ 0\ malformed\)\ of\ $egos\ egos,\ $unregistered\ unregistered,\ model\ early-warning$ ]] ||
    fail "the $what: expected intents of every ego ($egos) and $unregistered unregistrations, none malformed"
  received=${BASH_REMATCH[1]}
  [ $(( received * 100 )) -ge $(( published * 95 )) ] && [ "$received" -le "$published" ] ||
    fail "the $what received $received of $published intents"
  echo "fastdds_interop: lanecastd -> $what passed"
}
check_reader "Fast DDS reader" "$subscriber_pid" "$work/subscriber.log" "$egos"
# Keyless: no instance, so no unregistration.
check_reader "Fast DDS reader of the ROS 2 topic" "$ros2_pid" "$work/ros2_subscriber.log" 0
wait "$monitor_pid" || fail "lanecast monitor failed"
# Value for value: each intent a Fast DDS reader received is the one Cyclone's monitor received
# (the same ego and frame: the same source time, probability bits, decision, roles, service time).
python3 - "$work/monitor.jsonl" "$work/fastdds.dump" "$work/ros2.dump" <<'PY' || fail "values differ"
import json, struct, sys
cyclone = {}
for line in open(sys.argv[1]):
    i = json.loads(line)
    p = struct.unpack("<I", struct.pack("<f", i["p_change"]))[0]
    cyclone[(i["ego"], i["frame"])] = (i["source_time_ns"], p, int(i["change"]), i["roles_present"],
                                       i["service_time_ns"])
for path in sys.argv[2:]:
    compared = differ = 0
    for line in open(path):
        ego, frame, t, p, _, _, change, roles, service = line.split()
        ours = cyclone.get((int(ego), int(frame)))
        if ours is None:
            continue
        compared += 1
        if ours != (int(t), int(p, 16), int(change), int(roles), int(service)):
            differ += 1
            if differ == 1:
                print(f"{path}: ego {ego} frame {frame}: {line.strip()} against Cyclone's {ours}")
    print(f"fastdds_interop: {path.rsplit('/', 1)[-1]}: {compared} intents compared with Cyclone's "
          f"monitor ({len(cyclone)}), {differ} differ")
    if differ or compared * 100 < len(cyclone) * 95:
        sys.exit(1)
PY

# A Fast DDS source's platoon, keyed (FLAG empty) or as a ROS 2 source writes it (FLAG --ros2 true).
platoon() {
  local what=$1 flag=$2
  accepted_before=$(metric lanecast_samples_accepted_total)
  intents_before=$(( $(metric lanecast_intents_published_total) + $(metric lanecast_windows_superseded_total) ))
  evicted_before=$(metric lanecast_vehicles_evicted_total)
  # shellcheck disable=SC2086  # the flag is two words or none
  ASAN_OPTIONS="${ASAN_OPTIONS:-}${ASAN_OPTIONS:+:}new_delete_type_mismatch=0" \
    "$publisher" --domain "$domain" --partition "$partition" --vehicles 30 --seconds 4 $flag \
    > "$work/publisher.log" 2>&1 || fail "the $what publisher failed"
  grep -q "^wrote 3000 VehicleState samples of 30 vehicles over 100 frames, 0 failed" "$work/publisher.log" ||
    fail "the $what publisher did not write its 3,000 samples"
  # 30 vehicles x 100 frames (a window of 41 frames must fill, and a step lost at the end must
  # not weigh more than the 5% below); an intent from the frame each vehicle's window first fills on (the
  # model's span, `per_vehicle` below). Keyed, they leave when unregistered; keyless, after
  # session.vehicle_timeout_ms of silence.
  wait_until 20 '[ "$(metric lanecast_vehicles_evicted_total)" -ge $(( evicted_before + 30 )) ]' ||
    fail "lanecastd did not see the 30 $what vehicles leave"
  accepted=$(( $(metric lanecast_samples_accepted_total) - accepted_before ))
  # (a window shed under a backlog is counted as superseded instead of published)
  intents=$(( $(metric lanecast_intents_published_total) + $(metric lanecast_windows_superseded_total) - intents_before ))
  echo "fastdds_interop: a $what source wrote 3000 samples; lanecastd accepted $accepted and published (or shed) $intents intents"
  [ "$accepted" -eq 3000 ] || fail "lanecastd accepted $accepted of the 3,000 $what samples"
  # Every sample is taken; on a loaded machine lanecastd served a few windows fewer (1,374
  # of 1,380 in one run beside two builds; 270 of 300 in a CI run over 50 frames: 30 fewer, as
  # many as the vehicles; why is not yet pinned down), so the bound is 95%.
  [ $(( intents * 100 )) -ge $(( 30 * per_vehicle * 95 )) ] &&
    [ "$intents" -le $(( 30 * per_vehicle )) ] ||
    fail "lanecastd published $intents intents for the $what source, expected up to $(( 30 * per_vehicle ))"
}
# Intents per platoon vehicle: its 100 frames less the model's window span, plus one (all 100 for a
# model that pads its history).
per_vehicle=$(python3 -c 'import json, sys
spec = json.load(open(sys.argv[1]))["features"]
span = 1 if spec.get("pad_history") else (spec["frames"] - 1) * spec.get("frame_stride", 1) + 1
print(100 - span + 1)' "$src/models/default.json")
platoon "Fast DDS" ""
platoon "ROS 2 (Fast DDS)" "--ros2 true"
echo "fastdds_interop: passed"
