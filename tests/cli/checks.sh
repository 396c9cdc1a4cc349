# shellcheck shell=bash
# The CLI script tests' scratch folder `work` (removed at exit) and their checks: each prints ok or
# FAIL with the command's output, and counts into `passes` and `failures`.
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
failures=0
passes=0
check() {  # check NAME COMMAND...: the command must succeed; its seconds are printed
  local start=$EPOCHREALTIME
  if "${@:2}" >"$work/out.txt" 2>&1; then
    echo "ok   $1 ($(awk "BEGIN { printf \"%.1f\", $EPOCHREALTIME - $start }") s)"; passes=$((passes + 1))
  else echo "FAIL $1"; cat "$work/out.txt"; failures=$((failures + 1)); fi
}
refuse() {  # refuse NAME EXPECTED_CODE PATTERN COMMAND...: must fail with that code and message
  local code=0
  "${@:4}" >"$work/out.txt" 2>&1 || code=$?
  if [ "$code" = "$2" ] && grep -q -- "$3" "$work/out.txt"; then echo "ok   $1"; passes=$((passes + 1)); else
    echo "FAIL $1 (exit $code, wanted $2 and '$3')"; cat "$work/out.txt"; failures=$((failures + 1)); fi
}
