#!/usr/bin/env bash
# Start the emulated rig hardware and the hw_bridge on it, zero it, bring it to active.
#
#   run_emulated.sh serial|sysfs [--root DIR] [--test-model delta_wing|f18|none] [--plant NAME]
#                   [--params-file YAML] [--detach] [--emulator-arg ARG]... [-- <hw_bridge ros args>...]
#   run_emulated.sh stop DIR          # stop what a --detach run started (bridge first: servo to safe)
#
# Needs: `source scripts/env.sh` (ROS + workspace), ROS_DOMAIN_ID exported (the caller's).
# Steps: emulator (prints its port / sysfs root) -> hw_bridge (lifecycle node, params from
# config/hw_bridge.yaml + the device) -> configure -> set_zero from the emulator's virtual
# inclinometer -> activate.  Prints "run_emulated: ready ..." when /wdm/encoder is published
# and /wdm/wing_cmd is accepted; then the controller can be started.
# Without --detach it stays in the foreground until SIGINT/SIGTERM and then stops both
# (bridge first, so the servo goes to its safe position).  With --detach it returns after
# "ready" and leaves the PIDs in DIR/pids; stop them with `run_emulated.sh stop DIR`.
# Logs: DIR/emulator.log, DIR/bridge.log.  Exit codes: 0 ok, 1 start-up failed, 2 usage.
set -euo pipefail

usage() { sed -n '2,17p' "$0" | sed 's/^# \{0,1\}//'; exit 2; }

stop_dir() {
    local dir="$1" pid
    [ -f "$dir/pids" ] || { echo "run_emulated: no $dir/pids" >&2; return 1; }
    for pid in $(cat "$dir/pids"); do          # bridge first, then the emulator
        if kill -0 "$pid" 2>/dev/null; then
            kill -INT "$pid" 2>/dev/null || true
            for _ in $(seq 1 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.05; done
            kill -0 "$pid" 2>/dev/null && kill -KILL "$pid" 2>/dev/null || true
        fi
    done
    rm -f "$dir/pids"
}

[ $# -ge 1 ] || usage
if [ "$1" = stop ]; then [ $# -eq 2 ] || usage; stop_dir "$2"; exit $?; fi
MODE="$1"; shift
case "$MODE" in serial|sysfs) ;; *) usage ;; esac

ROOT="" ; TEST_MODEL=delta_wing ; PLANT=experiment ; DETACH=0 ; EMU_ARGS=() ; BRIDGE_ARGS=()
PKG_SHARE="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
PARAMS="$PKG_SHARE/config/hw_bridge.yaml"
while [ $# -gt 0 ]; do
    case "$1" in
        --root) ROOT="$2"; shift 2 ;;
        --test-model) TEST_MODEL="$2"; shift 2 ;;
        --plant) PLANT="$2"; shift 2 ;;
        --params-file) PARAMS="$2"; shift 2 ;;
        --detach) DETACH=1; shift ;;
        --emulator-arg) EMU_ARGS+=("$2"); shift 2 ;;
        --) shift; BRIDGE_ARGS=("$@"); break ;;
        *) usage ;;
    esac
done
[ -n "${ROS_DOMAIN_ID:-}" ] || { echo "run_emulated: export ROS_DOMAIN_ID first" >&2; exit 2; }
command -v emulator >/dev/null 2>&1 || PATH="$(python3 -c 'from ament_index_python.packages import get_package_prefix as g; print(g("wdm_hw_bridge"))')/lib/wdm_hw_bridge:$PATH"
command -v hw_bridge >/dev/null 2>&1 || { echo "run_emulated: hw_bridge not found (build wdm_hw_bridge, source scripts/env.sh)" >&2; exit 1; }
ROOT="${ROOT:-$(mktemp -d "/tmp/wdm_emulated_${MODE}_XXXXXX")}"
mkdir -p "$ROOT"
rm -f "$ROOT/emulator.json"

EMU_PID="" ; BRIDGE_PID=""
cleanup() { echo "$BRIDGE_PID $EMU_PID" > "$ROOT/pids"; stop_dir "$ROOT" || true; }
trap 'cleanup; exit 1' ERR
trap 'cleanup; exit 0' INT TERM

emulator --mode "$MODE" --root "$ROOT" --params-file "$PARAMS" --plant "$PLANT" --test-model "$TEST_MODEL" \
    ${EMU_ARGS[@]+"${EMU_ARGS[@]}"} > "$ROOT/emulator.log" 2>&1 &
EMU_PID=$!
for _ in $(seq 1 200); do [ -f "$ROOT/emulator.json" ] && break; kill -0 "$EMU_PID" || break; sleep 0.05; done
[ -f "$ROOT/emulator.json" ] || { cat "$ROOT/emulator.log" >&2; echo "run_emulated: emulator failed" >&2; cleanup; exit 1; }
if [ "$MODE" = serial ]; then
    DEV=(-p "backend:=serial" -p "serial_port:=$ROOT/ttyWDM0")
else
    # the emulated counter is a file the Python emulator rewrites; a stall of it looks like a jump
    DEV=(-p "backend:=sysfs" -p "sysfs_root:=$ROOT" -p "max_pitch_rate_deg_s:=3000.0")
fi
# encoder_stale_s 0.5 (rig default 0.1): the emulator is a Python process on a shared machine and can
# stall for more than 0.1 s when other processes start; the bridge would latch a stale-data fault.
# board_failsafe_timeout_s 1.0 (rig default 0.25): the board's / sysfs guard's no-host-write limit, for the same reason.
hw_bridge --ros-args --params-file "$PARAMS" "${DEV[@]}" -p encoder_stale_s:=0.5 -p link_timeout_s:=1.0 \
    -p board_failsafe_timeout_s:=1.0 \
    ${BRIDGE_ARGS[@]+"${BRIDGE_ARGS[@]}"} \
    > "$ROOT/bridge.log" 2>&1 &
BRIDGE_PID=$!
echo "$BRIDGE_PID $EMU_PID" > "$ROOT/pids"
if ! hw_bridge_ctl up --inclinometer "$ROOT/inclinometer_deg" --retries 10 --timeout 20 \
        > "$ROOT/ctl.log" 2>&1; then
    cat "$ROOT/ctl.log" "$ROOT/bridge.log" >&2
    echo "run_emulated: bringing hw_bridge up failed" >&2
    cleanup; exit 1
fi
echo "run_emulated: ready mode=$MODE root=$ROOT bridge_pid=$BRIDGE_PID emulator_pid=$EMU_PID domain=$ROS_DOMAIN_ID"
if [ "$DETACH" = 1 ]; then
    trap - ERR INT TERM
    exit 0
fi
while kill -0 "$BRIDGE_PID" 2>/dev/null && kill -0 "$EMU_PID" 2>/dev/null; do sleep 0.5; done
echo "run_emulated: a process ended (see $ROOT/*.log)" >&2
cleanup
exit 1
