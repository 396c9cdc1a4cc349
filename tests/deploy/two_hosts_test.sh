#!/usr/bin/env bash
# Two hosts on a real network: lanecastd and its clients in two network namespaces joined by a veth
# pair (made and removed here; needs root, skipped with code 77 otherwise).
#  1. Multicast discovery (deploy/cyclonedds/lan.xml): a primary lanecastd in host A, a standby in
#     host B, a replay and an EXCLUSIVE monitor in host B. The primary is killed with SIGKILL part
#     way: no ego may go silent at the monitor for longer than the offered deadline plus the
#     liveliness lease (and two frames), and every ego is served to the end.
#  2. Unicast discovery (deploy/cyclonedds/lan-unicast.xml with each host's peers added in
#     CYCLONEDDS_URI): lanecastd in host A, replay and monitor in host B; the link goes down for
#     2 s. Intents must resume for every ego, the monitor must count deadline misses, and nothing
#     else is lost: every sample the replay wrote is accepted, none rejected, every ego in view after
#     the outage heard from again, every ego unregistered at its end.
#  3. With a Fast DDS subscriber (when built: FASTDDS_SUBSCRIBER): lanecastd in host A on lan.xml,
#     the subscriber in host B on deploy/fastdds/lan.xml. It must receive intents of every ego and
#     every unregistration, none malformed.
# usage: two_hosts_test.sh LANECASTD LANECAST SOURCE_DIR [FASTDDS_SUBSCRIBER]
set -euo pipefail
lanecastd=$1 lanecast=$2 src=$3 fastdds_subscriber=${4:-}
if [ "$(id -u)" -ne 0 ] || ! ip netns add "lcprobe$$" 2>/dev/null; then
  echo "two_hosts: skipped (needs root and network namespaces)"; exit 77
fi
ip netns del "lcprobe$$"

work=$(mktemp -d)
host_a="lcA$$" host_b="lcB$$" link_a="lca$$" link_b="lcb$$"
subnet="10.$(( 200 + $$ % 50 )).$(( $$ / 50 % 250 ))"
addr_a="$subnet.1" addr_b="$subnet.2"
pids=()
cleanup() { for p in "${pids[@]}"; do kill -9 "$p" 2>/dev/null || true; done; wait 2>/dev/null || true
            ip netns del "$host_a" 2>/dev/null || true; ip netns del "$host_b" 2>/dev/null || true
            rm -rf "$work"; }
trap cleanup EXIT
fail() { echo "two_hosts: FAILED: $*"; for f in "$work"/*.log; do echo "== $f"; tail -20 "$f"; done
         exit 1; }
in_a() { ip netns exec "$host_a" "$@"; }
in_b() { ip netns exec "$host_b" "$@"; }

ip netns add "$host_a"
ip netns add "$host_b"
ip link add "$link_a" type veth peer name "$link_b"
ip link set "$link_a" netns "$host_a"
ip link set "$link_b" netns "$host_b"
in_a ip addr add "$addr_a/24" dev "$link_a"
in_b ip addr add "$addr_b/24" dev "$link_b"
for h in "$host_a" "$host_b"; do ip -n "$h" link set lo up; done
in_a ip link set "$link_a" up
in_b ip link set "$link_b" up
# No default route in a namespace: multicast (SPDP) needs one of its own.
in_a ip route add 224.0.0.0/4 dev "$link_a"
in_b ip route add 224.0.0.0/4 dev "$link_b"

port=9464
metric() {  # metric HOST NAME: a counter from the lanecastd of that namespace
  ip netns exec "$1" python3 - "$port" "$2" <<'PY'
import sys, urllib.request
text = urllib.request.urlopen(f"http://127.0.0.1:{sys.argv[1]}/metrics", timeout=5).read().decode()
name = sys.argv[2]
print(int(sum(float(l.split()[-1]) for l in text.splitlines()
              if l.startswith(name + " ") or l.startswith(name + "{"))))
PY
}
at_least() { local v; v=$(metric "$1" "$2" 2>/dev/null) && [ "$v" -ge "$3" ]; }
# Polls a shell condition every 0.1 s, up to $1 seconds.
wait_until() { local limit=$1; shift; for _ in $(seq $(( limit * 10 ))); do eval "$*" && return 0
               sleep 0.1; done; return 1; }
# The longest silence of any ego at the monitor, in ms: receipt = state write + latency, and a
# replay at real time writes frame f at its source time.
longest_silence_ms() {
  python3 - "$1" <<'PY'
import json, sys
last, worst = {}, 0.0
for line in open(sys.argv[1]):
    i = json.loads(line)
    t = (i["source_time_ns"] + i["latency_ns"]) / 1e6
    if i["ego"] in last:
        worst = max(worst, t - last[i["ego"]])
    last[i["ego"]] = t
print(f"{worst:.0f}")
PY
}
"$lanecast" simulate --out "$work/data" --recordings 1 --minutes 1 --seed 11 >/dev/null
deadline_ms=200 lease_ms=500
serve() {  # serve HOST NAME [FLAGS...]: lanecastd in a namespace
  local host=$1 name=$2; shift 2
  ip netns exec "$host" "$lanecastd" --model "$src/models/default.json" --http-port "$port" \
    --log-level warn --service.instance="$name" --dds.intent_deadline_ms=$deadline_ms \
    --dds.liveliness_lease_ms=$lease_ms "$@" > "$work/$name.log" 2>&1 &
  pids+=($!)
}

# A monitor in host B logging every intent (NAME.jsonl) and its report (NAME.json); more flags
# after the name. Its pid in $monitor.
watch_intents() {
  local name=$1; shift
  ip netns exec "$host_b" "$lanecast" monitor --deadline $deadline_ms --idle-exit 3 --quiet \
    --log "$work/$name.jsonl" --json "$work/$name.json" "$@" > "$work/$name-monitor.log" 2>&1 &
  monitor=$!
  pids+=($monitor)
}
# The first 20 s of the recording replayed at real time from host B. Its pid in $replay.
replay_from_b() {
  ip netns exec "$host_b" "$lanecast" replay "$work/data" --speed 1 --to-frame 500 \
    > "$work/$1.log" 2>&1 &
  replay=$!
  pids+=($replay)
}

echo "== 1. multicast discovery, primary in A, standby in B, the primary killed"
export CYCLONEDDS_URI="file://$src/deploy/cyclonedds/lan.xml"
serve "$host_a" primary --dds.ownership_strength=10
primary=${pids[-1]}
serve "$host_b" standby --dds.ownership_strength=5
standby=${pids[-1]}
watch_intents failover --exclusive
wait_until 20 'at_least "$host_a" lanecast_intent_readers 1 && at_least "$host_b" lanecast_intent_readers 1' ||
  fail "the monitor in B did not discover both lanecastd (host A's over the link)"
replay_from_b replay1
# Host A's primary must have served over the link before it is killed, about 5 s into the replay
# (counted in states, whatever the model's window).
wait_until 20 'at_least "$host_a" lanecast_samples_accepted_total 2100 &&
  at_least "$host_a" lanecast_intents_published_total 1' ||
  fail "the primary in A served nothing"
kill -9 "$primary"
wait "$primary" 2>/dev/null || true
wait "$replay" || fail "the replay failed"
wait "$monitor" || fail "the monitor failed"
silence=$(longest_silence_ms "$work/failover.jsonl")
egos=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["egos"])' "$work/failover.json")
served=$(metric "$host_b" lanecast_intent_instances_unregistered_total)
echo "two_hosts: failover across the link: longest silence of an ego $silence ms (deadline + lease = $(( deadline_ms + lease_ms )) ms), $egos egos at the monitor, $served served to their end by the standby"
[ "$silence" -le $(( deadline_ms + lease_ms + 80 )) ] || fail "an ego was silent for $silence ms"
[ "$egos" -eq "$served" ] && [ "$served" -gt 0 ] || fail "the monitor saw $egos egos, the standby served $served"
kill -TERM "$standby"
wait "$standby" || fail "the standby did not stop cleanly"

echo "== 2. unicast peers, lanecastd in A, clients in B, the link down for 2 s"
peers="<Discovery><Peers><Peer address=\"$addr_a\"/><Peer address=\"$addr_b\"/></Peers></Discovery>"
export CYCLONEDDS_URI="file://$src/deploy/cyclonedds/lan-unicast.xml,$peers"
# KEEP_ALL for the states (dds.reader_depth=0): every state held back by the outage must arrive.
# (With the default KEEP_LAST 8, the catch-up keeps each vehicle's latest 8: older ones are
# superseded there, as designed.)
serve "$host_a" single --dds.reader_depth=0
single=${pids[-1]}
watch_intents drop
wait_until 20 'at_least "$host_a" lanecast_intent_readers 1' ||
  fail "lanecastd in A did not discover the monitor in B by unicast"
replay_from_b replay2
wait_until 20 'at_least "$host_a" lanecast_intents_published_total 2000' ||
  fail "lanecastd in A served nothing"
in_a ip link set "$link_a" down
sleep 2  # the outage itself
in_a ip link set "$link_a" up
wait "$replay" || fail "the replay failed"
wait "$monitor" || fail "the monitor failed"
written=$(sed -n 's/^replay: sent [0-9]* frames, \([0-9]*\) samples.*/\1/p' "$work/replay2.log")
accepted=$(metric "$host_a" lanecast_samples_accepted_total)
rejected=$(metric "$host_a" lanecast_samples_rejected_total)
unregistered=$(metric "$host_a" lanecast_intent_instances_unregistered_total)
read -r egos missed after expected < <(python3 - "$work/drop.json" "$work/drop.jsonl" \
  "$work/data/01_tracksMeta.csv" "$src/models/default.json" <<'PY'
import csv, json, sys
report = json.load(open(sys.argv[1]))
# Egos heard from in the last 5 s of the replay (frames 375-500, after the outage), against those
# whose track has a full window there (the model's span; 1 frame for a model that pads).
late = {json.loads(l)["ego"] for l in open(sys.argv[2]) if json.loads(l)["frame"] >= 375}
tracks = list(csv.DictReader(open(sys.argv[3])))
spec = json.load(open(sys.argv[4]))["features"]
span = 1 if spec.get("pad_history") else (spec["frames"] - 1) * spec.get("frame_stride", 1) + 1
due = {int(t["id"]) for t in tracks
       if max(375, int(t["initialFrame"]) + span - 1) <= min(int(t["finalFrame"]), 500)}
print(report["egos"], report["deadline_missed"], len(late), len(due) if late <= due else -1)
PY
)
echo "two_hosts: link down 2 s: replay wrote $written samples, lanecastd accepted $accepted, rejected $rejected; monitor: $egos egos, $after heard from after the outage (of $expected in view), $missed deadline misses; $unregistered ego instances unregistered for $egos egos (an ego silent for longer than session.vehicle_timeout_ms, 2 s, in the outage is evicted, and comes back as new)"
[ -n "$written" ] && [ "$accepted" -eq "$written" ] && [ "$rejected" -eq 0 ] ||
  fail "samples lost or rejected across the outage"
[ "$missed" -gt 0 ] || fail "the monitor counted no deadline miss during a 2 s outage"
[ "$after" -gt 0 ] && [ "$expected" -eq "$after" ] || fail "intents after the outage from $after egos, expected $expected"
[ "$unregistered" -ge "$egos" ] || fail "the monitor saw $egos egos, lanecastd unregistered $unregistered"
kill -TERM "$single"
wait "$single" || fail "lanecastd of phase 2 did not stop cleanly"

if [ -n "$fastdds_subscriber" ]; then
  echo "== 3. a Fast DDS subscriber in B (deploy/fastdds/lan.xml), lanecastd in A (lan.xml)"
  export CYCLONEDDS_URI="file://$src/deploy/cyclonedds/lan.xml"
  serve "$host_a" fastdds
  # (see tests/clients/fastdds_interop_test.sh: libfastrtps's own teardown finding under ASan)
  # (ip netns exec, not in_b: the background job must be the subscriber itself, for the SIGINT)
  ip netns exec "$host_b" env FASTRTPS_DEFAULT_PROFILES_FILE="$src/deploy/fastdds/lan.xml" \
    ASAN_OPTIONS="${ASAN_OPTIONS:-}${ASAN_OPTIONS:+:}new_delete_type_mismatch=0" \
    "$fastdds_subscriber" --seconds 120 --reliability reliable > "$work/fastdds.log" 2>&1 &
  subscriber=$!
  pids+=($subscriber)
  wait_until 20 'at_least "$host_a" lanecast_intent_readers 1' ||
    fail "lanecastd in A matched no Fast DDS reader in B"
  in_b "$lanecast" replay "$work/data" --speed 5 --to-frame 500 > "$work/replay3.log" 2>&1 ||
    fail "the replay failed"
  wait_until 30 'at_least "$host_a" lanecast_vehicles_evicted_total 1 && ! at_least "$host_a" lanecast_active_vehicles 1' ||
    fail "lanecastd in A still holds vehicles"
  published=$(metric "$host_a" lanecast_intents_published_total)
  egos=$(metric "$host_a" lanecast_intent_instances_unregistered_total)
  wait_until 10 'grep -q "so far: $published intents .*, $egos unregistered" "$work/fastdds.log"' || true
  kill -INT "$subscriber"
  status=0
  wait "$subscriber" || status=$?
  summary=$(grep "^received:" "$work/fastdds.log" || true)
  echo "two_hosts: Fast DDS across the link: lanecastd published $published intents of $egos egos; $summary"
  [ "$status" -eq 0 ] || fail "the Fast DDS subscriber exited with $status"
  [[ "$summary" =~ ^received:\ ([0-9]+)\ intents\ \(.*,\ 0\ malformed\)\ of\ $egos\ egos,\ $egos\ unregistered ]] ||
    fail "expected intents of every ego and every unregistration ($egos), none malformed"
  received=${BASH_REMATCH[1]}
  [ $(( received * 100 )) -ge $(( published * 95 )) ] || fail "received $received of $published intents"
fi
echo "two_hosts: passed"
