"""Run one node: init, build, spin until SIGINT/SIGTERM or until the node is done.

A node whose configuration is invalid raises ``wdm_core.errors.ConfigError``
(or one of rclpy's parameter exceptions) from its constructor; ``run_node``
prints the message naming the parameter and returns exit code 2, so the rig
never runs with a bad configuration.  So does a parameter name given in a params file or
with ``-p`` that the node does not declare (a misspelt name would otherwise be ignored and
the default used), and a missing or malformed ``--params-file`` (checked by
``wdm_ros.config_check``).

The spin adds nothing per wake-up: rclpy's ``spin_until_future_complete`` adds a
done-callback to the future on every wake-up (a leak of ~2 MB/min at 61 Hz), so
``spin_until_done`` adds one done-callback once and calls ``spin_once`` in a loop.
"""

import signal
import sys
from typing import Callable, List, Optional

import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException, ParameterException
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

from wdm_core.errors import ConfigError
from wdm_ros.config_check import check_ros_args, unknown_parameter_error

EXIT_CONFIG_ERROR = 2
STOP_POLL_S = 0.1   # s: the longest a SIGINT/SIGTERM waits for the executor to notice it

_PARAM_ERRORS = (ConfigError, InvalidParameterValueException,
                 InvalidParameterTypeException, ParameterException)


def spin_until_done(executor: Executor, node: Node, done_future: Optional[Future] = None,
                    stop: Callable[[], bool] = lambda: False, poll_s: Optional[float] = None) -> None:
    """Spin ``executor`` (which holds ``node``) until its context shuts down, it is shut down,
    ``done_future`` is done, or ``stop()`` is true (checked at least every ``poll_s`` s; None =
    only when something wakes the executor).

    Unlike ``Executor.spin_until_future_complete``, nothing accumulates per wake-up: the future
    gets one done-callback, which triggers a guard condition of ``node`` (so a future completed
    from another thread also ends the wait), and each loop turn is a plain ``spin_once``.
    """
    guard = None
    if done_future is not None:
        guard = node.create_guard_condition(lambda: None)
        done_future.add_done_callback(lambda _future: guard.trigger())
    try:
        while executor.context.ok() and not stop() and \
                not (done_future is not None and done_future.done()):
            executor.spin_once(timeout_sec=poll_s)
            if getattr(executor, '_is_shutdown', False):     # Executor.shutdown() was called
                break
    finally:
        if guard is not None:
            node.destroy_guard_condition(guard)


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
    argv = sys.argv if args is None else args
    problem = check_ros_args(argv)
    if problem:
        print(f'[{name}] refusing to start: {problem}', file=sys.stderr, flush=True)
        return EXIT_CONFIG_ERROR
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except RCLError as exc:
        print(f'[{name}] refusing to start: the ROS arguments could not be parsed ({exc}). '
              'Check every --params-file (node_name: ros__parameters: name: value) and '
              "every -p name:=value.", file=sys.stderr, flush=True)
        return EXIT_CONFIG_ERROR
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
        problem = unknown_parameter_error(node)
        if problem:
            print(f'[{name}] refusing to start: {problem}', file=sys.stderr, flush=True)
            return EXIT_CONFIG_ERROR
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        try:
            spin_until_done(executor, node, getattr(node, 'done_future', None),
                            stop=lambda: bool(stop), poll_s=STOP_POLL_S)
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
