"""adaptive_controller: the paper's adaptive controller at 61.03 Hz (wiring only; math in wdm_core.control).

trigger 'timer': a rate_hz timer steps with the newest /wdm/encoder sample; a sample older than
stale_periods periods (or none) -> holds safe_phi_deg, says so (throttled log, holding_safe=1 on
/wdm/estimates_array, sample_age on /wdm/controller_state).  trigger 'sample' (lockstep, use_sim_time):
one step per new encoder sample, at its stamp; a repeated stamp re-sends that step's command.  With
ready_wait_for set, the first step waits for the start-up handshake (wdm_ros.readiness).
"""
import contextlib
import math
import sys

from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from std_srvs.srv import SetBool, Trigger
from rclpy.node import Node
from wdm_msgs.msg import ControllerState, EncoderReading, ParameterEstimates, WingCommand
from wdm_msgs.srv import SaveEstimates

from wdm_core.control import save_estimates_yaml, settings_from_params, spr_report
from wdm_controller.deadline_loop import DeadlineLoop, check_timing_mode
from wdm_controller.params import SPECS
from wdm_ros import topics
from wdm_core.errors import ConfigError
from wdm_ros.params import declare_params
from wdm_ros.readiness import Announcer, ReadyGate, parse_wait_for, wait_all_acked
from wdm_ros.run import run_node
from wdm_ros.time import ns_to_stamp, stamp_to_ns

#: Labels of /wdm/estimates_array (std_msgs/Float64MultiArray), in order; also in layout.dim[0].label.
ARRAY_LABELS = ('beta0', 'beta1', 'beta2', 'beta3', 'inertia_ratio', 'inertia', 'adapting', 'in_deadband',
                'holding_safe', 'sample_age', 't', 'stamp')
#: (t: s since the controller's first step; stamp: header stamp of the step, s, the sort key for tools)


class AdaptiveControllerNode(Node):
    def __init__(self) -> None:
        super().__init__('adaptive_controller')
        values = declare_params(self, SPECS)
        self.timing_mode = check_timing_mode(values.pop('timing_mode'))
        thread_priority = values.pop('thread_priority')
        try:
            wait_for = parse_wait_for(values.pop('ready_wait_for'))
        except ValueError as exc:
            raise ConfigError('ready_wait_for', str(exc)) from None
        self.settings = settings_from_params(values)
        self.controller = self.settings.make_controller()
        cfg = self.settings.config
        kp, kd = (cfg.kp, cfg.kd) if cfg.pd_form == 'inertia_scaled' else (cfg.kp / self.controller.j_nom,
                                                                            cfg.kd / self.controller.j_nom)
        spr = spr_report(kp, kd, cfg.ke)
        (self.get_logger().info if spr.strict else self.get_logger().warn)(f'SPR check: {spr.message}')
        self.period = 1.0 / self.settings.rate_hz
        self.cmd_pub = self.create_publisher(WingCommand, topics.WING_CMD, topics.rig_qos())
        self.state_pub = self.create_publisher(ControllerState, topics.CONTROLLER_STATE, topics.rig_qos())
        self.est_pub = self.create_publisher(ParameterEstimates, topics.ESTIMATES, topics.estimates_qos())
        self.array_pub = self.create_publisher(Float64MultiArray, topics.ESTIMATES_ARRAY, topics.latched_qos())
        enc_sub = self.create_subscription(EncoderReading, topics.ENCODER, self._on_encoder, topics.rig_qos())
        self.announcer = Announcer(self, lambda: (enc_sub,))
        self.gate = ReadyGate(self, (self.cmd_pub, self.state_pub, self.est_pub, self.array_pub), wait_for,
                              on_open=self._on_gate_open)
        self.create_service(SetBool, '~/set_adaptation', self._locked(self._set_adaptation))
        self.create_service(Trigger, '~/reset_estimates', self._locked(self._reset))
        self.create_service(SaveEstimates, '~/save_estimates', self._locked(self._save))
        self.sample = None          # (stamp_ns, theta)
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
        loaded = self.settings.estimates_file if self.controller.estimates() != self._cold() else ''
        self.get_logger().info(
            f"trigger={self.settings.trigger} timing_mode={self.timing_mode} rate={self.settings.rate_hz} Hz "
            f"trajectory={self.settings.trajectory} "
            f"g1={cfg.g1} g2={cfg.g2} pd_form={cfg.pd_form} estimates={self.controller.estimates()}"
            + (f' (warm start from {loaded})' if loaded else ' (cold start)'))

    def _cold(self) -> dict:
        cfg = self.settings.config
        return {'beta': list(cfg.beta0), 'inertia_ratio': cfg.inertia_ratio0,
                'inertia': cfg.inertia_ratio0 * self.controller.j_nom, 'j_nom': self.controller.j_nom}

    # -- inputs
    def _on_encoder(self, msg: EncoderReading) -> None:
        ns = stamp_to_ns(msg.header.stamp)
        self.sample = (ns, float(msg.angle))
        if self.settings.trigger != 'sample':
            return
        if self.used_ns is None and not self.gate.open:
            return   # the first step waits for the handshake (_on_gate_open takes this sample)
        if self.used_ns is not None and ns <= self.used_ns:
            if ns == self.used_ns and self.last_cmd is not None:
                self.cmd_pub.publish(self.last_cmd)   # the plant may have missed it (start-up)
            return
        self._step(ns, float(msg.angle), age=0.0, new_sample=True)

    def _on_gate_open(self) -> None:
        if self.settings.trigger == 'sample' and self.sample is not None and self.used_ns is None:
            self._step(self.sample[0], self.sample[1], age=0.0, new_sample=True)

    def _on_timer(self) -> None:
        now_ns = self.get_clock().now().nanoseconds
        age = math.inf if self.sample is None else (now_ns - self.sample[0]) * 1e-9
        if age > self.settings.stale_periods * self.period:
            self._hold_safe(now_ns, age)
            return
        new = self.sample[0] != self.used_ns
        self._step(now_ns, self.sample[1], age, new, sample_ns=self.sample[0])

    # -- the step
    def _step(self, t_ns: int, theta: float, age: float, new_sample: bool, sample_ns=None) -> None:
        if self.holding:
            self.get_logger().info('encoder samples fresh again: control resumed')
            self.holding = False
        self.used_ns = t_ns if sample_ns is None else sample_ns
        if self.t_start is None:
            self.t_start = t_ns
        t = (t_ns - self.t_start) * 1e-9
        res = self.controller.step(t, theta, new_sample)
        stamp = ns_to_stamp(t_ns)
        cmd = WingCommand(phi=res.phi, xi=res.m_a2 * res.phi, saturated=res.saturated)
        cmd.header.stamp = stamp
        self.cmd_pub.publish(cmd)
        self.last_cmd = cmd
        st = ControllerState(theta_d=res.theta_d, theta_d_dot=res.theta_d_dot, theta_d_ddot=res.theta_d_ddot,
                             theta=res.theta, theta_dot=res.theta_dot, theta_ddot=res.theta_ddot, e=res.e,
                             e_dot=res.e_dot, e1=res.e1, xi=res.xi, phi_cmd=res.phi_cmd,
                             maneuver_cycle=res.cycle, sample_age=age)
        st.header.stamp = stamp
        self.state_pub.publish(st)
        self._publish_estimates(stamp, t, res.adapting, res.in_deadband, age)

    def _hold_safe(self, now_ns: int, age: float) -> None:
        if not self.holding:
            self.controller.estimator.reset()   # restart the estimates cleanly when samples return
        self.holding = True
        self.get_logger().warn(f'no encoder sample newer than {self.settings.stale_periods:g} periods '
                               f'(age {age:.3f} s): holding safe command phi = {math.degrees(self.settings.safe_phi):.2f} deg',
                               throttle_duration_sec=2.0)
        stamp = ns_to_stamp(now_ns)
        cmd = WingCommand(phi=self.settings.safe_phi, xi=math.nan, saturated=False)
        cmd.header.stamp = stamp
        self.cmd_pub.publish(cmd)
        st = ControllerState(phi_cmd=self.settings.safe_phi, xi=math.nan, e=math.nan, e_dot=math.nan, e1=math.nan,
                             sample_age=age)
        st.header.stamp = stamp
        self.state_pub.publish(st)
        self._publish_estimates(stamp, math.nan, self.controller.adapting, False, age)

    def _publish_estimates(self, stamp, t: float, adapting: bool, in_deadband: bool, age: float) -> None:
        est = self.controller.estimates()
        msg = ParameterEstimates(beta=est['beta'], inertia_ratio=est['inertia_ratio'], inertia=est['inertia'],
                                 adapting=adapting, in_deadband=in_deadband, **self.controller.excitation())
        msg.header.stamp = stamp
        self.est_pub.publish(msg)
        arr = Float64MultiArray()
        arr.layout.dim = [MultiArrayDimension(label=','.join(ARRAY_LABELS), size=len(ARRAY_LABELS),
                                              stride=len(ARRAY_LABELS))]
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
        self.controller.adapting = bool(req.data)
        resp.success, resp.message = True, f'adaptation {"enabled" if req.data else "disabled"}'
        self.get_logger().info(resp.message)
        return resp

    def _reset(self, req, resp):
        self.controller.reset_estimates()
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
