"""Timing anchors for the controller-loop benchmark: what this machine can do.

* ``plain_loop``: a plain Python loop sleeping to absolute deadlines (the
  machine's limit for a Python periodic task);
* ``rclpy_timer``: a bare rclpy timer with an empty callback on a
  SingleThreadedExecutor (the limit for a timer-driven rclpy node).

Both return the wall-clock (monotonic) times of each tick in seconds.
"""

from __future__ import annotations

import time
from typing import List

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


def rclpy_timer(n_periods: int, period_s: float) -> List[float]:
    """Tick a bare rclpy timer ``n_periods`` times; return the callback times (monotonic, s)."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    context = rclpy.context.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('bench_bare_timer', context=context)
    ticks: List[float] = []

    def on_timer() -> None:
        ticks.append(time.monotonic())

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
