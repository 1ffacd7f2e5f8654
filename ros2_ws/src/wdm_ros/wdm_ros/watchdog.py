"""The supervisor's watchdog: stops its process groups if the supervisor dies without stopping them.

``python -m wdm_ros.watchdog`` is started by wdm_ros.supervisor in a session of its own (a Ctrl-C
or a signal to the supervisor's group does not reach it), with a pipe from the supervisor on
stdin.  The supervisor writes ``+PGID`` when it starts a process group and ``-PGID`` before it
reaps one (while the group id still belongs to it).  When the pipe closes -- the supervisor ended,
normally or by SIGKILL -- the watchdog sends SIGTERM to every group still registered, and SIGKILL
to those left after ``TERM_TIMEOUT_S``, so a node's own children are not orphaned either.  (The
supervisor's direct children also get SIGTERM from the kernel when it dies: PR_SET_PDEATHSIG.)
"""

import os
import signal
import sys
import time

TERM_TIMEOUT_S = 5.0


def _alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
        return True
    except ProcessLookupError:
        return False
    except PermissionError:
        return True


def _signal(groups, sig) -> None:
    for pgid in groups:
        try:
            os.killpg(pgid, sig)
        except (ProcessLookupError, PermissionError):
            pass


def main() -> int:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    groups = set()
    for line in sys.stdin:
        line = line.strip()
        if line[:1] == '+' and line[1:].isdigit():
            groups.add(int(line[1:]))
        elif line[:1] == '-' and line[1:].isdigit():
            groups.discard(int(line[1:]))
    left = {g for g in groups if _alive(g)}
    if not left:
        return 0
    _signal(left, signal.SIGTERM)
    end = time.monotonic() + TERM_TIMEOUT_S
    while left and time.monotonic() < end:
        time.sleep(0.05)
        left = {g for g in left if _alive(g)}
    _signal(left, signal.SIGKILL)
    return 0


if __name__ == '__main__':
    sys.exit(main())
