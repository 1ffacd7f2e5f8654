#!/usr/bin/env bash
# Issue 6's benchmarks, one command:  scripts/bench.sh [--quick] [--sections loop,step,sim,analysis,player,recording,rss,guard]
#   --quick: short runs (about 10 minutes + 3); without it the full run (~50 minutes: a 30-minute recording,
#            3 x 3000 controller periods per timing mode; + ~22 minutes of issue 10's memory run).
# Issue 10's, after them (bench/rss_bench.py, bench/guard_bench.py; JSON in bench/results/):
#   rss:   RSS of plant_sim (61.03 Hz and 1 kHz publish rate) + adaptive_controller, 10 min each (--quick: 1 min)
#   guard: kill -9 of hw_bridge (sysfs) to the safe pulse, 10 kills (--quick: 5)
#   scripts/bench.sh --foxglove [--duration S]: the Foxglove bridge's cost instead (bench/foxglove_bench.py).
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
# issue 10's sections are run here; the others by bench/run_all.py
MODE=full; ARGS=(); SECTIONS=""
while [ $# -gt 0 ]; do
    case "$1" in
        --quick) MODE=quick; ARGS+=("$1"); shift ;;
        --tiny|--smoke) MODE=tiny; ARGS+=("$1"); shift ;;
        --sections) SECTIONS="$2"; shift 2 ;;
        --sections=*) SECTIONS="${1#--sections=}"; shift ;;
        *) ARGS+=("$1"); shift ;;
    esac
done
want() { [ -z "$SECTIONS" ] || [[ ",$SECTIONS," == *",$1,"* ]]; }
REST="$(echo ",$SECTIONS," | sed -e 's/,rss,/,/g' -e 's/,guard,/,/g' -e 's/^,//' -e 's/,$//')"
if [ -z "$SECTIONS" ]; then
    python bench/run_all.py ${ARGS[@]+"${ARGS[@]}"}
elif [ -n "$REST" ]; then
    python bench/run_all.py ${ARGS[@]+"${ARGS[@]}"} --sections "$REST"
fi
STAMP="$(date -u +%Y%m%d-%H%M%S)"
RC=0
if want rss; then
    case "$MODE" in quick) DUR=60 ;; tiny) DUR=10 ;; *) DUR=600 ;; esac
    python bench/rss_bench.py --duration-s "$DUR" --json "bench/results/rss_${MODE}_${STAMP}.json" || RC=1
fi
if want guard; then
    case "$MODE" in quick) KILLS=5 ;; tiny) KILLS=2 ;; *) KILLS=10 ;; esac
    python bench/guard_bench.py --kills "$KILLS" --json "bench/results/guard_${MODE}_${STAMP}.json" || RC=1
fi
exit "$RC"     # 1: a target missed (the lines above say which)
