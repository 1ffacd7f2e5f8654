#!/usr/bin/env bash
# Set up (when needed) and run every test of the repository:
#   bash scripts/test.sh [pytest args...]
# Core tests (no ROS), integration tests (real nodes over DDS on a private
# ROS_DOMAIN_ID) and end-to-end runs.  Takes a few minutes on 2 cores.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
bash scripts/setup.sh
set +u
# shellcheck disable=SC1091
source scripts/env.sh
set -u
# A private DDS domain for this run, so parallel runs on one host do not cross-talk.
export WDM_TEST_DOMAIN_ID="${WDM_TEST_DOMAIN_ID:-$(( 100 + RANDOM % 100 ))}"
export ROS_DOMAIN_ID="$WDM_TEST_DOMAIN_ID"
echo "[test] ROS_DOMAIN_ID=$ROS_DOMAIN_ID"
exec python -m pytest -p no:cacheprovider "$@"
