#!/usr/bin/env bash
# End-to-end run of the `lanecast` command on a small simulated dataset, and its answers to bad input.
# Usage: cli_test.sh path/to/lanecast
set -euo pipefail
lanecast=$1
# shellcheck source=tests/cli/checks.sh
. "$(dirname "$0")/checks.sh"

check "simulate" "$lanecast" simulate --out "$work/data" --recordings 4 --minutes 4 --warmup 100
check "simulate is deterministic" bash -c "'$lanecast' simulate --out '$work/again' --recordings 4 --minutes 4 --warmup 100 >/dev/null && diff -r '$work/data' '$work/again'"
check "inspect" "$lanecast" inspect "$work/data"
grep -q "lane changes: .* found in the tracks" "$work/out.txt" || { echo "FAIL inspect output"; failures=$((failures + 1)); }
check "samples" "$lanecast" samples "$work/data" --features acc --out "$work/acc.csv"
check "train" "$lanecast" train --data "$work/data" --features cacc --epochs 2 --units 16 --out "$work/cacc.json" --quiet
check "evaluate" "$lanecast" evaluate --model "$work/cacc.json" --data "$work/data" --json "$work/eval.json" --csv "$work/scores.csv"
grep -q "false alarms" "$work/out.txt" || { echo "FAIL evaluate output"; failures=$((failures + 1)); }
grep -q "^alarms .*false alarms .* per vehicle-hour" "$work/out.txt" || { echo "FAIL evaluate: no alarm figures"; failures=$((failures + 1)); }
grep -q "warned >= 1 s ahead: recall" "$work/out.txt" || { echo "FAIL evaluate: no recall of warnings 1 s ahead"; failures=$((failures + 1)); }
check "train an early warning under v2v sensing" "$lanecast" train --data "$work/data" --features cacc --quantities dx,dy,dvx,dvy --mask --ego lane_offset,vy,vx,lanes_left --frames 4 --frame-stride 3 --warning-horizon 3 --stride 25 --epochs 1 --units 8 --sensing v2v --false-alarm-budget 50 --decision-k 2 --decision-n 3 --decision-off 0.5 --validation-recordings 2 --test-recordings 3 --out "$work/warn.json" --quiet
grep -q "decision rule chosen on validation" "$work/out.txt" || { echo "FAIL train: no rule chosen"; failures=$((failures + 1)); }
check "train an early warning, the epoch chosen by its validation lead" "$lanecast" train --data "$work/data" --features cacc --quantities dx,dy,dvx,dvy --mask --ego lane_offset,vy,vx,lanes_left --frames 4 --frame-stride 25 --pad-history --warning-horizon 3 --stride 25 --epochs 2 --units 8 --false-alarm-budget 50 --select-epoch lead --focal-gamma 2 --validation-recordings 2 --test-recordings 3 --out "$work/warn_lead.json"
grep -Eq "^epoch +2/2 .* val (lead [0-9.]+ s|recall [0-9.]+) " "$work/out.txt" || { echo "FAIL train: no validation lead per epoch"; cat "$work/out.txt"; failures=$((failures + 1)); }
# A padded model (3 s of history here) is served from each vehicle's first frame, so more lane
# changes are judged than for the same network waiting for its span to fill.
grep -q '"pad_history": true' "$work/warn_lead.json" || { echo "FAIL train: the model does not pad"; failures=$((failures + 1)); }
grep -q '"focal_gamma": 2.0' "$work/warn_lead.json" || { echo "FAIL train: the focal loss is not in the provenance"; failures=$((failures + 1)); }
sed 's/"pad_history": true/"pad_history": false/' "$work/warn_lead.json" > "$work/warn_unpadded.json"
# The lateral baselines are served from the same frame as the model, so judged on the same ones.
judged() { "$lanecast" evaluate --model "$1" --data "$work/data" | sed -n 's/^ *\(alarms\|lateral\) .*(\([0-9]*\) of \([0-9]*\) lane changes).*/\3/p' | sort -u; }
padded_judged=$(judged "$work/warn_lead.json"); unpadded_judged=$(judged "$work/warn_unpadded.json")
if [[ "$padded_judged" =~ ^[0-9]+$ && "$unpadded_judged" =~ ^[0-9]+$ ]] && [ "$padded_judged" -gt "$unpadded_judged" ]; then passes=$((passes + 1)); echo "ok   padded: $padded_judged lane changes judged by the model and baselines, unpadded $unpadded_judged"
else echo "FAIL padded: '$padded_judged' lane changes judged (model and baselines), unpadded '$unpadded_judged'"; failures=$((failures + 1)); fi
check "calibrate a model for a site" "$lanecast" calibrate --model "$work/warn.json" --data "$work/data" --recording 1 --recording 4 --false-alarm-budget 30 --out "$work/warn_site.json"
grep -q "^after  rule: on .* false alarms [0-9.]* per vehicle-hour" "$work/out.txt" || { echo "FAIL calibrate: no calibrated rule"; cat "$work/out.txt"; failures=$((failures + 1)); }
python3 -c "import json,sys; d=json.load(open(sys.argv[1])); c=d['provenance']['calibration']; assert d['version'].endswith('-calibrated') and c['recordings']==[1,4] and c['false_alarm_budget']==30 and c['alarms']['false_alarms_per_vehicle_hour']<=30 and d['metrics']=={}" "$work/warn_site.json" || { echo "FAIL calibrate: the written model"; failures=$((failures + 1)); }
check "evaluate the calibrated model" "$lanecast" evaluate --model "$work/warn_site.json" --data "$work/data"
# A release keeps an alarm on through short dips: fewer episodes, each as long or longer.
check "calibrate with a release" "$lanecast" calibrate --model "$work/warn.json" --data "$work/data" --recording 1 --recording 4 --false-alarm-budget 30 --decision-release 25 --out "$work/warn_release.json"
grep -q "^after  rule: .*, ends after 25 frames below off: " "$work/out.txt" || { echo "FAIL calibrate: the release is not in the rule"; cat "$work/out.txt"; failures=$((failures + 1)); }
python3 -c "import json,sys; d=json.load(open(sys.argv[1])); assert d['decision']['release']==25 and d['provenance']['calibration']['rule']['release']==25" "$work/warn_release.json" || { echo "FAIL calibrate: the written release"; failures=$((failures + 1)); }
check "evaluate a model with a release" "$lanecast" evaluate --model "$work/warn_release.json" --data "$work/data"
grep -q "^alarms   every frame (rule: .*, ends after 25 frames below off): .*false alarms [0-9.]* per vehicle-hour .* on [0-9.]*% of the time" "$work/out.txt" || { echo "FAIL evaluate: the release or the time under false alarms"; cat "$work/out.txt"; failures=$((failures + 1)); }
refuse "calibrate with a release of 0" 2 "decision-release: expected an integer in 1..1000" "$lanecast" calibrate --model "$work/warn.json" --data "$work/data" --false-alarm-budget 2 --decision-release 0 --out "$work/never.json"
refuse "calibrate without a budget" 2 "false-alarm-budget B and --out FILE are required" "$lanecast" calibrate --model "$work/warn.json" --data "$work/data" --out "$work/never.json"
refuse "calibrate to a budget of 0" 2 "false-alarm-budget: expected a number in 0.01..1000" "$lanecast" calibrate --model "$work/warn.json" --data "$work/data" --false-alarm-budget 0 --out "$work/never.json"
check "evaluate under the model's own sensing" "$lanecast" evaluate --model "$work/warn.json" --data "$work/data" --curve
grep -q "sensing v2v" "$work/out.txt" && grep -q "the same recall" "$work/out.txt" || { echo "FAIL evaluate: sensing or baselines"; failures=$((failures + 1)); }
# The trade-off line says what the curve's points say: the longest lead at recall >= 0.9 within
# 2, 3 and 4 false alarms per vehicle-hour ('-' where no point is).
expected=$(awk '/^ +at [0-9.]+: recall/ { gsub(/,/, ""); r = $4; l = $7; f = $9
  for (b = 2; b <= 4; ++b) if (f <= b && r >= 0.9 && (!(b in best) || l > best[b])) best[b] = l }
  END { for (b = 2; b <= 4; ++b) printf "%s%s", (b > 2 ? " / " : ""), (b in best ? sprintf("%.2f", best[b]) : "-") }' "$work/out.txt")
grep -qF "within 2 / 3 / 4 false alarms per vehicle-hour: $expected s" "$work/out.txt" || { echo "FAIL evaluate: the trade-off line is not the curve's ($expected)"; grep "within 2 / 3" "$work/out.txt"; failures=$((failures + 1)); }
check "experiment paper --quick" "$lanecast" experiment paper --data "$work/data" --out "$work/report" --quick
for f in README.md results.json figure4.svg roc.svg; do
  [ -s "$work/report/$f" ] || { echo "FAIL report file $f"; failures=$((failures + 1)); }
done
check "experiment horizon --quick" "$lanecast" experiment horizon --data "$work/data" --out "$work/horizon" --quick
[ -s "$work/horizon/README.md" ] && [ -s "$work/horizon/auc_vs_tau.svg" ] || { echo "FAIL horizon report"; failures=$((failures + 1)); }
check "experiment abort-sweep" "$lanecast" experiment abort-sweep --model "$work/warn.json" --out "$work/sweep" --recordings 1 --minutes 1 --aborted-share 0 --aborted-share 0.2
grep -q "^| 20% | " "$work/sweep/README.md" && [ -s "$work/sweep/results.json" ] || { echo "FAIL abort-sweep report"; failures=$((failures + 1)); }
check "experiment signal-sweep" "$lanecast" experiment signal-sweep --model "$work/warn.json" --out "$work/signals" --recordings 1 --minutes 1 --signal-lead 3 --unfollowed-signals 0.2
grep -q "^| lead 3 s, unfollowed 5% | " "$work/signals/README.md" && grep -q "^| lead 1.5 s, unfollowed 20% | " "$work/signals/README.md" && grep -q "^| no indicator reported | " "$work/signals/README.md" && [ -s "$work/signals/results.json" ] || { echo "FAIL signal-sweep report"; failures=$((failures + 1)); }
refuse "a signal lead of 0" 2 "signal-lead: expected a number in 0.1..10, got '0'" "$lanecast" experiment signal-sweep --model "$work/warn.json" --out "$work/never" --signal-lead 0
refuse "an aborted share past 0.5" 2 "aborted-share: expected a number in 0..0.5, got '0.7'" "$lanecast" experiment abort-sweep --model "$work/warn.json" --out "$work/never" --aborted-share 0.7
check "plot a frame" "$lanecast" plot "$work/data" --recording 1 --frame 50 --out "$work/scene.svg"
check "plot a track" "$lanecast" plot "$work/data" --recording 1 --track 3 --out "$work/track.svg"

refuse "a warning lead past 5 s" 2 "warned-ahead" "$lanecast" evaluate --model "$work/cacc.json" --data "$work/data" --warned-ahead 9
refuse "negative flow" 2 "flow" "$lanecast" simulate --out "$work/bad" --flow -5
refuse "zero lanes" 2 "lanes" "$lanecast" simulate --out "$work/bad" --lanes 0
refuse "truck share above 1" 2 "truck-share" "$lanecast" simulate --out "$work/bad" --truck-share 1.5
refuse "an uncaused share of aborts above 1" 2 "uncaused-aborts: expected a number in 0..1, got '1.5'" "$lanecast" simulate --out "$work/bad" --uncaused-aborts 1.5
refuse "non-empty output without --force" 2 "not empty" "$lanecast" simulate --out "$work/data"
[ ! -e "$work/bad" ] || { echo "FAIL: a refused simulate wrote $work/bad"; failures=$((failures + 1)); }
refuse "unknown option" 2 "unknown option '--colour'" "$lanecast" inspect "$work/data" --colour
refuse "an option's value left out" 2 "option '--model' needs a value, got the option '--data'" "$lanecast" evaluate --model --data "$work/data"
refuse "a model to write into a folder that does not exist" 1 "out: $work/nope/m.json: cannot be written" "$lanecast" train --data "$work/data" --epochs 1 --out "$work/nope/m.json"
refuse "figures to write into a folder that does not exist" 1 "json: $work/nope/e.json: cannot be written" "$lanecast" evaluate --model "$work/cacc.json" --data "$work/data" --json "$work/nope/e.json"
refuse "a model to write over a folder" 2 "out: $work/data: is a folder" "$lanecast" calibrate --model "$work/warn.json" --data "$work/data" --false-alarm-budget 2 --out "$work/data"
refuse "unknown command" 2 "unknown command" "$lanecast" frobnicate
refuse "missing folder" 1 "not a directory" "$lanecast" inspect "$work/nope"
refuse "unknown preset" 2 "unknown feature preset 'cac'" "$lanecast" samples "$work/data" --features cac --out "$work/x.csv"
refuse "missing model" 1 "cannot open" "$lanecast" evaluate --model "$work/nope.json" --data "$work/data"
refuse "windows longer than any lane change fits" 1 "no lane change" "$lanecast" train --data "$work/data" --frames 240 --horizon 20 --epochs 1 --out "$work/never.json"
[ ! -e "$work/never.json" ] || { echo "FAIL: a refused train wrote a model"; failures=$((failures + 1)); }
head -c 2000 "$work/cacc.json" > "$work/truncated.json"
refuse "truncated model" 1 "not valid JSON" "$lanecast" evaluate --model "$work/truncated.json" --data "$work/data"
refuse "unknown sensing" 2 "expected ideal, radar or v2v, got 'lidar'" "$lanecast" evaluate --model "$work/cacc.json" --data "$work/data" --sensing lidar
python3 -c "import json,sys; d=json.load(open(sys.argv[1])); d['provenance']['sensing']['profile']=5; json.dump(d,open(sys.argv[2],'w')); d['provenance']['sensing']['profile']='v2v'; d['provenance']['seed']=-1; json.dump(d,open(sys.argv[3],'w'))" "$work/warn.json" "$work/bad_profile.json" "$work/bad_seed.json"
refuse "a provenance sensing profile that is not a name" 1 "bad_profile.json: provenance.sensing.profile: expected ideal, radar or v2v, got 5" "$lanecast" evaluate --model "$work/bad_profile.json" --data "$work/data"
refuse "a negative provenance seed" 2 "bad_seed.json: provenance.seed: expected a non-negative integer, got -1" "$lanecast" calibrate --model "$work/bad_seed.json" --data "$work/data" --false-alarm-budget 2 --out "$work/never.json"
refuse "a budget without a horizon" 2 "needs --warning-horizon" "$lanecast" train --data "$work/data" --false-alarm-budget 2 --out "$work/never.json"
refuse "a test recording not in the data" 1 "test recording 9 is not in the data" "$lanecast" train --data "$work/data" --test-recordings 9 --epochs 1 --out "$work/never.json"
refuse "an epoch chosen by an unknown measure" 2 "select-epoch: expected loss or lead, got 'auc'" "$lanecast" train --data "$work/data" --warning-horizon 3 --false-alarm-budget 2 --select-epoch auc --out "$work/never.json"
refuse "an epoch chosen by lead without a budget" 2 "select-epoch lead needs --false-alarm-budget" "$lanecast" train --data "$work/data" --warning-horizon 3 --select-epoch lead --out "$work/never.json"
refuse "a focal gamma past 5" 2 "focal-gamma: expected a number in 0..5, got '7'" "$lanecast" train --data "$work/data" --focal-gamma 7 --out "$work/never.json"
refuse "k above n" 2 "decision-k" "$lanecast" train --data "$work/data" --warning-horizon 3 --decision-k 4 --decision-n 3 --out "$work/never.json"

# The DDS clients' answers to bad input (no network needed: they fail before DDS starts).
refuse "replay of a missing folder" 1 "not a directory" "$lanecast" replay "$work/nope"
refuse "replay at an impossible speed" 2 "speed" "$lanecast" replay "$work/data" --speed 0
refuse "replay dropping most states" 2 "drop-states" "$lanecast" replay "$work/data" --drop-states 0.9
refuse "replay of a missing recording" 1 "cannot open" "$lanecast" replay "$work/data" --recording 42
refuse "monitor with a bad recording" 2 "expected DIR/N" "$lanecast" monitor --recording "$work/data"
refuse "loadgen with no vehicles" 2 "vehicles" "$lanecast" loadgen --vehicles 0
refuse "loadgen at an impossible rate" 2 "rate" "$lanecast" loadgen --rate 0
refuse "loadgen with a negative take coalescing" 2 "take-coalesce" "$lanecast" loadgen --take-coalesce -1
refuse "loadgen warm-up longer than the run" 1 "warmup" "$lanecast" loadgen --duration 2 --warmup 5
refuse "loadgen ids too short-lived for a window" 1 "reidentify" "$lanecast" loadgen --reidentify 0.1

echo "$passes passed, $failures failed"
[ "$failures" -eq 0 ]
