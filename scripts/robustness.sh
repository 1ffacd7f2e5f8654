#!/usr/bin/env bash
# The full robustness matrix (issue 11; wdm_experiments/robustness.py), timed:
#
#   scripts/robustness.sh [--repeats N] [--out DIR] [more wdm_batch --robustness options]
#
# Default: both model sets (paper: delta_wing, f18; second: delta_wing_b, f18_b), 7 plant variants x
# 4 maneuvers x the paper's gradient law and the prediction-error law with servo-lag compensation,
# 30 cycles each, on 2 processes.  Prints the machine's load (uptime) before each repeat, each repeat's
# wall time and the median; the table, robustness.json and robustness.png go to DIR (default
# bags/robustness_<UTC time>/).  Example, one set as the timing target (7 x 4 x 2 laws x 501 s):
#   scripts/robustness.sh --repeats 3 --model-set paper
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
REPEATS=1; OUT="$ROOT/bags/robustness_$(date -u +%Y%m%d-%H%M%S)"; ARGS=()
while [ $# -gt 0 ]; do
    case "$1" in
        --repeats) REPEATS="$2"; shift 2 ;;
        --out) OUT="$2"; shift 2 ;;
        -h|--help) sed -n '2,11p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
        *) ARGS+=("$1"); shift ;;
    esac
done
set +u
# shellcheck disable=SC1091
source "$ROOT/scripts/env.sh"
set -u
mkdir -p "$OUT"
WALLS=()
for i in $(seq "$REPEATS"); do
    echo "[robustness] repeat $i/$REPEATS, load: $(uptime)"
    python3 -m wdm_experiments.batch_cli --robustness --laws gradient,prediction_error+comp --out "$OUT" \
        ${ARGS[@]+"${ARGS[@]}"} > "$OUT/run_$i.txt"
    line=$(grep '^robustness matrix:' "$OUT/run_$i.txt")
    echo "[robustness] $line"
    WALLS+=("$(sed -E 's/.*wall ([0-9.]+) s.*/\1/' <<< "$line")")
done
python3 - "${WALLS[@]}" <<'PY'
import statistics, sys
w = [float(x) for x in sys.argv[1:]]
print(f"[robustness] wall times {w} s, median {statistics.median(w):.1f} s")
PY
echo "[robustness] table: $OUT/robustness.md, heat map: $OUT/robustness.png"
