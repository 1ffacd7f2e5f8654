"""adaptive_controller: the paper's adaptive controller at 61.03 Hz (wiring only; the logic between the
messages is wdm_core.controller_loop, the math wdm_core.control, the parameters wdm_core.control.SCHEMA).

trigger 'timer': a rate_hz timer steps with the newest /wdm/encoder sample; a sample older than
stale_periods periods (or none) -> holds safe_phi_deg, says so (throttled log, holding_safe=1 on
/wdm/estimates_array, sample_age on /wdm/controller_state).  trigger 'sample' (lockstep, use_sim_time):
one step per new encoder sample, at its stamp; a repeated stamp re-sends that step's command.  With
ready_wait_for set, the first step waits for the start-up handshake (wdm_ros.readiness).  No callback
raises: a failure sends the safe command and says why (throttled).  Live parameters (adapt, the gains,
deadband_deg, trajectory) apply at the next step after validation; a set call of any other is refused.
"""
import contextlib
import math
import sys
import time

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from std_srvs.srv import SetBool, Trigger

from wdm_controller.deadline_loop import DeadlineLoop
from wdm_core.control import RENAMED_PARAMS, SCHEMA
from wdm_core.controller_loop import LOG_PHASE_INFO, LOG_PHASE_WARN, RESEND, ControllerLoop, Output, array_labels
from wdm_core.errors import ConfigError
from wdm_core.input_guard import HOLD_STEP_ERROR
from wdm_msgs.msg import ControllerState, EncoderReading, ParameterEstimates, WingCommand
from wdm_msgs.srv import SaveEstimates
from wdm_ros import topics
from wdm_ros.params import SchemaParams
from wdm_ros.readiness import Announcer, ReadyGate, parse_wait_for, wait_all_acked
from wdm_ros.run import run_node
from wdm_ros.time import ns_to_stamp, stamp_to_ns


class AdaptiveControllerNode(SchemaParams, Node):
    def __init__(self) -> None:
        super().__init__('adaptive_controller')
        self.renamed_parameters = RENAMED_PARAMS   # a params file still using an old name: told the new one
        settings = self.declare_schema(SCHEMA)
        try:
            wait_for = parse_wait_for(settings.ready_wait_for)
        except ValueError as exc:
            raise ConfigError('ready_wait_for', str(exc)) from None
        self.core = ControllerLoop(settings, time.monotonic())
        self.controller, self.timing_mode, period = self.core.controller, settings.timing_mode, settings.period
        strict, text = self.core.spr_message()
        (self.get_logger().info if strict else self.get_logger().warn)(text)
        self.cmd_pub = self.create_publisher(WingCommand, topics.WING_CMD, topics.rig_qos())
        self.state_pub = self.create_publisher(ControllerState, topics.CONTROLLER_STATE, topics.rig_qos())
        self.est_pub = self.create_publisher(ParameterEstimates, topics.ESTIMATES, topics.estimates_qos())
        self.array_pub = self.create_publisher(Float64MultiArray, topics.ESTIMATES_ARRAY, topics.latched_qos())
        enc_sub = self.create_subscription(EncoderReading, topics.ENCODER, self._guarded(self._encoder),
                                           topics.rig_qos())
        self.announcer = Announcer(self, lambda: (enc_sub,))
        self.gate = ReadyGate(self, (self.cmd_pub, self.state_pub, self.est_pub, self.array_pub), wait_for,
                              on_open=self._guarded(lambda: self._publish(self.core.gate_opened())))
        self.create_service(SetBool, '~/set_adaptation', self._locked(self._set_adaptation))
        self.create_service(Trigger, '~/reset_estimates', self._locked(self._reset))
        self.create_service(SaveEstimates, '~/save_estimates', self._locked(self._save))
        self.last_cmd = None
        self.loop = None
        timer_step = self._guarded(lambda: self._publish(self.core.timer(self._now_ns(), time.monotonic())))
        if settings.trigger == 'timer' and self.timing_mode == 'thread':
            self.loop = DeadlineLoop(period, timer_step, ok=self.context.ok, priority=settings.thread_priority)
            self.loop.start()   # bench/, docs/benchmarks.md
            self.get_logger().info(f'control thread: {self.loop.priority_note}')
        elif settings.trigger == 'timer':
            self.create_timer(period, timer_step)
        if settings.trigger == 'timer':   # a stalled or stepped ROS clock stops the timer: steady watchdog
            self.create_timer(period, self._guarded(self._watchdog), clock=Clock(clock_type=ClockType.STEADY_TIME))
        if self.controller.start_note.startswith('cold start:'):
            self.get_logger().warn(self.controller.start_note)
        self.get_logger().info(self.core.start_summary(self.timing_mode))

    def _now_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    def _lock(self):
        return self.loop.lock if self.loop is not None else contextlib.nullcontext()

    def on_live_settings(self, settings) -> None:
        """An accepted live set call (wdm_ros.params): applied at the next step."""
        with self._lock():
            self.settings = settings
            self.core.reconfigure(settings)
        self.get_logger().info('live parameters accepted, applied at the next step')

    # -- inputs (no callback raises: a failure is a safe hold with the reason logged)
    def _guarded(self, fn):
        def callback(*args):
            try:
                fn(*args)
            except Exception as exc:   # noqa: BLE001 - whatever arrives, the rig gets the safe command
                if not self.context.ok():
                    return             # shutting down: a publish racing SIGINT/SIGTERM
                self.get_logger().error(f'{getattr(fn, "__name__", "step")} failed ({type(exc).__name__}: {exc}): '
                                        'safe command sent', throttle_duration_sec=2.0)
                with self._lock():
                    self._publish(self.core.hold(self._now_ns(), math.nan, HOLD_STEP_ERROR, str(exc)))
        return callback

    def _encoder(self, msg: EncoderReading) -> None:
        receipt = time.monotonic()
        now = None if self.core.lockstep else self._now_ns() * 1e-9
        self._publish(self.core.encoder(stamp_to_ns(msg.header.stamp), float(msg.angle), bool(msg.fault), receipt,
                                        now, self.gate.open))

    def _watchdog(self) -> None:
        with self._lock():
            self._publish(self.core.watchdog(self._now_ns(), time.monotonic()))

    # -- outputs
    def _publish(self, out) -> None:
        if out is RESEND:
            if self.last_cmd is not None:
                self.cmd_pub.publish(self.last_cmd)   # the plant may have missed it (start-up)
            return
        if not isinstance(out, Output):
            return
        for kind, text in out.logs:   # one call site per kind (rclpy's throttled logs)
            if kind == LOG_PHASE_INFO:
                self.get_logger().info(text, throttle_duration_sec=1.0)
            elif kind == LOG_PHASE_WARN:
                self.get_logger().warn(text, throttle_duration_sec=1.0)
            else:
                self.get_logger().warn(text, throttle_duration_sec=2.0)
        stamp = ns_to_stamp(out.stamp_ns)
        cmd = WingCommand(phi=out.phi, xi=out.xi, saturated=out.saturated)
        st, est = ControllerState(**out.state), ParameterEstimates(**out.estimates)
        cmd.header.stamp = st.header.stamp = est.header.stamp = stamp
        self.cmd_pub.publish(cmd)
        self.last_cmd = cmd
        self.state_pub.publish(st)
        self.est_pub.publish(est)
        arr = Float64MultiArray(data=out.array)
        labels = array_labels(self.core.settings.basis)
        arr.layout.dim = [MultiArrayDimension(label=','.join(labels), size=len(labels), stride=len(labels))]
        self.array_pub.publish(arr)

    def on_shutdown(self) -> None:
        if self.loop is not None:
            self.loop.stop()
        # the recorders have every message in their queues before this node's publishers go away
        late = wait_all_acked((self.cmd_pub, self.state_pub, self.est_pub, self.array_pub), 5.0)
        if late:
            print(f'[adaptive_controller] not acknowledged by every subscriber within 5 s: {", ".join(late)}',
                  file=sys.stderr, flush=True)

    # -- services (timing_mode thread: they take the loop's lock, so no step sees a half-changed state)
    def _locked(self, handler):
        def callback(req, resp):
            with self._lock():
                return handler(req, resp)
        return callback

    def _set_adaptation(self, req, resp):   # = a set call of the live parameter adapt (one path)
        result = self.set_parameters([Parameter('adapt', Parameter.Type.BOOL, bool(req.data))])[0]
        resp.success = result.successful
        resp.message = f'adaptation {"enabled" if req.data else "disabled"}' if result.successful else result.reason
        self.get_logger().info(resp.message)
        return resp

    def _reset(self, req, resp):
        self.core.safety.reset_estimates()
        resp.success, resp.message = True, f'estimates reset to {self.controller.estimates()}'
        self.get_logger().info(resp.message)
        return resp

    def _save(self, req, resp):
        resp.success, resp.path, resp.message = self.core.save(req.path)
        if resp.success:
            self.get_logger().info(resp.message)
        return resp


def main(args=None):
    sys.exit(run_node(AdaptiveControllerNode, args, name='adaptive_controller'))


if __name__ == '__main__':
    main()
