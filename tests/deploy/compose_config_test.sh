#!/usr/bin/env bash
# deploy/compose.yaml against Docker Compose's own parser and schema (`docker-compose config`,
# Debian's docker-compose 1.29; no container engine needed). A copy with a misspelt option must be
# rejected, so a validator that accepts everything fails this test.
#   bash tests/deploy/compose_config_test.sh SOURCE_DIR
set -euo pipefail
root=${1:?usage: compose_config_test.sh SOURCE_DIR}
compose=$root/deploy/compose.yaml

docker-compose --project-directory "$root/deploy" -f "$compose" config -q
echo "ok   deploy/compose.yaml is a valid Compose file"

broken=$(mktemp --suffix .yaml)  # relative paths still resolve in --project-directory
trap 'rm -f "$broken"' EXIT
sed 's/^\(    image: .*\)$/\1\n    restrat: always/' "$compose" >"$broken"
if grep -q restrat "$broken" && ! docker-compose --project-directory "$root/deploy" -f "$broken" \
  config -q 2>/dev/null; then
  echo "ok   a copy with a misspelt option (restrat) is rejected"
else
  echo "FAIL a copy with a misspelt option (restrat) was accepted"
  exit 1
fi
