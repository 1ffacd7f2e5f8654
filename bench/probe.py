"""The measuring subscriber: one process, one host clock, receive times of the rig topics.

``python bench/probe.py --duration S --out probe.npz`` subscribes to /wdm/encoder, /wdm/wing_cmd and
/wdm/controller_state (rig QoS, reliable) and stores, per message, its header stamp (ns) and its receive
time (time.time_ns(), the system clock, which is the ROS clock of real-time nodes), plus the
controller state's sample_age (s) and xi (NaN while holding the safe command).  It ends by itself after
``--duration`` seconds (or on SIGINT) and writes the arrays to ``--out`` (NumPy .npz).
"""
from __future__ import annotations

import argparse
import time

import numpy as np


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--duration', type=float, required=True, help='s')
    ap.add_argument('--out', required=True)
    ap.add_argument('--fifo', type=int, default=60,
                    help='SCHED_FIFO priority of the probe and its DDS threads (0 = normal), so the instrument is '
                         'not the slowest reader on a loaded machine; skipped where not permitted')
    args = ap.parse_args(argv)
    fifo = 0
    if args.fifo:
        import os
        try:   # before rclpy starts any thread: the DDS threads inherit it
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(args.fifo))
            fifo = args.fifo
        except (OSError, AttributeError):
            pass

    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

    from wdm_msgs.msg import ControllerState, EncoderReading, WingCommand
    from wdm_ros import topics
    from wdm_ros.time import stamp_to_ns

    rclpy.init()
    node = rclpy.create_node('wdm_bench_probe')
    enc, cmd, st = [], [], []
    node.create_subscription(EncoderReading, topics.ENCODER,
                             lambda m: enc.append((stamp_to_ns(m.header.stamp), time.time_ns())),
                             topics.rig_qos())
    node.create_subscription(WingCommand, topics.WING_CMD,
                             lambda m: cmd.append((stamp_to_ns(m.header.stamp), time.time_ns())),
                             topics.rig_qos())
    node.create_subscription(ControllerState, topics.CONTROLLER_STATE,
                             lambda m: st.append((stamp_to_ns(m.header.stamp), time.time_ns(),
                                                  m.sample_age, m.xi)),
                             topics.rig_qos())
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    end = time.monotonic() + args.duration
    try:
        while rclpy.ok() and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.2)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    np.savez(args.out,
             enc=np.array(enc, dtype=np.int64).reshape(-1, 2),
             cmd=np.array(cmd, dtype=np.int64).reshape(-1, 2),
             st_ns=np.array([s[:2] for s in st], dtype=np.int64).reshape(-1, 2),
             st_age=np.array([s[2] for s in st], dtype=float),
             st_xi=np.array([s[3] for s in st], dtype=float), fifo=np.array(fifo))
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
