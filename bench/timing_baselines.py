"""Timing anchors for the controller-loop benchmark: what this machine can do.

* ``plain_loop``: a plain Python loop sleeping to absolute deadlines (the
  machine's limit for a Python periodic task);
* ``rclpy_timer``: a bare rclpy timer with an empty callback on a
  SingleThreadedExecutor (the limit for a timer-driven rclpy node).

Both return the wall-clock (monotonic) times of each tick in seconds.
"""

from __future__ import annotations

import time
from typing import List, Optional

import numpy as np


def plain_loop(n_periods: int, period_s: float) -> List[float]:
    """Tick ``n_periods`` times at ``period_s`` (s) by sleeping to absolute deadlines; return tick times (s)."""
    ticks: List[float] = []
    t0 = time.monotonic()
    for k in range(1, n_periods + 1):
        deadline = t0 + k * period_s
        remaining = deadline - time.monotonic()
        if remaining > 0:
            time.sleep(remaining)
        ticks.append(time.monotonic())
    return ticks


def rclpy_timer(n_periods: int, period_s: float, cpu_marks: Optional[List[float]] = None) -> List[float]:
    """Tick a bare rclpy timer ``n_periods`` times; return the callback times (monotonic, s).

    ``cpu_marks``, if given, receives time.process_time() (s) at the first tick (CPU after start-up).
    """
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    context = rclpy.context.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('bench_bare_timer', context=context)
    ticks: List[float] = []

    def on_timer() -> None:
        ticks.append(time.monotonic())
        if cpu_marks is not None and len(ticks) == 1:
            cpu_marks.append(time.process_time())

    node.create_timer(period_s, on_timer)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        while len(ticks) < n_periods:
            executor.spin_once(timeout_sec=1.0)
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)
    return ticks[:n_periods]


def period_error_stats(ticks_s: List[float], period_s: float) -> dict:
    """|period - nominal| statistics in ms: p50, p99, max, and the number of periods."""
    periods = np.diff(np.asarray(ticks_s, dtype=float))
    err_ms = np.abs(periods - period_s) * 1e3
    return {
        'n': int(err_ms.size),
        'p50_ms': float(np.percentile(err_ms, 50)),
        'p99_ms': float(np.percentile(err_ms, 99)),
        'max_ms': float(err_ms.max()),
    }


def main(argv=None) -> int:
    """CLI, so the anchors run as their own processes beside the rig:
    ``python bench/timing_baselines.py plain|rclpy --n N --out ticks.json`` (ticks in s, CPU s of the process).
    """
    import argparse
    import json

    ap = argparse.ArgumentParser(description='timing anchors: plain absolute-deadline loop, bare rclpy timer')
    ap.add_argument('which', choices=('plain', 'rclpy'))
    ap.add_argument('--n', type=int, default=3000, help='periods')
    ap.add_argument('--period', type=float, default=1.0 / 61.03, help='s')
    ap.add_argument('--out', required=True)
    ap.add_argument('--fifo', type=int, default=0,
                    help='SCHED_FIFO priority for the loop (0 = normal scheduling); needs the right to set it')
    args = ap.parse_args(argv)
    fifo_applied = False
    if args.fifo:
        import os
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(args.fifo))
            fifo_applied = True
        except (OSError, AttributeError):
            pass
    marks: List[float] = []
    cpu0, wall0 = time.process_time(), time.monotonic()
    if args.which == 'plain':
        ticks = plain_loop(args.n + 1, args.period)
    else:
        ticks = rclpy_timer(args.n + 1, args.period, marks)
    cpu = time.process_time() - (marks[0] if marks else cpu0)   # CPU while ticking, after start-up
    wall = ticks[-1] - ticks[0] if marks else time.monotonic() - wall0
    with open(args.out, 'w', encoding='utf-8') as fh:
        json.dump({'which': args.which, 'fifo': args.fifo if fifo_applied else 0, 'period_s': args.period,
                   'ticks_s': ticks, 'cpu_s': cpu, 'wall_s': wall, 'wall_t0': time.time() - wall}, fh)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
