#!/usr/bin/env bash
# Run one of the paper's experiments with the real nodes (plant simulator + adaptive controller):
#
#   scripts/experiment.sh NAME [--cycles N] [--realtime] [--out DIR] [--warm ESTIMATES.yaml]
#                         [--hardware emulated-serial|emulated-sysfs] [--live]
#
# NAME: delta_nonadaptive | delta_adaptive | delta_high_rate | delta_large_high_rate |
#       f18_no_inertia | f18_adaptive | open_loop_excitation |
#       delta_beyond | delta_high_rate_beyond | delta_large_high_rate_beyond | f18_beyond
# Lockstep (sim time, faster than real time, deterministic) unless --realtime.  Results go to
# DIR/<name>_<UTC timestamp>/ (DIR default: bags/): bag/ (wdm_bags record, when installed),
# csv/ (controller_state.csv, estimates.csv, wing_cmd.csv), estimates.yaml (the final estimates: pass
# it to --warm for a warm start), summary.json, logs/.  Prints the per-cycle summary.
# --live: also start wdm_foxglove's foxglove_bridge (Foxglove: ws://127.0.0.1:8765); implies --realtime.
# Uses ROS_DOMAIN_ID from the environment (a random one in 100..200 if unset).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
usage() { sed -n '2,14p' "$0" | sed 's/^# \{0,1\}//' >&2; exit 64; }
[ $# -ge 1 ] || usage
NAME="$1"; shift
CYCLES=8; REALTIME=0; OUTBASE="$ROOT/bags"; WARM=""; HARDWARE=""
while [ $# -gt 0 ]; do
    case "$1" in
        --cycles) CYCLES="$2"; shift 2 ;;
        --realtime) REALTIME=1; shift ;;
        --out) OUTBASE="$2"; shift 2 ;;
        --warm) WARM="$(cd "$(dirname "$2")" && pwd)/$(basename "$2")"; shift 2 ;;
        --hardware) HARDWARE="$2"; shift 2 ;;
        --live) LIVE=1; REALTIME=1; shift ;;   # real time: lockstep's start gate counts subscribers
        -h|--help) usage ;;
        *) echo "experiment.sh: unknown option '$1'" >&2; usage ;;
    esac
done
# the emulated board runs on the wall clock: --hardware implies --realtime
[ -n "$HARDWARE" ] && REALTIME=1
case "$NAME" in
    delta_nonadaptive|delta_adaptive|delta_high_rate|delta_large_high_rate|f18_no_inertia|f18_adaptive|open_loop_excitation) ;;
    delta_beyond|delta_high_rate_beyond|delta_large_high_rate_beyond|f18_beyond) ;;
    *) echo "experiment.sh: unknown experiment '$NAME'" >&2; usage ;;
esac
set +u
# shellcheck disable=SC1091
source "$ROOT/scripts/env.sh"
set -u
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( 100 + RANDOM % 100 ))}"
CFG="$ROOT/ros2_ws/install/wdm_controller/share/wdm_controller/config"
PCFG="$ROOT/ros2_ws/install/wdm_plant_sim/share/wdm_plant_sim/config"
for f in "$CFG/$NAME.yaml" "$CFG/adaptive_controller.yaml" "$PCFG/plant_sim.yaml"; do
    [ -f "$f" ] || { echo "experiment.sh: missing $f; build first: bash scripts/setup.sh" >&2; exit 1; }
done
DURATION=$(python3 -c "print(round(float('$CYCLES') * 16.7, 6))")
RUN="$OUTBASE/${NAME}_$(date -u +%Y%m%d-%H%M%S)"
mkdir -p "$RUN/logs"
PIDS=(); NODE_LOGS=()
cleanup() {  # SIGTERM (background jobs of a script ignore SIGINT), SIGKILL after 10 s
    for pid in "${PIDS[@]}"; do kill -TERM "$pid" 2>/dev/null || true; done
    for pid in "${PIDS[@]}"; do
        for _ in $(seq 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
        kill -KILL "$pid" 2>/dev/null || true
        wait "$pid" 2>/dev/null || true
    done
}
trap cleanup EXIT
stop_one() {  # stop_one PID: SIGTERM, SIGKILL after 10 s
    kill -TERM "$1" 2>/dev/null || true
    for _ in $(seq 100); do kill -0 "$1" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "$1" 2>/dev/null || true
    wait "$1" 2>/dev/null || true
}
start() {  # start LOGNAME PKG EXE ARGS...: a node in the background, its pid remembered
    local log="$1"; shift
    "$ROOT/scripts/run_node.sh" "$@" >"$RUN/logs/$log.log" 2>&1 &
    PIDS+=($!)
    NODE_LOGS+=("$log")
}

PLANT_ARGS=(--ros-args --params-file "$PCFG/plant_sim.yaml" --params-file "$CFG/$NAME.yaml"
            -p "max_sim_time_s:=$DURATION")
CTL_ARGS=(--ros-args --params-file "$CFG/adaptive_controller.yaml" --params-file "$CFG/$NAME.yaml")
if [ "$REALTIME" = 1 ]; then
    # real time: the controller starts its maneuver clock at its first fresh sample, ~2 s after start-up
    PLANT_ARGS=(--ros-args --params-file "$PCFG/plant_sim.yaml" --params-file "$CFG/$NAME.yaml"
                -p "max_sim_time_s:=$(python3 -c "print(float('$DURATION') + 5.0)")" -p lockstep:=false)
    CTL_ARGS+=(-p trigger:=timer -p use_sim_time:=false)
fi
[ -n "$WARM" ] && CTL_ARGS+=(-p "estimates_file:=$WARM")
REC="$ROOT/ros2_ws/install/wdm_bags/lib/wdm_bags/record"
if [ "$REALTIME" = 0 ]; then
    # lockstep: the start-up handshake of wdm_ros.readiness (README "Topics"): the plant publishes its
    # first sample only once the controller (or excitation node) and the bag recorder have announced
    # on /wdm/ready that they matched the plant's topics and the plant's publishers matched them; the
    # controller's first step waits likewise for the plant and both recorders.  No sleeps, no log greps.
    DRIVER=$([ "$NAME" = open_loop_excitation ] && echo excitation || echo adaptive_controller)
    BAGREC=$([ -x "$REC" ] && echo ",wdm_bag_recorder" || echo "")
    CTL_ARGS+=(-p "ready_wait_for:=plant_sim,state_recorder$BAGREC")
    PLANT_ARGS+=(-p "ready_wait_for:=$DRIVER$BAGREC")
fi
echo "[experiment] $NAME: $CYCLES cycles ($DURATION s sim time), $([ $REALTIME = 1 ] && echo 'real time' || echo lockstep), ROS_DOMAIN_ID=$ROS_DOMAIN_ID -> $RUN"

# ---- recording: wdm_bags record (the bag) when installed, and the CSV recorder (used for the summary)
if [ -x "$REC" ]; then
    start record wdm_bags record -o "$RUN/bag" --all --experiment "$NAME" \
        --params-file "$CFG/$NAME.yaml" --params-file "$CFG/adaptive_controller.yaml"
else
    echo "[experiment] wdm_bags record not installed: CSV only"
fi
start state_recorder wdm_controller state_recorder --ros-args -p "out_dir:=$RUN/csv"
if [ "${LIVE:-0}" = 1 ]; then   # --live: the Foxglove bridge (wdm_foxglove), its log in logs/
    start foxglove_bridge wdm_foxglove foxglove_bridge --ros-args --params-file \
        "$ROOT/ros2_ws/install/wdm_foxglove/share/wdm_foxglove/config/foxglove_bridge.yaml"
    echo "[experiment] live: open Foxglove > Open connection > Foxglove WebSocket > ws://127.0.0.1:8765"
fi

# ---- hardware: the emulated rig (hw dev's emulator + hw_bridge) replaces plant_sim ---------------
HWRUN="$ROOT/ros2_ws/install/wdm_hw_bridge/share/wdm_hw_bridge/scripts/run_emulated.sh"
if [ -n "$HARDWARE" ]; then
    case "$HARDWARE" in
        emulated-serial) HWMODE=serial ;;
        emulated-sysfs) HWMODE=sysfs ;;
        *) echo "experiment.sh: --hardware must be emulated-serial or emulated-sysfs" >&2; exit 64 ;;
    esac
    [ "$NAME" != open_loop_excitation ] || { echo "experiment.sh: --hardware is for the closed-loop experiments" >&2; exit 64; }
    [ -x "$HWRUN" ] || { echo "experiment.sh: --hardware needs wdm_hw_bridge's run_emulated.sh (not installed: $HWRUN)" >&2; exit 1; }
    # the experiment's test model and initial angle, from its plant_sim block
    read -r HW_TM HW_TH0 < <(python3 - "$CFG/$NAME.yaml" <<'PY'
import sys, yaml
p = (yaml.safe_load(open(sys.argv[1])).get('plant_sim') or {}).get('ros__parameters') or {}
print(p.get('test_model', 'none'), p.get('theta0_deg', 0.0))
PY
)
    echo "[experiment] starting the emulated rig ($HWMODE, test model $HW_TM, theta0 $HW_TH0 deg)"
    if ! "$HWRUN" "$HWMODE" --root "$RUN/hw" --test-model "$HW_TM" --detach \
            --emulator-arg --theta0-deg --emulator-arg "$HW_TH0" >"$RUN/logs/run_emulated.log" 2>&1; then
        echo "experiment.sh: the emulated rig did not start (see $RUN/logs/run_emulated.log, $RUN/hw/*.log)" >&2
        "$HWRUN" stop "$RUN/hw" >/dev/null 2>&1 || true
        exit 1
    fi
    start controller wdm_controller adaptive_controller "${CTL_ARGS[@]}"
    T0=$(date +%s.%N)
    sleep "$(python3 -c "print(float('$DURATION') + 3.0)")"   # + the controller's start-up before its maneuver clock runs
    WALL=$(python3 -c "import time; print(round(time.time() - $T0, 1))")
    cleanup
    PIDS=()
    "$HWRUN" stop "$RUN/hw" || true
    trap - EXIT
    echo "[experiment] emulated-hardware run finished after $WALL s"
    RC=0
fi

# ---- the experiment ------------------------------------------------------------------------------
if [ -n "$HARDWARE" ]; then
    :   # done above
elif [ "$NAME" = open_loop_excitation ]; then
    EXC="$ROOT/ros2_ws/install/wdm_bags/lib/wdm_bags/excitation"
    [ -x "$EXC" ] || { echo "experiment.sh: open_loop_excitation needs wdm_bags' excitation executable (not installed)" >&2; exit 1; }
    EXC_ARGS=(--ros-args --params-file "$CFG/$NAME.yaml" -p "duration_s:=$DURATION")
    if [ "$REALTIME" = 1 ]; then EXC_ARGS+=(-p trigger:=timer); else
        EXC_ARGS+=(-p trigger:=sample -p use_sim_time:=true -p "ready_wait_for:=plant_sim,state_recorder$BAGREC"); fi
    start excitation wdm_bags excitation "${EXC_ARGS[@]}"
else
    start controller wdm_controller adaptive_controller "${CTL_ARGS[@]}"
fi
if [ -z "$HARDWARE" ]; then
    T0=$(date +%s.%N)
    "$ROOT/scripts/run_node.sh" wdm_plant_sim plant_sim "${PLANT_ARGS[@]}" >"$RUN/logs/plant_sim.log" 2>&1 &
    PLANT_PID=$!
    # the plant ends the run; a node that dies meanwhile (bad parameter, crash) would leave the
    # handshake waiting for it forever: stop the run and say which one
    DEAD=""
    while kill -0 "$PLANT_PID" 2>/dev/null && [ -z "$DEAD" ]; do
        for i in "${!PIDS[@]}"; do
            kill -0 "${PIDS[$i]}" 2>/dev/null && continue
            set +e; wait "${PIDS[$i]}" 2>/dev/null; NRC=$?; set -e
            [ "$NRC" = 0 ] || [ "$NRC" = 127 ] || DEAD="${NODE_LOGS[$i]}"   # 0: done (excitation); 127: reaped
        done
        [ -n "$DEAD" ] || sleep 0.2
    done
    if [ -n "$DEAD" ] && kill -0 "$PLANT_PID" 2>/dev/null; then
        kill -TERM "$PLANT_PID" 2>/dev/null || true
        wait "$PLANT_PID" 2>/dev/null || true
        echo "experiment.sh: node '$DEAD' exited before the run ended (see $RUN/logs/$DEAD.log):" >&2
        tail -n 5 "$RUN/logs/$DEAD.log" >&2
        [ "$DEAD" = controller ] && grep -q "refusing to start" "$RUN/logs/$DEAD.log" && exit 2
        exit 1
    fi
    set +e
    wait "$PLANT_PID"
    RC=$?
    set -e
    WALL=$(python3 -c "import time; print(round(time.time() - $T0, 1))")
    # end of run, in order: the controller (or excitation node) first -- it waits until every
    # subscriber acknowledged its last messages -- then the recorders, which write what is queued
    for i in "${!PIDS[@]}"; do
        case "${NODE_LOGS[$i]}" in controller|excitation) stop_one "${PIDS[$i]}" ;; esac
    done
    cleanup
    PIDS=()
    trap - EXIT
fi
if [ $RC -ne 0 ]; then
    echo "experiment.sh: plant_sim exited with $RC (see $RUN/logs/plant_sim.log):" >&2
    tail -n 5 "$RUN/logs/plant_sim.log" >&2
    exit $RC
fi
echo "[experiment] run finished in $WALL s wall for $DURATION s $([ "$REALTIME" = 1 ] && echo 'real time' || echo 'sim time')"
if [ "$NAME" != open_loop_excitation ]; then
    for log in controller; do
        if grep -q "refusing to start" "$RUN/logs/$log.log"; then cat "$RUN/logs/$log.log" >&2; exit 2; fi
    done
    python3 - "$RUN" <<'EOF'
import csv, sys
from wdm_core.control import save_estimates_yaml
run = sys.argv[1]
rows = list(csv.DictReader(open(f'{run}/csv/estimates.csv')))
if rows:
    r = rows[-1]
    cols = [c for c in r if c.startswith('beta_')]   # beta_<name>, one per basis function (wdm_core/basis.py)
    save_estimates_yaml(f'{run}/estimates.yaml', {'beta': [float(r[c]) for c in cols],
                        'basis': [c[len('beta_'):] for c in cols],
                        'inertia_ratio': float(r['inertia_ratio']), 'inertia': float(r['inertia']),
                        'j_nom': float(r['inertia']) / float(r['inertia_ratio'])}, t=int(r['stamp_ns']) * 1e-9)
EOF
    python3 -m wdm_core.batch --summarize "$RUN/csv" | tee "$RUN/summary.txt"
    mv "$RUN/csv/summary.json" "$RUN/summary.json"
else
    echo "[experiment] open-loop excitation recorded; wing_cmd rows: $(($(wc -l < "$RUN/csv/wing_cmd.csv") - 1))"
fi
echo "[experiment] results in $RUN"
