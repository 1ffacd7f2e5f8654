"""adaptive_controller: the paper's adaptive controller at 61.03 Hz (wiring only; math in wdm_core.control).

trigger 'timer': a rate_hz timer steps with the newest /wdm/encoder sample; a sample older than
stale_periods periods (or none) -> holds safe_phi_deg, says so (throttled log, holding_safe=1 on
/wdm/estimates_array, sample_age on /wdm/controller_state).  trigger 'sample' (lockstep, use_sim_time):
one step per new encoder sample, at its stamp; a repeated stamp re-sends that step's command.  With
ready_wait_for set, the first step waits for the start-up handshake (wdm_ros.readiness).
Every sample passes the input guard (wdm_core.input_guard) and every step the fault/resume protocol
(wdm_core.resume); no callback raises: a failure sends the safe command and says why (throttled).
"""
import contextlib
import math
import sys
import time

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from std_srvs.srv import SetBool, Trigger

from wdm_controller.deadline_loop import DeadlineLoop, check_timing_mode
from wdm_controller.params import SPECS
from wdm_core import basis
from wdm_core.control import RENAMED_PARAMS, save_estimates_yaml, settings_from_params, spr_report
from wdm_core.errors import ConfigError
from wdm_core.input_guard import (
    HOLD_NAMES,
    HOLD_NONE,
    HOLD_STALE,
    HOLD_STEP_ERROR,
    InputGuard,
    guard_config_from_params,
)
from wdm_core.resume import FaultResume, resume_config_from_params
from wdm_msgs.msg import ControllerState, EncoderReading, ParameterEstimates, WingCommand
from wdm_msgs.srv import SaveEstimates
from wdm_ros import topics
from wdm_ros.params import declare_params
from wdm_ros.readiness import Announcer, ReadyGate, parse_wait_for, wait_all_acked
from wdm_ros.run import run_node
from wdm_ros.time import ns_to_stamp, stamp_to_ns

#: Labels of /wdm/estimates_array (std_msgs/Float64MultiArray) after the estimates beta_<name>, one per basis
#: function (wdm_core.basis), in order; all of them in layout.dim[0].label.
#: (t: s since the controller's first step; stamp: header stamp of the step, s, the sort key for tools)
ARRAY_TAIL = ('inertia_ratio', 'inertia', 'adapting', 'in_deadband', 'holding_safe', 'sample_age', 't', 'stamp')


class AdaptiveControllerNode(Node):
    def __init__(self) -> None:
        super().__init__('adaptive_controller')
        self.renamed_parameters = RENAMED_PARAMS   # a params file still using an old name: told the new one
        values = declare_params(self, SPECS)
        self.timing_mode = check_timing_mode(values.pop('timing_mode'))
        thread_priority = values.pop('thread_priority')
        try:
            wait_for = parse_wait_for(values.pop('ready_wait_for'))
        except ValueError as exc:
            raise ConfigError('ready_wait_for', str(exc)) from None
        self.settings = settings_from_params(values)
        self.controller = self.settings.make_controller()
        self.basis_names = list(self.settings.config.basis)
        self.array_labels = basis.labels(self.basis_names) + ARRAY_TAIL
        self.period = 1.0 / self.settings.rate_hz
        self.guard = InputGuard(guard_config_from_params(values, self.period, self.settings.stale_periods))
        self.safety = FaultResume(self.controller, resume_config_from_params(values, self.period))
        cfg = self.settings.config
        kp, kd = (cfg.kp, cfg.kd) if cfg.pd_form == 'inertia_scaled' else (cfg.kp / self.controller.j_nom,
                                                                            cfg.kd / self.controller.j_nom)
        spr = spr_report(kp, kd, cfg.ke)
        (self.get_logger().info if spr.strict else self.get_logger().warn)(f'SPR check: {spr.message}')
        self.cmd_pub = self.create_publisher(WingCommand, topics.WING_CMD, topics.rig_qos())
        self.state_pub = self.create_publisher(ControllerState, topics.CONTROLLER_STATE, topics.rig_qos())
        self.est_pub = self.create_publisher(ParameterEstimates, topics.ESTIMATES, topics.estimates_qos())
        self.array_pub = self.create_publisher(Float64MultiArray, topics.ESTIMATES_ARRAY, topics.latched_qos())
        enc_sub = self.create_subscription(EncoderReading, topics.ENCODER, self._on_encoder, topics.rig_qos())
        self.announcer = Announcer(self, lambda: (enc_sub,))
        self.gate = ReadyGate(self, (self.cmd_pub, self.state_pub, self.est_pub, self.array_pub), wait_for,
                              on_open=self._guarded(self._on_gate_open))
        self.create_service(SetBool, '~/set_adaptation', self._locked(self._set_adaptation))
        self.create_service(Trigger, '~/reset_estimates', self._locked(self._reset))
        self.create_service(SaveEstimates, '~/save_estimates', self._locked(self._save))
        self.sample = None          # (stamp_ns, theta, monotonic receipt s) of the newest accepted sample
        self.reject = HOLD_NONE     # a sample was rejected since the last timer step (its reason)
        self.last_tick = time.monotonic()  # monotonic s of the last timer step (the watchdog's reference)
        self.phase_logged = None
        self.used_ns = None         # stamp of the sample used by the last step
        self.last_cmd = None
        self.t_start = None
        self.holding = False
        self.loop = None
        if self.settings.trigger == 'timer' and self.timing_mode == 'thread':
            self.loop = DeadlineLoop(self.period, self._on_timer, ok=self.context.ok, priority=thread_priority)
            self.loop.start()   # bench/, docs/benchmarks.md
            self.get_logger().info(f'control thread: {self.loop.priority_note}')
        elif self.settings.trigger == 'timer':
            self.create_timer(self.period, self._on_timer)
        if self.settings.trigger == 'timer':   # a stalled or stepped ROS clock stops the timer: steady watchdog
            self.create_timer(self.period, self._guarded(self._watchdog), clock=Clock(clock_type=ClockType.STEADY_TIME))
        note = self.controller.start_note
        if note.startswith('cold start:'):
            self.get_logger().warn(note)
        self.get_logger().info(
            f"trigger={self.settings.trigger} timing_mode={self.timing_mode} rate={self.settings.rate_hz} Hz "
            f"trajectory={self.settings.trajectory} "
            f"g1={cfg.g1} g2={cfg.g2} pd_form={cfg.pd_form} estimates={self.controller.estimates()}"
            + f' ({note.split(":")[0].split(" (")[0]})')

    # -- inputs (no callback raises: a failure is a safe hold with the reason logged)
    def _guarded(self, fn):
        def callback(*args):
            try:
                fn(*args)
            except Exception as exc:   # noqa: BLE001 - whatever arrives, the rig gets the safe command
                if not self.context.ok():
                    return             # shutting down: a publish racing SIGINT/SIGTERM
                self.get_logger().error(f'{fn.__name__} failed ({type(exc).__name__}: {exc}): safe command sent',
                                        throttle_duration_sec=2.0)
                with self.loop.lock if self.loop is not None else contextlib.nullcontext():
                    self._hold_safe(self.get_clock().now().nanoseconds, math.nan, HOLD_STEP_ERROR, str(exc))
        return callback

    def _on_encoder(self, msg: EncoderReading) -> None:
        self._guarded(self._encoder)(msg)

    def _encoder(self, msg: EncoderReading) -> None:
        ns, receipt, lockstep = stamp_to_ns(msg.header.stamp), time.monotonic(), self.settings.trigger == 'sample'
        if self.used_ns is not None and ns <= self.used_ns:
            if ns == self.used_ns and self.last_cmd is not None:
                self.cmd_pub.publish(self.last_cmd)   # the plant may have missed it (start-up)
            return
        now = None if lockstep else self.get_clock().now().nanoseconds * 1e-9
        code = self.guard.check(msg.angle, ns * 1e-9, receipt, now, bool(msg.fault))
        if code != HOLD_NONE:
            self.get_logger().warn(f'encoder sample rejected: {self.guard.last_reason} ({self.guard.rejected} so far)',
                                   throttle_duration_sec=2.0)
            if lockstep:
                self.used_ns = ns
                self._hold_safe(ns, 0.0, code, self.guard.last_reason)
            else:
                self.reject = code
            return
        self.sample = (ns, float(msg.angle), receipt)
        if lockstep and self.used_ns is None and not self.gate.open:
            return   # the first step waits for the handshake (_on_gate_open takes this sample)
        if lockstep:
            self._step(ns, float(msg.angle), age=0.0, new_sample=True)

    def _on_gate_open(self) -> None:
        if self.settings.trigger == 'sample' and self.sample is not None and self.used_ns is None:
            self._step(self.sample[0], self.sample[1], age=0.0, new_sample=True)

    def _on_timer(self) -> None:
        self._guarded(self._timer_step)()

    def _timer_step(self) -> None:
        self.last_tick = time.monotonic()
        now_ns = self.get_clock().now().nanoseconds
        ns, theta, receipt = self.sample if self.sample is not None else (None, math.nan, None)
        code, age = self.guard.freshness(None if ns is None else ns * 1e-9, receipt, now_ns * 1e-9, time.monotonic())
        pending, self.reject = self.reject, HOLD_NONE
        if pending != HOLD_NONE or code != HOLD_NONE:
            self._hold_safe(now_ns, age, pending or code, self.guard.last_reason if pending else '')
            return
        self._step(now_ns, theta, age, ns != self.used_ns, sample_ns=ns)

    def _watchdog(self) -> None:
        with self.loop.lock if self.loop is not None else contextlib.nullcontext():
            quiet = time.monotonic() - self.last_tick
            if quiet > self.guard.cfg.stale_age:   # then the safe command at the control rate
                self._hold_safe(self.get_clock().now().nanoseconds, math.inf, HOLD_STALE,
                                f'no control step for {quiet * 1e3:.0f} ms (ROS clock stalled or stepped?)')

    # -- the step
    def _log_phase(self, reason: int, detail: str) -> None:
        phase = (self.safety.phase, reason)
        if phase != self.phase_logged:
            self.phase_logged = phase
            name = ('run', 'hold', 'ramp')[self.safety.phase]
            if reason == HOLD_NONE:   # (one call site per severity: rclpy's throttled log requires it)
                self.get_logger().info(f'phase {name}: controlling' + (', adaptation frozen' * (name == 'ramp')),
                                       throttle_duration_sec=1.0)
            else:
                self.get_logger().warn(f'phase {name}: holding phi = {math.degrees(self.settings.safe_phi):.2f} deg, '
                                       f'{HOLD_NAMES[reason]}' + (f' ({detail})' if detail else ''),
                                       throttle_duration_sec=1.0)

    def _step(self, t_ns: int, theta: float, age: float, new_sample: bool, sample_ns=None) -> None:
        self.used_ns = t_ns if sample_ns is None else sample_ns
        if self.t_start is None:
            self.t_start = t_ns
        t = (t_ns - self.t_start) * 1e-9
        out = self.safety.step(t, theta, new_sample)
        if out.result is None:
            self._hold_safe(t_ns, age, out.reason, out.detail, out)
            return
        res = out.result
        self.holding = False
        self._log_phase(HOLD_NONE, '')
        stamp = ns_to_stamp(t_ns)
        cmd = WingCommand(phi=res.phi, xi=res.m_a2 * res.phi, saturated=res.saturated)
        cmd.header.stamp = stamp
        self.cmd_pub.publish(cmd)
        self.last_cmd = cmd
        st = ControllerState(theta_d=res.theta_d, theta_d_dot=res.theta_d_dot, theta_d_ddot=res.theta_d_ddot,
                             theta=res.theta, theta_dot=res.theta_dot, theta_ddot=res.theta_ddot, e=res.e,
                             e_dot=res.e_dot, e1=res.e1, xi=res.xi, phi_cmd=res.phi_cmd,
                             maneuver_cycle=res.cycle, sample_age=age, rejected_samples=self.guard.rejected,
                             hold_reason=HOLD_NONE, resume_phase=out.phase)
        st.header.stamp = stamp
        self.state_pub.publish(st)
        self._publish_estimates(stamp, t, res.adapting, res.in_deadband, age)

    def _hold_safe(self, now_ns: int, age: float, reason: int, detail: str = '', out=None) -> None:
        """Send the safe command (the protocol holds for ``reason``, a HOLD_* code)."""
        t = math.nan if self.t_start is None else (now_ns - self.t_start) * 1e-9
        out = out or self.safety.hold(t, reason, detail)
        self.holding = True
        self._log_phase(reason, detail)
        stamp = ns_to_stamp(max(now_ns, 0))
        cmd = WingCommand(phi=self.settings.safe_phi, xi=math.nan, saturated=False)
        cmd.header.stamp = stamp
        self.cmd_pub.publish(cmd)
        self.last_cmd = cmd
        st = ControllerState(phi_cmd=self.settings.safe_phi, xi=math.nan, e=math.nan, e_dot=math.nan, e1=math.nan,
                             sample_age=age, rejected_samples=self.guard.rejected, hold_reason=out.reason,
                             resume_phase=out.phase)
        st.header.stamp = stamp
        self.state_pub.publish(st)
        self._publish_estimates(stamp, math.nan, self.controller.adapting, False, age)

    def _publish_estimates(self, stamp, t: float, adapting: bool, in_deadband: bool, age: float) -> None:
        est = self.controller.estimates()
        msg = ParameterEstimates(beta=est['beta'], inertia_ratio=est['inertia_ratio'], inertia=est['inertia'],
                                 adapting=adapting, in_deadband=in_deadband, basis_names=self.basis_names,
                                 **self.controller.excitation())
        msg.header.stamp = stamp
        self.est_pub.publish(msg)
        arr = Float64MultiArray()
        arr.layout.dim = [MultiArrayDimension(label=','.join(self.array_labels), size=len(self.array_labels),
                                              stride=len(self.array_labels))]
        arr.data = [*est['beta'], est['inertia_ratio'], est['inertia'], float(adapting), float(in_deadband),
                    float(self.holding), age, t, stamp.sec + stamp.nanosec * 1e-9]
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
            with self.loop.lock if self.loop is not None else contextlib.nullcontext():
                return handler(req, resp)
        return callback

    def _set_adaptation(self, req, resp):
        self.safety.set_adapting(bool(req.data))
        resp.success, resp.message = True, f'adaptation {"enabled" if req.data else "disabled"}'
        self.get_logger().info(resp.message)
        return resp

    def _reset(self, req, resp):
        self.safety.reset_estimates()
        resp.success, resp.message = True, f'estimates reset to {self.controller.estimates()}'
        self.get_logger().info(resp.message)
        return resp

    def _save(self, req, resp):
        path = req.path or self.settings.estimates_file
        resp.path = path
        if not path:
            resp.success, resp.message = False, 'no path given and parameter estimates_file is empty'
            return resp
        try:
            save_estimates_yaml(path, self.controller.estimates())
        except OSError as exc:
            resp.success, resp.message = False, f'cannot write {path}: {exc}'
            return resp
        resp.success, resp.message = True, f'estimates saved to {path}'
        self.get_logger().info(resp.message)
        return resp


def main(args=None):
    sys.exit(run_node(AdaptiveControllerNode, args, name='adaptive_controller'))


if __name__ == '__main__':
    main()
