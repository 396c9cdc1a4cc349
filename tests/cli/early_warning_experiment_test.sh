#!/usr/bin/env bash
# `lanecast experiment early-warning --quick` end to end on a small simulated dataset, calibrated
# for a site, and its answer to site recordings that are also in its data.
# Usage: early_warning_experiment_test.sh path/to/lanecast
set -euo pipefail
lanecast=$1
# shellcheck source=tests/cli/checks.sh
. "$(dirname "$0")/checks.sh"

check "simulate locations 1-4" "$lanecast" simulate --out "$work/data" --recordings 4 --minutes 4 --warmup 100
check "simulate another recording of location 1, a site" "$lanecast" simulate --out "$work/site" --location 1 --first-id 11 --recordings 1 --minutes 4 --warmup 100
check "experiment early-warning --quick, calibrated for the site" "$lanecast" experiment early-warning --data "$work/data" --site-data "$work/site" --out "$work/report" --quick --budget 50
grep -q "calibrated for the site: recall" "$work/out.txt" || { echo "FAIL: no calibrated figures printed"; cat "$work/out.txt"; failures=$((failures + 1)); }
report=$work/report/README.md
grep -q "^## Calibrated for the site" "$report" && grep -q "on recordings 11 of the held-out location" "$report" &&
  grep -q "^| <= 2 false alarms per vehicle-hour at the rule calibrated for the site | " "$report" || { echo "FAIL: the report's calibrated section"; cat "$report"; failures=$((failures + 1)); }
python3 -c "import json,sys; d=json.load(open(sys.argv[1])); c=d['arms'][0]['site_calibrated']; assert d['site']['recordings']==[11] and c['alarms_on_site']['false_alarms_per_vehicle_hour']<=50 and 'lateral speed threshold' in c['baselines']" "$work/report/results.json" || { echo "FAIL: results.json's calibrated arm"; failures=$((failures + 1)); }
for f in lead_times.svg reliability.svg tradeoff_1.svg; do
  [ -s "$work/report/$f" ] || { echo "FAIL report file $f"; failures=$((failures + 1)); }
done
refuse "site recordings that are also in --data" 2 "site-data: recording 1 is also in --data" "$lanecast" experiment early-warning --data "$work/data" --site-data "$work/data" --out "$work/never" --quick
refuse "site recordings of another location" 2 "site-data: recording 11 is of location 1, expected the held-out location 2" "$lanecast" experiment early-warning --data "$work/data" --site-data "$work/site" --hold-out-location 2 --out "$work/never" --quick

echo "$passes passed, $failures failed"
[ "$failures" -eq 0 ]
