#!/usr/bin/env bash
# Start a node by package and executable name, with the same arguments as `ros2 run`:
#   scripts/run_node.sh <package> <executable> [args...] [--ros-args ...]
# Uses `ros2 run` where ros2cli exists (a full ROS 2 install); otherwise it
# executes the file colcon installed at ros2_ws/install/<pkg>/lib/<pkg>/<exe>,
# which is the same file `ros2 run` would start.
# The environment comes from scripts/env.sh (sourced here if not yet).
set -euo pipefail
if [ $# -lt 2 ]; then
    echo "usage: $0 <package> <executable> [args...]" >&2
    exit 64
fi
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if [ "${WDM_ROOT:-}" != "$ROOT" ] || [ -z "${AMENT_PREFIX_PATH:-}" ]; then
    set +u
    # shellcheck disable=SC1091
    source "$ROOT/scripts/env.sh"
    set -u
fi
pkg="$1"; exe="$2"; shift 2
if command -v ros2 >/dev/null 2>&1 && [ -z "${WDM_NO_ROS2CLI:-}" ]; then
    exec ros2 run "$pkg" "$exe" "$@"
fi
path="$ROOT/ros2_ws/install/$pkg/lib/$pkg/$exe"
if [ ! -x "$path" ]; then
    echo "run_node.sh: no executable '$exe' in package '$pkg' (looked for $path)." >&2
    echo "  Fix: check the names (ls $ROOT/ros2_ws/install/$pkg/lib/$pkg/), or run 'bash scripts/setup.sh' to build." >&2
    exit 1
fi
exec "$path" "$@"
