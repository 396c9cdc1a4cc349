#!/usr/bin/env bash
# DDS Security end to end, over loopback, with real processes: deploy/security/make-pki makes a
# PKI; lanecastd runs with its lanecastd identity. Checks:
#   1. an authenticated feeder's samples are served and an authenticated client reads intents;
#   2. an unauthenticated participant's samples never reach the service (its counters stay 0);
#   3. an unauthenticated participant reads no intents while intents flow;
#   4. an authenticated identity without publish permission (client) cannot write VehicleState;
#   5. on the wire (a capture of loopback, when the test may open a raw socket): the packets of the
#      authenticated participants never carry in plain text the model's name or the instance's name
#      (every intent and status sample holds them) nor a topic name as discovery sends it, while the
#      same set-up without security on a control domain shows all of them. (The unauthenticated
#      participants of checks 2 and 3 announce themselves in the clear, as plain DDS does.)
# usage: security_test.sh LANECASTD LANECAST SOURCE_DIR
set -euo pipefail
lanecastd=$1 lanecast=$2 src=$3
work=$(mktemp -d)
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; wait 2>/dev/null || true
            rm -rf "$work"; }
trap cleanup EXIT
fail() { echo "security_test: FAILED: $*"; for f in "$work"/*.log; do echo "== $f"; tail -20 "$f"; done; exit 1; }

# Domains 1-100: their RTPS ports (7400 + 250 d ... + 249) stay below the kernel's ephemeral ports,
# which the capture would otherwise count as theirs.
domain=$(( 1 + $$ % 50 ))
plain="file://$src/deploy/cyclonedds/loopback.xml"
bash "$src/deploy/security/make-pki" "$work/pki" --domains "$domain-$domain" >/dev/null
secure() { echo "$plain,file://$work/pki/$1.xml"; }

"$lanecast" simulate --out "$work/data" --recordings 1 --minutes 1 --seed 7 >/dev/null
port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
metric() {  # value of a counter from lanecastd's /metrics
  python3 - "$port" "$1" <<'PY'
import sys, urllib.request
text = urllib.request.urlopen(f"http://127.0.0.1:{sys.argv[1]}/metrics", timeout=5).read().decode()
print(sum(float(l.split()[-1]) for l in text.splitlines() if l.startswith(sys.argv[2] + " ")
          or l.startswith(sys.argv[2] + "{")))
PY
}

# Names no other process knows: they are in every intent (model name) and status (instance).
model_marker="model-$(openssl rand -hex 8)"
instance_marker="instance-$(openssl rand -hex 8)"
python3 - "$src/models/acc.json" "$work/marked.json" "$model_marker" <<'PY'
import json, sys
m = json.load(open(sys.argv[1]))
m["name"] = sys.argv[3]
json.dump(m, open(sys.argv[2], "w"))
PY
CYCLONEDDS_URI=$(secure lanecastd) "$lanecastd" --model "$work/marked.json" --domain "$domain" \
  --http-port "$port" --instance "$instance_marker" > "$work/lanecastd.log" 2>&1 &
pids+=($!)
python3 - "$port" <<'PY' || fail "lanecastd did not answer /healthz"
import sys, time, urllib.request
for _ in range(200):
    try:
        urllib.request.urlopen(f"http://127.0.0.1:{sys.argv[1]}/healthz", timeout=1)
        sys.exit(0)
    except Exception:
        time.sleep(0.1)
sys.exit(1)
PY

# 2. unauthenticated feeder: it publishes regardless (--wait 0); nothing may arrive.
CYCLONEDDS_URI=$plain "$lanecast" replay "$work/data" --speed max --domain "$domain" --wait 0 \
  --to-frame 500 > "$work/unauth_replay.log" 2>&1 || true
sleep 1
[ "$(metric lanecast_samples_received_total)" = "0.0" ] ||
  fail "lanecastd received $(metric lanecast_samples_received_total) samples from an unauthenticated participant"
echo "security_test: unauthenticated samples received by lanecastd: 0"

# 5. (started first) a capture of loopback for the secured domain and a plain control domain.
control=$(( domain + 50 ))
capture=0
python3 "$src/tests/deploy/capture_markers.py" 15 "$work/capture.json" "$domain,$control" \
  "$model_marker" "$instance_marker" cdr:lanecast/VehicleState cdr:lanecast/LaneChangeIntent \
  > "$work/capture.log" 2>&1 &
capture_pid=$!; pids+=($capture_pid)
sleep 0.5
if kill -0 "$capture_pid" 2>/dev/null; then
  capture=1
  CYCLONEDDS_URI=$plain "$lanecastd" --model "$work/marked.json" --domain "$control" \
    --http-port 0 --instance "$instance_marker" > "$work/control_lanecastd.log" 2>&1 &
  pids+=($!)
  CYCLONEDDS_URI=$plain "$lanecast" monitor --domain "$control" --duration 8 --quiet \
    > "$work/control_monitor.log" 2>&1 &
  pids+=($!)
  CYCLONEDDS_URI=$plain "$lanecast" replay "$work/data" --speed 4 --domain "$control" --wait 5 \
    --to-frame 300 > "$work/control_replay.log" 2>&1 &
  pids+=($!)
fi

# 1 + 3. authenticated client and unauthenticated monitor, while an authenticated feeder replays.
CYCLONEDDS_URI=$(secure client) "$lanecast" monitor --domain "$domain" --duration 14 --quiet \
  --json "$work/auth_monitor.json" > "$work/auth_monitor.log" 2>&1 &
auth_monitor=$!; pids+=($auth_monitor)
CYCLONEDDS_URI=$plain "$lanecast" monitor --domain "$domain" --duration 14 --quiet \
  --json "$work/unauth_monitor.json" > "$work/unauth_monitor.log" 2>&1 &
unauth_monitor=$!; pids+=($unauth_monitor)
sleep 2
CYCLONEDDS_URI=$(secure feeder) "$lanecast" replay "$work/data" --speed 4 --domain "$domain" \
  --wait 10 --to-frame 1000 > "$work/auth_replay.log" 2>&1 || fail "the authenticated replay failed"
wait "$auth_monitor" || fail "the authenticated monitor failed"
received=$(metric lanecast_samples_accepted_total)
python3 - "$work/auth_monitor.json" "$received" <<'PY' || fail "the authenticated path did not work"
import json, sys
r = json.load(open(sys.argv[1]))
print(f"security_test: authenticated: lanecastd accepted {float(sys.argv[2]):.0f} samples; "
      f"the client read {r['intents']} intents for {r['egos']} egos")
sys.exit(0 if r["intents"] > 0 and float(sys.argv[2]) > 0 else 1)
PY
wait "$unauth_monitor" || true
# The monitor writes its report after --duration even when nothing arrived.
[ -f "$work/unauth_monitor.json" ] || fail "the unauthenticated monitor wrote no report"
python3 - "$work/unauth_monitor.json" <<'PY' || fail "an unauthenticated participant read intents"
import json, sys
r = json.load(open(sys.argv[1]))
print(f"security_test: unauthenticated monitor read {r['intents']} intents")
sys.exit(0 if r["intents"] == 0 else 1)
PY

# 4. the client identity may not publish VehicleState: its writer is refused.
if CYCLONEDDS_URI=$(secure client) "$lanecast" replay "$work/data" --speed max --domain "$domain" \
     --wait 2 --to-frame 10 > "$work/client_replay.log" 2>&1; then
  fail "the client identity published VehicleState"
fi
echo "security_test: client identity publishing VehicleState: refused ($(tail -1 "$work/client_replay.log"))"
# 5. what the capture saw.
if [ "$capture" = 1 ]; then
  wait "$capture_pid" || fail "the capture failed"
  python3 - "$work/capture.json" "$domain" "$control" <<'PY' ||
import json, sys
r = json.load(open(sys.argv[1]))
secured, control = r[sys.argv[2]], r[sys.argv[3]]
print(f"security_test: captured on the secured domain {secured['packets']} packets, "
      f"{secured['bytes']} bytes, of them from authenticated participants "
      f"{secured['authenticated_packets']} packets, {secured['authenticated_bytes']} bytes, names "
      f"in plain text there: {secured['authenticated_markers'] or 'none'} (from the "
      f"unauthenticated ones: {secured['markers'] or 'none'}); on the control domain without "
      f"security {control['packets']} packets, names: {control['markers']}")
ok = (secured["authenticated_bytes"] > 100_000 and not secured["authenticated_markers"] and
      len(control["markers"]) == 4)
sys.exit(0 if ok else 1)
PY
    fail "the wire check failed (see the line above)"
else
  echo "security_test: wire check skipped: no raw socket here ($(cat "$work/capture.log"))"
fi
echo "security_test: passed"
