"""sysfs servo guard: a minimal process that makes the PWM safe when the bridge dies or hangs.

The sysfs PWM has no failsafe of its own: it keeps the last duty cycle for ever.  The sysfs
backend (``backends/sysfs.py``) starts this guard when it first switches the pulses on and
keeps the write end of a pipe; the guard holds the read end (no rclpy, no imports beyond the
standard library, so it starts fast and has little that can fail):

- a byte ``h`` on the pipe is a heartbeat (the backend sends one on every servo write);
- it runs at SCHED_FIFO priority ``RT_PRIORITY`` with its memory locked where allowed (else
  normal scheduling / pageable, said in its log line), so that it runs at once when the bridge
  dies, even beside busy real-time threads or under memory pressure;
- ``q`` is an orderly stop: the bridge releases the servo itself, the guard exits 0;
- end of file without ``q`` (the bridge process died, e.g. ``kill -9``: the kernel closes
  its end of the pipe) or no byte for ``--timeout-s`` (the bridge hangs) is a failure:
  the guard writes the safe duty cycle, keeps the output on for ``--hold-s``, then writes
  ``enable`` 0, and exits ``EXIT_TRIPPED``.

If the output is already off (``enable`` 0) when the failure is seen, the guard leaves it
off.  Times in s, duty cycles in ns (as the sysfs PWM files take them).
Usage (normally started by the backend): ``python -m wdm_hw_bridge.guard --fd N --pwm DIR
--safe-duty-ns NS --timeout-s S --hold-s S``.
"""

from __future__ import annotations

import argparse
import os
import select
import signal
import sys
import time
from typing import List, Optional

EXIT_TRIPPED = 3
#: SCHED_FIFO priority the guard asks for: it sleeps in select() nearly always, but when the bridge
#: dies it must run at once, also on a machine whose CPUs are busy with real-time control threads.
RT_PRIORITY = 90
HEARTBEAT = b'h'
QUIT = b'q'


def _write(path: str, value: str) -> None:
    with open(path, 'w') as fh:
        fh.write(value)


def _read(path: str) -> str:
    with open(path) as fh:
        return fh.read().strip()


def make_safe(pwm: str, safe_duty_ns: int, hold_s: float, sleep=time.sleep) -> str:
    """Drive the PWM channel directory ``pwm`` to ``safe_duty_ns`` (ns), hold ``hold_s`` (s), disable.

    Returns what was done, for the guard's log line.
    """
    try:
        enabled = _read(os.path.join(pwm, 'enable')) == '1'
    except OSError:
        enabled = True              # cannot tell: act as if on (writing safe + off is harmless)
    if not enabled:
        return 'output already off; left off'
    done = []
    try:
        _write(os.path.join(pwm, 'duty_cycle'), str(int(safe_duty_ns)))
        done.append(f'duty_cycle {int(safe_duty_ns)} ns')
    except OSError as exc:
        done.append(f'duty_cycle write failed ({exc})')
    if hold_s > 0.0:
        sleep(hold_s)
    try:
        _write(os.path.join(pwm, 'enable'), '0')
        done.append('enable 0')
    except OSError as exc:
        done.append(f'enable 0 failed ({exc})')
    return ', '.join(done)


def watch(fd: int, timeout_s: float) -> str:
    """Read heartbeats from ``fd`` until a failure or ``q``; return 'quit', 'eof' or 'timeout'."""
    while True:
        ready, _, _ = select.select([fd], [], [], timeout_s)
        if not ready:
            return 'timeout'
        data = os.read(fd, 4096)
        if not data:
            return 'eof'
        if QUIT in data:
            return 'quit'


def realtime(priority: int) -> str:
    """Ask for SCHED_FIFO ``priority`` (0 = keep normal scheduling) and lock the guard's memory
    (no page fault, i.e. no disk read, when it must act); return what was obtained."""
    got = []
    if priority > 0:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
            got.append(f'SCHED_FIFO {priority}')
        except (OSError, AttributeError) as exc:
            got.append(f'normal scheduling (SCHED_FIFO {priority} refused: {exc}; give the bridge CAP_SYS_NICE '
                       'or an rtprio limit)')
    else:
        got.append('normal scheduling')
    try:
        import ctypes
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.mlockall(3) == 0:                   # MCL_CURRENT | MCL_FUTURE
            got.append('memory locked')
        else:
            got.append(f'memory not locked ({os.strerror(ctypes.get_errno())}; needs CAP_IPC_LOCK or a memlock limit)')
    except (OSError, AttributeError) as exc:
        got.append(f'memory not locked ({exc})')
    return ', '.join(got)


def main(argv: Optional[List[str]] = None) -> int:
    ap = argparse.ArgumentParser(description='sysfs servo guard (started by the hw_bridge sysfs backend)')
    ap.add_argument('--fd', type=int, required=True, help='read end of the heartbeat pipe')
    ap.add_argument('--pwm', required=True, help='PWM channel directory (…/pwmchipN/pwmK)')
    ap.add_argument('--safe-duty-ns', type=int, required=True, help='safe pulse width, ns')
    ap.add_argument('--timeout-s', type=float, required=True, help='no heartbeat for this long = bridge hung, s')
    ap.add_argument('--hold-s', type=float, default=0.3, help='hold the safe pulse this long, then disable, s')
    ap.add_argument('--priority', type=int, default=RT_PRIORITY, help='SCHED_FIFO priority (0 = normal scheduling)')
    args = ap.parse_args(argv)
    sched = realtime(args.priority)
    # Ctrl-C in the bridge's terminal and a SIGTERM to its process group are the bridge's to handle
    # (it releases the servo and sends 'q'); the guard must outlive the bridge, not die with it.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    signal.signal(signal.SIGHUP, signal.SIG_IGN)
    how = watch(args.fd, args.timeout_s)
    if how == 'quit':
        return 0
    t_seen = time.monotonic()
    reason = 'bridge process gone (heartbeat pipe closed)' if how == 'eof' else \
        f'no heartbeat from the bridge for {args.timeout_s:g} s'
    done = make_safe(args.pwm, args.safe_duty_ns, args.hold_s)
    print(f'[hw_bridge_guard] {reason} (seen at monotonic {t_seen:.6f} s, {sched}): {done}',
          file=sys.stderr, flush=True)
    return EXIT_TRIPPED


if __name__ == '__main__':
    sys.exit(main())
