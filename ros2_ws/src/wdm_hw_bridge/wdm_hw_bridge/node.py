"""hw_bridge: the lifecycle node wiring the bridge logic (``bridge.py``) to ROS.

configure: open the devices, publish /wdm/encoder (+ /wdm/wing_angle) and /diagnostics;
activate: servo output on, /wdm/wing_cmd accepted; deactivate / cleanup / shutdown /
error: servo driven to its safe phi, held, then released.  Services ~/e_stop,
~/reset_estop (std_srvs/Trigger), ~/set_zero (wdm_msgs/SetZero).
"""

import sys
import time

from diagnostic_msgs.msg import DiagnosticArray
from rclpy._rclpy_pybind11 import RCLError
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from std_srvs.srv import Trigger

from wdm_msgs.msg import EncoderReading, WingAngle, WingCommand
from wdm_msgs.srv import SetZero
from wdm_ros import topics
from wdm_ros.params import ParamSpec, declare_params
from wdm_ros.run import run_node
from wdm_ros.time import to_stamp

from .backends import BackendError
from .bridge import Bridge
from .config import PARAMS, config_from_params
from .messages import diagnostic_array, reading_msgs

OK = TransitionCallbackReturn.SUCCESS
FAIL = TransitionCallbackReturn.FAILURE
ERROR = TransitionCallbackReturn.ERROR


def mono() -> float:
    return time.monotonic()


class HwBridge(LifecycleNode):
    def __init__(self) -> None:
        super().__init__('hw_bridge')
        specs = [ParamSpec(n, d, desc, lo, hi) for n, d, desc, lo, hi in PARAMS]
        self.cfg = config_from_params(declare_params(self, specs))
        self.bridge = None
        self.cmd_sub = None
        self._hw_timers = []
        self._hw_pubs = []
        self._last_fault = None
        self._estop = ''        # an e-stop survives cleanup/configure until reset_estop
        self.create_service(Trigger, '~/e_stop', self._on_estop)
        self.create_service(Trigger, '~/reset_estop', self._on_reset)
        self.create_service(SetZero, '~/set_zero', self._on_set_zero)
        self.diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.create_timer(1.0 / self.cfg.diagnostics_rate_hz, self._on_diagnostics)
        if self.cfg.autostart:
            self._auto = self.create_timer(0.01, self._autostart)

    def _autostart(self) -> None:
        self.destroy_timer(self._auto)
        if self.trigger_configure() == OK:
            self.trigger_activate()

    # ------------------------------------------------------------- lifecycle
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.bridge = Bridge(self.cfg)
        try:
            self.bridge.open(mono())
        except BackendError as exc:
            self.get_logger().error(f'configure failed: {exc}')
            self.bridge = None
            return FAIL
        if self._estop:
            self.bridge.estop(mono(), self._estop)
        self.enc_pub = self.create_publisher(EncoderReading, topics.ENCODER, topics.rig_qos())
        self.wing_pub = self.create_publisher(WingAngle, topics.WING_ANGLE, topics.rig_qos()) \
            if self.bridge.backend.has_wing else None
        self._hw_pubs = [p for p in (self.enc_pub, self.wing_pub) if p is not None]
        self._hw_timers = [self.create_timer(1.0 / self.cfg.publish_rate_hz, self._on_poll)]
        self.get_logger().info(f'configured: {self.cfg.backend} backend, publishing {topics.ENCODER}'
                               + (f' and {topics.WING_ANGLE}' if self.wing_pub else ''))
        return OK

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.bridge.activate(mono())
        self.cmd_sub = self.create_subscription(WingCommand, topics.WING_CMD, self._on_cmd, topics.rig_qos())
        self.get_logger().info('active: servo output on, accepting ' + topics.WING_CMD)
        return OK

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        if self.bridge.device_error:    # inactive needs the device: error processing releases and closes
            self.get_logger().error(f'deactivate failed, encoder device: {self.bridge.device_error}')
            return ERROR
        self._release()
        return OK

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release()
        self._close()
        return OK

    def on_shutdown(self, state: LifecycleState = None) -> TransitionCallbackReturn:
        self._release()
        self._close()
        return OK

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release()
        self._close()
        self.get_logger().error(f'error processing (from {state.label}): servo safe, released, devices closed')
        return OK

    def _release(self) -> None:
        """Stop taking commands, drive the servo to safe, hold it safe_hold_s, switch the pulses off."""
        if self.cmd_sub is not None:
            self.destroy_subscription(self.cmd_sub)
            self.cmd_sub = None
        if self.bridge is None or not self.bridge.is_open:
            return
        now = mono()
        self.bridge.begin_release(now)
        deadline = now + self.cfg.safe_hold_s + 2.0
        while not self.bridge.released(mono()) and mono() < deadline:
            self.bridge.step(mono())
            time.sleep(0.005)
        self.bridge.step(mono())

    def _close(self) -> None:
        for timer in self._hw_timers:
            self.destroy_timer(timer)
        for pub in self._hw_pubs:
            self.destroy_publisher(pub)
        self._hw_timers, self._hw_pubs = [], []
        if self.bridge is not None:
            self._estop = self.bridge.sup.estop_reason or ''
            self.bridge.close()
        self.bridge = None

    # ------------------------------------------------------------- callbacks
    def _on_poll(self) -> None:
        try:
            self._poll()
        except RCLError:
            if self.context.ok():
                raise            # a real error; a SIGINT racing the publish is not

    def _poll(self) -> None:
        now = mono()
        ros_now = self.get_clock().now().nanoseconds * 1e-9
        for r in self.bridge.step(now):
            enc, wing = reading_msgs(r, to_stamp(ros_now - (now - r.t)), self.cfg.counts_per_rev)
            self.enc_pub.publish(enc)
            if self.wing_pub is not None and wing is not None:
                self.wing_pub.publish(wing)
        fault = self.bridge.sup.fault
        if fault != self._last_fault:
            if fault:
                self.get_logger().error(f'encoder fault, servo safe, encoder samples marked fault: {fault}')
            else:
                self.get_logger().info('encoder fault cleared')
            self._last_fault = fault

    def _on_cmd(self, msg: WingCommand) -> None:
        if self.bridge is None:
            return
        ok, reason = self.bridge.command(mono(), msg.phi)
        if not ok:
            self.get_logger().warn(f'wing command refused: {reason}', throttle_duration_sec=2.0)

    def _on_estop(self, request, response):
        self._estop = 'e_stop service'
        if self.bridge is not None:
            self.bridge.estop(mono(), self._estop)
        response.success, response.message = True, 'e-stop latched; servo at safe phi'
        self.get_logger().error('E-STOP latched by service')
        return response

    def _on_reset(self, request, response):
        if self.bridge is None:
            response.success, response.message = False, 'not configured'
        else:
            response.success, response.message = self.bridge.reset(mono())
            self._estop = '' if response.success else self._estop
        return response

    def _on_set_zero(self, request, response):
        if self.bridge is None:
            response.success, response.message = False, 'not configured'
        else:
            response.success, response.message, response.zero_offset_counts = \
                self.bridge.set_zero(mono(), request.reference_angle)
        self.get_logger().info(f'set_zero: {response.message}')
        return response

    def _on_diagnostics(self) -> None:
        statuses = self.bridge.diagnostics(mono()) if self.bridge is not None else []
        arr = diagnostic_array(self.get_clock().now().to_msg(), statuses, self._state_machine.current_state[1])
        self.diag_pub.publish(arr)


def main(args=None) -> None:
    sys.exit(run_node(lambda: HwBridge(), args, name='hw_bridge'))
