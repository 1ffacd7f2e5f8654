"""``emulator``: run the emulated rig hardware in real time (console script; no rclpy).

    emulator --mode serial [--root DIR] [--params-file hw_bridge.yaml] [--fault drop@2+0.3] ...
    emulator --mode sysfs  [--root DIR] ...

Prints the serial port (a symlink under the root) or the sysfs root it created, the
virtual inclinometer file (the true pitch angle in degrees, for ``set_zero``), the
control file (write a fault request such as ``freeze 1.5`` into it; see ``faults.py``) and
the state file (JSON, 20 Hz: the pulse the servo gets, its last changes, the rig's angles);
the same in ``<root>/emulator.json``.
Runs until SIGINT/SIGTERM or ``--duration``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import sys
import tempfile
import time
from typing import List, Optional

import yaml

from ..config import defaults
from ..mapping import ServoMap
from .faults import Faults, parse_request, parse_schedule
from .rig import Rig, RigOptions

CTL_PERIOD_S = 0.05
INCLINOMETER_PERIOD_S = 0.05


def _bridge_params(path: Optional[str]) -> dict:
    values = defaults()
    if path:
        with open(path) as fh:
            doc = yaml.safe_load(fh) or {}
        values.update((doc.get('hw_bridge') or {}).get('ros__parameters') or {})
    return values


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog='emulator', description=__doc__.split('\n\n')[0])
    ap.add_argument('--mode', choices=('serial', 'sysfs'), required=True)
    ap.add_argument('--root', help='directory to create the devices in (default: a new temporary one)')
    ap.add_argument('--port-link', help='serial: path of the port symlink (default ROOT/ttyWDM0)')
    ap.add_argument('--params-file', help="the bridge's YAML (servo mapping, counts_per_rev, device names)")
    ap.add_argument('--plant', default='experiment', help='wdm_core plant parameters (name or YAML)')
    ap.add_argument('--test-model', default='delta_wing', help="'none', 'delta_wing', 'f18' or YAML")
    ap.add_argument('--theta0-deg', type=float,
                    help='initial pitch angle, at rest with the servo at trim (default: rest at phi = 0)')
    ap.add_argument('--rate-hz', type=float, default=500.0, help='firmware/kernel loop rate')
    ap.add_argument('--duration', type=float, default=0.0, help='stop after this many s (0 = run until killed)')
    ap.add_argument('--count-offset', type=int, default=1000, help='device count at start (the bridge must zero)')
    ap.add_argument('--wrap', action='store_true', help='start the count 3 counts below its wrap point')
    ap.add_argument('--ceiling', type=int, default=65535, help='sysfs counter ceiling')
    ap.add_argument('--function', default='increase', help='sysfs counter function at start')
    ap.add_argument('--index-angle-deg', type=float, help='serial: the board has an index pulse at this angle')
    ap.add_argument('--wing', action='store_true', help='a wing encoder is present')
    ap.add_argument('--fault', action='append', default=[], metavar='NAME@T[+V]',
                    help='schedule a fault request at T s, e.g. freeze@2+1.5, drop@0+0.2, disconnect@3+1')
    ap.add_argument('--maestro', action='store_true',
                    help='the servo hangs on an emulated Pololu Maestro (pty at ROOT/ttyMaestro0) instead')
    ap.add_argument('--maestro-timeout-s', type=float, default=0.5, help="the Maestro's serial timeout setting")
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--priority', choices=('normal', 'high'), default='normal',
                    help="'high': run the emulated hardware ahead of the host's other processes (SCHED_FIFO 20, "
                         "else nice -15, where permitted): a real board or kernel driver samples the encoder "
                         "whatever the host's load; the state file says what was granted")
    return ap


def raise_priority() -> str:
    """SCHED_FIFO priority 20 for this process, else nice -15; return what was granted (for the state file)."""
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(20))
        return 'SCHED_FIFO 20'
    except (OSError, AttributeError) as exc:
        fifo_error = exc
    try:
        os.setpriority(os.PRIO_PROCESS, 0, -15)
        return 'nice -15'
    except OSError as exc:
        return f'normal (SCHED_FIFO: {fifo_error}; nice: {exc})'


def make_device(args, root: str):
    params = _bridge_params(args.params_file)
    servo = ServoMap(float(params['servo_neutral_us']), float(params['servo_us_per_rad']),
                     float(params['servo_min_us']), float(params['servo_max_us']))
    if args.wrap:
        args.count_offset = (args.ceiling - 2) if args.mode == 'sysfs' else (2 ** 31 - 3)
    opts = RigOptions(plant=args.plant, test_model=args.test_model, counts_per_rev=int(params['counts_per_rev']),
                      direction=int(params['encoder_direction']), count_offset=args.count_offset,
                      wing_counts_per_rev=int(params['wing_counts_per_rev']),
                      theta0=None if args.theta0_deg is None else math.radians(args.theta0_deg))
    faults = Faults(seed=args.seed, schedule=[parse_schedule(s) for s in args.fault])
    rig = Rig(opts)
    if args.mode == 'serial':
        from .serial_board import SerialBoard
        link = os.path.abspath(args.port_link or os.path.join(root, 'ttyWDM0'))
        index = None if args.index_angle_deg is None else math.radians(args.index_angle_deg)
        return SerialBoard(rig, servo, link, faults, index_angle=index, has_wing=args.wing), \
            {'serial_port': link}
    from .sysfs_tree import SysfsTree
    wing = (params['wing_counter_count'] or 'count1') if args.wing else ''
    dev = SysfsTree(rig, servo, root, faults, counter_device=params['counter_device'],
                    counter_count=params['counter_count'], wing_count=wing, pwm_chip=params['pwm_chip'],
                    ceiling=args.ceiling, function=args.function)
    return dev, {'sysfs_root': root}


def _write_atomic(path: str, text: str) -> None:
    with open(path + '.tmp', 'w') as fh:
        fh.write(text)
    os.replace(path + '.tmp', path)


def main(argv: Optional[List[str]] = None) -> int:
    args = build_parser().parse_args(argv)
    priority = raise_priority() if args.priority == 'high' else 'normal'
    root = os.path.abspath(args.root or tempfile.mkdtemp(prefix=f'wdm_emu_{args.mode}_'))
    os.makedirs(root, exist_ok=True)
    dev, where = make_device(args, root)
    maestro = None
    if args.maestro:
        from .maestro import MaestroEmulator
        params = _bridge_params(args.params_file)
        maestro = MaestroEmulator(os.path.join(root, 'ttyMaestro0'), int(params['maestro_channel']),
                                  args.maestro_timeout_s, float(params['servo_neutral_us']))
        dev.servo_source = maestro
        where['maestro_port'] = maestro.link
    inclinometer = os.path.join(root, 'inclinometer_deg')
    ctl = os.path.join(root, 'emulator_ctl')
    state_file = os.path.join(root, 'state.json')
    info = dict(where, mode=args.mode, root=root, inclinometer=inclinometer, ctl=ctl, state=state_file,
                pid=os.getpid(), priority=priority)
    _write_atomic(inclinometer, f'{math.degrees(dev.rig.theta):.4f}\n')
    _write_atomic(os.path.join(root, 'emulator.json'), json.dumps(info, indent=1) + '\n')
    for key, value in info.items():
        print(f'emulator: {key} {value}', flush=True)
    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    period = 1.0 / args.rate_hz
    t0 = time.monotonic()
    last_now = 0.0
    next_tick = next_ctl = next_inc = 0.0
    pulse_log: list = []        # the last 20 changes of the servo pulse: (t s, us or None)
    gaps: list = []             # loop periods since the last state write (s): shows stalls
    max_gap = 0.0
    try:
        while not stop:
            now = time.monotonic() - t0
            if args.duration and now >= args.duration:
                break
            if now >= next_ctl:
                next_ctl = now + CTL_PERIOD_S
                if os.path.exists(ctl):
                    with open(ctl) as fh:
                        lines = fh.read().splitlines()
                    os.unlink(ctl)
                    for line in filter(None, (s.strip() for s in lines)):
                        try:
                            dev.faults.request(now, *parse_request(line))
                            print(f'emulator: fault {line} at {now:.3f} s', flush=True)
                        except ValueError as exc:
                            print(f'emulator: {exc}', file=sys.stderr, flush=True)
            if maestro is not None:
                maestro.step(now)
            dev.step(now)
            gaps.append(now - last_now)
            last_now = now
            pulse = dev.state()['pulse_us']
            if not pulse_log or pulse_log[-1][1] != pulse:
                pulse_log.append((round(now, 4), pulse))
                del pulse_log[:-20]
            if now >= next_inc:
                next_inc = now + INCLINOMETER_PERIOD_S
                _write_atomic(inclinometer, f'{math.degrees(dev.rig.theta):.4f}\n')
                max_gap = max([max_gap] + gaps)
                state = dict(dev.state(), t=round(now, 4), theta_deg=math.degrees(dev.rig.theta),
                             phi_deg=math.degrees(dev.rig.phi), faults=dev.faults.log[-5:],
                             pulse_log=pulse_log, loop_gap_max_s=round(max_gap, 4),
                             loop_gap_recent_s=round(max(gaps, default=0.0), 4))
                gaps.clear()
                _write_atomic(state_file, json.dumps(state) + '\n')
            next_tick += period
            delay = next_tick - (time.monotonic() - t0)
            if delay > 0:
                time.sleep(delay)
            elif delay < -0.1:
                next_tick = time.monotonic() - t0
    finally:
        now = time.monotonic() - t0
        state = dict(dev.state(), t=round(now, 4), theta_deg=math.degrees(dev.rig.theta),
                     phi_deg=math.degrees(dev.rig.phi), faults=dev.faults.log[-5:], pulse_log=pulse_log,
                     loop_gap_max_s=round(max([max_gap] + gaps), 4))
        _write_atomic(state_file, json.dumps(state) + '\n')
        dev.close()
        if maestro is not None:
            maestro.close()
    return 0


if __name__ == '__main__':
    sys.exit(main())
