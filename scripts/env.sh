# Source this file (bash): `source scripts/env.sh`.
# Gives a shell in which the WDM nodes run: ROS 2 Jazzy (system install under
# /opt/ros/jazzy, or the repository's .venv made by scripts/setup.sh) plus the
# workspace overlay ros2_ws/install/setup.bash.
#
# Network exposure: ROS_AUTOMATIC_DISCOVERY_RANGE defaults to LOCALHOST so the
# rig's command topic is not reachable from the lab network.  To opt in, set it
# before sourcing, e.g. `export ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET`.
# ROS_DOMAIN_ID is left to the user.

_wdm_env_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export WDM_ROOT="$_wdm_env_root"

if [ -f /opt/ros/jazzy/setup.bash ]; then
    # shellcheck disable=SC1091
    source /opt/ros/jazzy/setup.bash
    # setup.sh's .venv (--system-site-packages) adds rosbags, mcap and pyserial beside apt's ROS
    if [ -x "$WDM_ROOT/.venv/bin/python" ]; then
        # shellcheck disable=SC1091
        source "$WDM_ROOT/.venv/bin/activate"
    fi
    export WDM_ROS_SOURCE=system
elif [ -x "$WDM_ROOT/.venv/bin/python" ]; then
    # shellcheck disable=SC1091
    source "$WDM_ROOT/.venv/bin/activate"
    # The pip wheels install the ROS prefix into the venv itself.
    export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
    export CMAKE_PREFIX_PATH="$VIRTUAL_ENV${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"
    export WDM_ROS_SOURCE=venv
else
    echo "scripts/env.sh: no ROS 2 found (neither /opt/ros/jazzy nor $WDM_ROOT/.venv)." >&2
    echo "  Fix: run 'bash scripts/setup.sh' first." >&2
    return 1 2>/dev/null || exit 1
fi

export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"

if [ -f "$WDM_ROOT/ros2_ws/install/setup.bash" ]; then
    # shellcheck disable=SC1091
    source "$WDM_ROOT/ros2_ws/install/setup.bash"
else
    [ -n "${WDM_ENV_QUIET:-}" ] || echo "scripts/env.sh: workspace not built ($WDM_ROOT/ros2_ws/install missing); run 'bash scripts/setup.sh'." >&2
fi
unset _wdm_env_root
