"""Run one node: init, build, spin until SIGINT/SIGTERM or until the node is done.

A node whose configuration is invalid raises ``wdm_core.errors.ConfigError``
(or one of rclpy's parameter exceptions) from its constructor; ``run_node``
prints the message naming the parameter and returns exit code 2, so the rig
never runs with a bad configuration.
"""

import signal
import sys
from typing import Callable, List, Optional

import rclpy
from rclpy.exceptions import (InvalidParameterTypeException,
                              InvalidParameterValueException,
                              ParameterException)
from rclpy._rclpy_pybind11 import RCLError
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from wdm_core.errors import ConfigError

EXIT_CONFIG_ERROR = 2
STOP_POLL_S = 0.1   # s: the longest a SIGINT/SIGTERM waits for the executor to notice it

_PARAM_ERRORS = (ConfigError, InvalidParameterValueException,
                 InvalidParameterTypeException, ParameterException)


def run_node(make_node: Callable[[], Node], args: Optional[List[str]] = None,
             name: str = 'wdm') -> int:
    """Initialise rclpy, build the node, spin it, shut down; return the process exit code.

    SIGINT and SIGTERM end the spin (checked every ``STOP_POLL_S``) while the context
    is still valid, so ``on_shutdown()`` can still talk to the middleware (e.g. wait
    until every subscriber acknowledged the last messages); the node is then
    destroyed and rclpy shut down.
    A node that ends its run by itself (e.g. a lockstep simulation reaching its
    end time) gives itself an attribute ``done_future`` (an ``rclpy.task.Future``)
    and completes it; the exit code is then ``node.exit_code`` (default 0).
    Call ``on_shutdown()`` of the node, if it has one, before destroying it
    (e.g. to drive a servo to its safe position or close a file).
    """
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = []
    previous = {sig: signal.signal(sig, lambda signum, _frame: stop.append(signum))
                for sig in (signal.SIGINT, signal.SIGTERM)}
    node = None
    try:
        try:
            node = make_node()
        except _PARAM_ERRORS as exc:
            print(f'[{name}] refusing to start: {exc}', file=sys.stderr, flush=True)
            return EXIT_CONFIG_ERROR
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        done_future = getattr(node, 'done_future', None)
        try:
            while not stop and rclpy.ok() and not (done_future is not None and done_future.done()):
                executor.spin_once(timeout_sec=STOP_POLL_S)
        except RCLError:
            # The context shut down while the executor built its wait set ('context is not valid'):
            # that is a requested shutdown, not a failure.
            if rclpy.ok():
                raise
        return int(getattr(node, 'exit_code', 0) or 0)
    except (KeyboardInterrupt, ExternalShutdownException):
        return int(getattr(node, 'exit_code', 0) or 0)
    finally:
        if node is not None:
            hook = getattr(node, 'on_shutdown', None)
            if callable(hook):
                hook()
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
