#!/usr/bin/env bash
# Run one of the paper's experiments with the real nodes: `scripts/experiment.sh NAME [--cycles N]
# [--realtime] [--out DIR] [--warm ESTIMATES.yaml] [--hardware emulated-serial|emulated-sysfs] [--live]`
# (`--help` for all; the runner is wdm_experiments' `experiment`, ros2_ws/src/wdm_experiments/wdm_experiments/runner.py).
set +u; source "$(dirname "${BASH_SOURCE[0]}")/env.sh" || exit 1; exec python3 -m wdm_experiments.runner "$@"
