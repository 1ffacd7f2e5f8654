#!/usr/bin/env bash
# The fault-injection suite of issue 10, long sequences included (~8 minutes on 2 cores):
#   bash scripts/fault_suite.sh [pytest args...]
# Runs every test marked `faults` (input attacks on the controller over DDS, the core's guard and
# resume protocol, the bridge's fault marking) with WDM_FAULTS_LONG=1, which adds the full
# freeze/corrupt/disconnect + reset_estop + resume sequences on both emulators (serial pty, sysfs tree; they
# need SCHED_FIFO: root or an rtprio limit) and the arm thrown out of range, and WDM_SLOW_TESTS=1, which adds
# the two-host 1 s link cut (root: ip netns).  The default test run (scripts/test.sh) has the same tests
# without the long sequences.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export WDM_FAULTS_LONG=1 WDM_SLOW_TESTS=1
exec bash "$ROOT/scripts/test.sh" -m faults "$@"
