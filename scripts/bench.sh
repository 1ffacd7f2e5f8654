#!/usr/bin/env bash
# Issue 6's benchmarks, one command:  scripts/bench.sh [--quick] [--sections loop,step,sim,analysis,player,recording]
#   scripts/bench.sh --foxglove [--duration S]: the Foxglove bridge's cost instead (bench/foxglove_bench.py).
#   --quick: short runs (about 10 minutes); without it the full run (~50 minutes: a 30-minute recording,
#            3 x 3000 controller periods per timing mode).
# Prints the table, writes bench/results/<mode>_<UTC>.json (+ latest_<mode>.json) and regenerates
# docs/benchmarks.md with the machine and the date.  Needs `bash scripts/setup.sh` once.
# Nodes run on $ROS_DOMAIN_ID (a random one in 100..200 if unset); don't run two at once on one domain.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
set +u
# shellcheck disable=SC1091
source scripts/env.sh
set -u
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( 100 + RANDOM % 100 ))}"
echo "[bench] ROS_DOMAIN_ID=$ROS_DOMAIN_ID"
for exe in wdm_bags/lib/wdm_bags/record wdm_bags/lib/wdm_bags/play wdm_bags/lib/wdm_bags/compare \
           wdm_plant_sim/lib/wdm_plant_sim/plant_sim wdm_controller/lib/wdm_controller/adaptive_controller; do
    [ -x "ros2_ws/install/$exe" ] || { echo "bench.sh: ros2_ws/install/$exe missing; run: bash scripts/setup.sh" >&2; exit 1; }
done
# issue 12: the Foxglove bridge's CPU and added latency (its own section of docs/benchmarks.md)
[ "${1:-}" = "--foxglove" ] && { shift; exec python bench/foxglove_bench.py "$@"; }
exec python bench/run_all.py "$@"
