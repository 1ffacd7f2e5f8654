"""kill -9 of hw_bridge (sysfs backend) to the safe pulse, against the emulated sysfs tree (issue 10, point 4).

``python bench/guard_bench.py [--kills 10] [--json OUT]``: starts the sysfs emulator once, then for
each kill: an hw_bridge (autostart, no zeroing needed) following 20 deg commands from this process
until the PWM ``duty_cycle`` file holds the commanded pulse; ``kill -9`` of the bridge; the PWM
files polled every 0.2 ms: the time (monotonic) to ``duty_cycle`` = the safe pulse and to
``enable`` = 0.  Prints median and max over the kills (target for the safe pulse: 250 ms, the
serial board's failsafe).  Needs `source scripts/env.sh`, a built workspace and $ROS_DOMAIN_ID.
``measure_kill`` is shared with ``ros2_ws/src/wdm_hw_bridge/test/test_hw_guard.py``.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import signal
import statistics
import sys
import tempfile
import time
from pathlib import Path

import rclpy
from rclpy.executors import SingleThreadedExecutor

from wdm_msgs.msg import WingCommand
from wdm_ros import topics
from wdm_ros.supervisor import Supervisor

# the emulator helper of wdm_hw_bridge's tests (test code, not in the package)
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'ros2_ws' / 'src' / 'wdm_hw_bridge' / 'test'))
from hw_harness import start_emulator  # noqa: E402

SAFE_US = 1500.0                 # hw_bridge defaults: servo_neutral_us at safe_phi_deg 0
US_PER_RAD = 636.62
PHI_CMD = math.radians(20.0)     # the case: 1722 us
TARGET_S = 0.25


def bridge_args(info, *extra):
    """hw_bridge's arguments on the emulated sysfs tree: active at start, commands accepted without zeroing."""
    return ['--ros-args', '-p', 'backend:=sysfs', '-p', f'sysfs_root:={info["sysfs_root"]}',
            # encoder checks relaxed: this shared machine stalls the Python emulator for 0.5 s at times,
            # and a latched stale-data fault would stop the bridge following the command
            '-p', 'max_pitch_rate_deg_s:=3000.0', '-p', 'encoder_stale_s:=2.0', '-p', 'link_timeout_s:=2.0',
            '-p', 'autostart:=true', '-p', 'require_zero:=false', '-p', 'command_timeout_s:=0.5',
            # the guard's no-heartbeat limit (rig default 0.25 s): this shared machine stalls the bridge
            # process for longer at times, and a kill is seen at once (pipe closed) whatever the limit
            '-p', 'board_failsafe_timeout_s:=1.0', *extra]


def tree_parent():
    """Where the emulated tree goes: tmpfs (/dev/shm) when there is one, as memory-backed as sysfs;
    a tree on a disk file system makes each PWM write wait for the disk on a busy machine."""
    return '/dev/shm' if os.access('/dev/shm', os.W_OK) else None


def pwm_dir(info):
    return os.path.join(info['sysfs_root'], 'class', 'pwm', 'pwmchip0', 'pwm0')


def read_pwm(info, name):
    try:
        with open(os.path.join(pwm_dir(info), name)) as fh:
            return fh.read().strip()
    except OSError:
        return ''


class Commander:
    """Publishes /wdm/wing_cmd from this process (the controller's part)."""

    def __init__(self, ctx):
        self.node = rclpy.create_node('guard_bench_cmd', context=ctx)
        self.pub = self.node.create_publisher(WingCommand, topics.WING_CMD, topics.rig_qos())
        self.ex = SingleThreadedExecutor(context=ctx)
        self.ex.add_node(self.node)

    def until(self, pred, timeout_s, phi=PHI_CMD, rate_hz=61.0):
        """Publish ``phi`` (rad) at ``rate_hz`` until ``pred()``; False on timeout."""
        t_end = time.monotonic() + timeout_s
        while time.monotonic() < t_end:
            msg = WingCommand(phi=phi)
            msg.header.stamp = self.node.get_clock().now().to_msg()
            self.pub.publish(msg)
            self.ex.spin_once(timeout_sec=1.0 / rate_hz)
            if pred():
                return True
        return False

    def close(self):
        self.ex.remove_node(self.node)
        self.node.destroy_node()


def commanded_ns(phi=PHI_CMD):
    return str(int(round((SAFE_US + US_PER_RAD * phi) * 1000.0)))


def measure_kill(sup, info, commander, name, timeout_s=5.0, group=False):
    """Start a bridge (supervisor ``sup``, process ``name``: log ``<sup.log_dir>/<name>.log``), bring the PWM
    to the commanded pulse, kill -9 it (``group``: its whole process group, as a terminal or a service
    manager would; else the bridge alone); return (s to duty_cycle = safe, s to enable = 0), both None when
    not reached within ``timeout_s``."""
    bridge = sup.start(name, 'wdm_hw_bridge', 'hw_bridge', bridge_args(info))
    try:
        at_cmd = commander.until(lambda: read_pwm(info, 'duty_cycle') == commanded_ns()
                                 and read_pwm(info, 'enable') == '1', 30.0)
        if not at_cmd:
            raise RuntimeError(f'the bridge never followed the command; see {bridge.log}')
        time.sleep(0.05)
        safe_ns = str(int(round(SAFE_US * 1000.0)))
        t0 = time.monotonic()
        if group:
            os.killpg(bridge.pid, signal.SIGKILL)
        else:
            os.kill(bridge.pid, signal.SIGKILL)
        t_safe = t_off = t_gone = None
        while time.monotonic() - t0 < timeout_s and t_off is None:
            now = time.monotonic() - t0
            if t_gone is None and bridge.poll() is not None:
                t_gone = now
            if t_safe is None and read_pwm(info, 'duty_cycle') == safe_ns:
                t_safe = now
            if t_safe is not None and read_pwm(info, 'enable') == '0':
                t_off = now
            time.sleep(0.0002)
        if os.environ.get('WDM_GUARD_TRACE'):
            print(f'    kill at monotonic {t0:.6f}, bridge exited after {t_gone}', flush=True)
        return t_safe, t_off
    finally:
        sup.stop(bridge)          # reaped (SIGKILL to what is left of its group; the guard has its own session)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--kills', type=int, default=10)
    ap.add_argument('--json', help='write the results here')
    args = ap.parse_args(argv)
    if not os.environ.get('ROS_DOMAIN_ID'):
        print('guard_bench: export ROS_DOMAIN_ID first (a domain of your own)', file=sys.stderr)
        return 2
    work = tempfile.mkdtemp(prefix='wdm_guard_bench_', dir=tree_parent())
    sup = Supervisor(work, dict(os.environ, PYTHONUNBUFFERED='1'))
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=sup.domain_id)
    _, info = start_emulator(sup, 'sysfs', work)
    commander = Commander(ctx)
    results = []
    try:
        for k in range(args.kills):
            t_safe, t_off = measure_kill(sup, info, commander, f'bridge_{k}')
            results.append({'safe_s': t_safe, 'off_s': t_off})
            print(f'  kill {k + 1:2d}: safe pulse after {1e3 * t_safe:6.1f} ms, output off after '
                  f'{1e3 * t_off:6.1f} ms' if t_safe is not None and t_off is not None else
                  f'  kill {k + 1:2d}: NOT SAFE within 5 s (safe {t_safe}, off {t_off})', flush=True)
    finally:
        commander.close()
        rclpy.shutdown(context=ctx)
        sup.close()
    safe = [r['safe_s'] for r in results if r['safe_s'] is not None]
    off = [r['off_s'] for r in results if r['off_s'] is not None]
    ok = len(safe) == len(results) and bool(safe) and max(safe) < TARGET_S
    if safe and off:
        print(f'kill -9 -> safe pulse: median {1e3 * statistics.median(safe):.1f} ms, max {1e3 * max(safe):.1f} ms '
              f'over {len(results)} kills (target < {1e3 * TARGET_S:.0f} ms); output off: median '
              f'{1e3 * statistics.median(off):.1f} ms, max {1e3 * max(off):.1f} ms (safe_hold_s 0.3 later)')
    if args.json:
        with open(args.json, 'w') as fh:
            json.dump({'kills': results, 'target_s': TARGET_S}, fh, indent=1)
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
