#!/usr/bin/env bash
# Command 2: install if needed, then run every test of the suite (isolated DDS domain, localhost only).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/scripts/setup.sh"
cd "$ROOT"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( (RANDOM % 100) + 100 ))}"
export MPLBACKEND=Agg
set +e
"$ROOT/.venv/bin/python" -m pytest "$@"
rc=$?
set -e
# pytest exit 5 = no tests collected: that is a failure here
if [ $rc -eq 5 ]; then echo "test: no tests were collected" >&2; exit 1; fi
exit $rc
