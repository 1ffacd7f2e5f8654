"""Start the emulated rig hardware and the hw_bridge on it, zero it, bring it to active.

    run_emulated serial|sysfs [--root DIR] [--test-model delta_wing|f18|none] [--plant NAME]
                 [--params-file YAML] [--detach] [--emulator-arg ARG]... [-- <hw_bridge ros args>...]
    run_emulated stop DIR          # stop what a --detach run started (bridge first: servo to safe)

(``scripts/run_emulated.sh`` of this package is the same command.)  Needs ROS_DOMAIN_ID exported.
Steps, each waited for on what it produces, not on log lines: emulator (ready when it has written
DIR/emulator.json: a device, not a ROS node) -> hw_bridge (lifecycle node, params from
config/hw_bridge.yaml + the device) -> ``hw_bridge_ctl up`` (configure, set_zero from the
emulator's virtual inclinometer, activate; exit 0 = active) -> prints ``run_emulated: ready ...``.
Without --detach it stays in the foreground until SIGINT/SIGTERM or until a process ends, then
stops both (bridge first, so the servo goes to its safe position).  With --detach it returns after
"ready" and leaves the pids in DIR/pids; stop them with ``run_emulated stop DIR``.
Logs: DIR/emulator.log, DIR/bridge.log, DIR/ctl.log.  Exit codes: 0 ok, 1 start-up failed, 2 usage.
Processes are started and stopped by wdm_ros.supervisor (own process groups; SIGINT, SIGTERM, SIGKILL).
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import tempfile
import time
from pathlib import Path
from typing import List, Optional, Sequence

from wdm_ros.supervisor import FileExists, NodeFailed, Supervisor, exit_on_signals, find_executable

PACKAGE = 'wdm_hw_bridge'

# encoder_stale_s 0.5 (rig default 0.1): the emulator is a Python process on a shared machine and can
# stall for more than 0.1 s when other processes start; the bridge would latch a stale-data fault.
# board_failsafe_timeout_s 1.0 (rig default 0.25): the board's / sysfs guard's no-host-write limit, for the same reason.
EMULATED_BRIDGE_PARAMS = ('encoder_stale_s:=0.5', 'link_timeout_s:=1.0', 'board_failsafe_timeout_s:=1.0')


def default_params_file() -> Path:
    """config/hw_bridge.yaml of this package (the install share, else the source tree)."""
    try:
        from ament_index_python.packages import get_package_share_directory
        path = Path(get_package_share_directory(PACKAGE)) / 'config' / 'hw_bridge.yaml'
        if path.is_file():
            return path
    except (ImportError, LookupError, ValueError):
        pass
    return Path(__file__).resolve().parents[1] / 'config' / 'hw_bridge.yaml'


def device_params(mode: str, root: Path) -> List[str]:
    """The hw_bridge parameters of the emulated device."""
    if mode == 'serial':
        return ['-p', 'backend:=serial', '-p', f'serial_port:={root / "ttyWDM0"}']
    # the emulated counter is a file the Python emulator rewrites; a stall of it looks like a jump
    return ['-p', 'backend:=sysfs', '-p', f'sysfs_root:={root}', '-p', 'max_pitch_rate_deg_s:=3000.0']


def start_rig(sup: Supervisor, mode: str, root: Path, test_model: str = 'delta_wing', plant: str = 'experiment',
              params_file: Optional[Path] = None, emulator_args: Sequence[str] = (),
              bridge_args: Sequence[str] = (), detached: bool = False, timeout: float = 60.0) -> None:
    """Emulator, then hw_bridge, then ``hw_bridge_ctl up``, in ``sup``; returns when the bridge is active.

    Raises NodeFailed (with the failing process's log tail) if a step fails.
    """
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    (root / 'emulator.json').unlink(missing_ok=True)
    params = Path(params_file) if params_file else default_params_file()
    sup.start('emulator', PACKAGE, 'emulator',
              ['--mode', mode, '--root', root, '--params-file', params, '--plant', plant,
               '--test-model', test_model, *emulator_args],
              ready=FileExists(root / 'emulator.json'), timeout=timeout, detached=detached)
    ros = ['--ros-args', '--params-file', params, *device_params(mode, root)]
    for p in EMULATED_BRIDGE_PARAMS:
        ros += ['-p', p]
    sup.start('bridge', PACKAGE, 'hw_bridge', [*ros, *bridge_args], detached=detached)
    sup.run('ctl', PACKAGE, 'hw_bridge_ctl',
            ['up', '--inclinometer', root / 'inclinometer_deg', '--retries', '10', '--timeout', '20'],
            timeout=timeout + 30.0)


def stop_dir(directory: Path) -> int:
    """Stop what a --detach run left in DIR/pids (bridge first, then the emulator): SIGINT to each
    process group, SIGKILL after 5 s."""
    pids_file = Path(directory) / 'pids'
    if not pids_file.is_file():
        print(f'run_emulated: no {pids_file}', file=sys.stderr)
        return 1
    for pid in [int(p) for p in pids_file.read_text().split()]:
        try:
            os.killpg(pid, signal.SIGINT)
        except ProcessLookupError:
            continue
        end = time.monotonic() + 5.0
        while time.monotonic() < end:
            try:
                os.killpg(pid, 0)
            except ProcessLookupError:
                break
            time.sleep(0.05)
        else:
            try:
                os.killpg(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
    pids_file.unlink()
    return 0


def main(argv: Optional[Sequence[str]] = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ['stop']:
        if len(argv) != 2:
            print(__doc__, file=sys.stderr)
            return 2
        return stop_dir(Path(argv[1]))
    bridge_args: List[str] = []
    if '--' in argv:
        i = argv.index('--')
        argv, bridge_args = argv[:i], argv[i + 1:]
    ap = argparse.ArgumentParser(prog='run_emulated', description=__doc__.split('\n')[0])
    ap.add_argument('mode', choices=['serial', 'sysfs'])
    ap.add_argument('--root')
    ap.add_argument('--test-model', default='delta_wing')
    ap.add_argument('--plant', default='experiment')
    ap.add_argument('--params-file')
    ap.add_argument('--detach', action='store_true')
    ap.add_argument('--emulator-arg', action='append', default=[])
    args = ap.parse_args(argv)
    if not os.environ.get('ROS_DOMAIN_ID'):
        print('run_emulated: export ROS_DOMAIN_ID first', file=sys.stderr)
        return 2
    try:
        find_executable(PACKAGE, 'hw_bridge')
    except FileNotFoundError as exc:
        print(f'run_emulated: {exc}', file=sys.stderr)
        return 1
    root = Path(args.root) if args.root else Path(tempfile.mkdtemp(prefix=f'wdm_emulated_{args.mode}_'))
    exit_on_signals()
    sup = Supervisor(root)
    try:
        start_rig(sup, args.mode, root, args.test_model, args.plant, args.params_file, args.emulator_arg,
                  bridge_args, detached=args.detach)
        by = {p.name: p.pid for p in sup.procs}
        (root / 'pids').write_text(f'{by["bridge"]} {by["emulator"]}\n')
        print(f'run_emulated: ready mode={args.mode} root={root} bridge_pid={by["bridge"]} '
              f'emulator_pid={by["emulator"]} domain={os.environ["ROS_DOMAIN_ID"]}', flush=True)
        if args.detach:
            sup.procs.clear()        # left running; `run_emulated stop DIR` ends them
            return 0
        sup.watch(float('inf'))
    except NodeFailed as exc:
        print(f'run_emulated: {exc}', file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 0
    finally:
        sup.close()                  # the bridge (started after the emulator) is stopped first
        if not args.detach:
            (root / 'pids').unlink(missing_ok=True)
    return 1


if __name__ == '__main__':
    sys.exit(main())
