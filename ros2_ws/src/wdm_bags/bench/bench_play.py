#!/usr/bin/env python3
"""Player timing benchmark: inter-message intervals on replay against the recorded ones.

  python ros2_ws/src/wdm_bags/bench/bench_play.py                 # 61.03 Hz and 1 kHz, 20 s each
  python ros2_ws/src/wdm_bags/bench/bench_play.py --hz 1000 --duration 60 --rate 2

Writes a bag with our writer (EncoderReading at --hz, log times exactly periodic), plays it
with the installed `play --timing-log`, and receives it in this process.  Reports, in ms:
the interval error (played interval - recorded interval / rate) at the publish call and at
the subscriber, the schedule error (publish time - ideal time, from the first message), and
the total duration error.  Needs `source scripts/env.sh`; uses $ROS_DOMAIN_ID.
"""

import argparse
import csv
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
WS = HERE.parents[2]


def stats(x_ms: np.ndarray) -> str:
    a = np.abs(x_ms)
    return (f'p50 {np.percentile(a, 50):.3f}  p95 {np.percentile(a, 95):.3f}  '
            f'p99 {np.percentile(a, 99):.3f}  max {a.max():.3f}')


def one_run(hz: float, duration: float, rate: float, tmp: Path) -> bool:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from wdm_bags.synthetic import SyntheticBag
    from wdm_msgs.msg import EncoderReading
    bag_dir = tmp / f'play_{hz:g}hz'
    bag = SyntheticBag(bag_dir)
    n = int(duration * hz)
    for i in range(n):
        bag.encoder(1000.0 + i / hz, 0.0, i)
    bag.close()

    node = rclpy.create_node('bench_play_listener')
    got = []
    node.create_subscription(EncoderReading, '/wdm/encoder',
                             lambda m: got.append((m.counts, time.monotonic_ns())),
                             QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    stop = []
    th = threading.Thread(target=lambda: [ex.spin_once(timeout_sec=0.05) for _ in iter(
        lambda: bool(stop), True)], daemon=True)
    th.start()
    log = tmp / f'timing_{hz:g}.csv'
    play = WS / 'install' / 'wdm_bags' / 'lib' / 'wdm_bags' / 'play'
    res = subprocess.run([str(play), str(bag_dir), '--rate', str(rate), '--timing-log',
                          str(log), '--wait-subscribers', '10', '--delay', '0.5'],
                         capture_output=True, text=True, timeout=duration / rate + 60)
    time.sleep(0.5)
    stop.append(1)
    th.join(timeout=5)
    node.destroy_node()
    rows = list(csv.DictReader(open(log)))
    t_log = np.array([int(r['log_time_ns']) for r in rows]) / 1e6 / rate
    t_pub = np.array([int(r['wall_ns']) for r in rows]) / 1e6
    recv = np.array([t for _, t in sorted(got)]) / 1e6
    d_pub = np.diff(t_pub) - np.diff(t_log)
    sched = (t_pub - t_pub[0]) - (t_log - t_log[0])
    print(f'\n== {n} messages at {hz:g} Hz, rate {rate:g} (play exit {res.returncode}, '
          f'received {len(got)}/{n})')
    print(f'interval error at publish (ms):    {stats(d_pub)}')
    if len(recv) == n:
        print(f'interval error at subscriber (ms): {stats(np.diff(recv) - np.diff(t_log))}')
    print(f'schedule error at publish (ms):    {stats(sched)}')
    print(f'total duration error (ms): {(t_pub[-1] - t_pub[0]) - (t_log[-1] - t_log[0]):+.3f}')
    return res.returncode == 0 and len(got) == n


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('--hz', type=float, action='append', help='message rate(s) in the bag')
    p.add_argument('--duration', type=float, default=20.0)
    p.add_argument('--rate', type=float, default=1.0)
    args = p.parse_args()
    import rclpy
    rclpy.init()
    ok = True
    with tempfile.TemporaryDirectory(prefix='wdm_bench_play_') as tmp:
        for hz in args.hz or [61.03, 1000.0]:
            ok &= one_run(hz, args.duration, args.rate, Path(tmp))
    rclpy.try_shutdown()
    print('\nRESULT:', 'all messages delivered' if ok else 'LOST MESSAGES OR PLAY FAILED')
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
