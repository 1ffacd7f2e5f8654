"""`ros2 run wdm_experiments excitation`: open-loop multi-frequency phi on /wdm/wing_cmd.

trigger 'timer' (hardware, real time): publishes at rate_hz, stamped with the node clock.
trigger 'sample' (the lockstep simulator): answers every /wdm/encoder sample with the command
for that sample's stamp (header.stamp copied exactly), as the lockstep protocol requires.
With ready_wait_for set, the first command waits for the start-up handshake of
wdm_ros.readiness (lockstep: scripts/experiment.sh sets it).  Ends by itself (exit 0) after
duration_s.  Parameters: config/excitation.yaml.
"""

import math
import sys
import time

from rclpy.node import Node
from rclpy.task import Future

from wdm_core.errors import ConfigError
from wdm_core.input_guard import HOLD_NAMES, HOLD_NONE, CommandGate, InputGuard, guard_config
from wdm_experiments.excitation_signal import SCHEMA, excitation
from wdm_msgs.msg import EncoderReading, WingCommand
from wdm_ros.params import SchemaParams
from wdm_ros.readiness import Announcer, ReadyGate, parse_wait_for
from wdm_ros.run import run_node
from wdm_ros.time import from_stamp, stamp_to_ns
from wdm_ros.topics import ENCODER, WING_CMD, rig_qos


class ExcitationNode(SchemaParams, Node):
    """Publishes the excitation; completes done_future at the end."""

    def __init__(self) -> None:
        super().__init__('excitation')
        v = self.declare_schema(SCHEMA)   # wdm_experiments.excitation_signal: SI fields, validated
        self.signal = excitation(v)
        self.done_future = Future()
        self.t_first = None
        self.min_subscribers = v.min_subscribers
        self.waiting_logged = False
        try:
            wait_for = parse_wait_for(v.ready_wait_for)
        except ValueError as exc:
            raise ConfigError('ready_wait_for', str(exc)) from None
        self.pending = None   # the newest sample's stamp while the handshake is not complete
        self.timer = v.trigger == 'timer'
        self.safe_phi = v.safe_phi
        guard = InputGuard(guard_config(v))
        self.safety = CommandGate(guard, v.resume_samples, v.resume_ramp_s)
        self.logged = None
        self.pub = self.create_publisher(WingCommand, WING_CMD, rig_qos())
        self.gate = ReadyGate(self, (self.pub,), wait_for, on_open=self.on_gate_open)
        sub = self.create_subscription(EncoderReading, ENCODER, self.on_sample, rig_qos())
        if not self.timer:
            self.announcer = Announcer(self, lambda: (sub,))
        else:
            self.create_timer(1.0 / v.rate_hz, self.on_timer)

    def ready(self) -> bool:
        """True once enough subscribers are matched (checked until the first command)."""
        if self.t_first is not None:
            return True
        if self.gate.open and self.pub.get_subscription_count() >= self.min_subscribers:
            return True
        if not self.waiting_logged:
            self.waiting_logged = True
            self.get_logger().info(f'waiting for {self.min_subscribers} subscribers on {WING_CMD}')
        return False

    def command(self, stamp, t: float, now_mono=None) -> None:
        if not self.ready():
            return
        elapsed = 0.0 if self.t_first is None else t - self.t_first
        phi, code = self.safety.command(t, self.signal.phi(elapsed), self.safe_phi,
                                        t if self.timer else None, now_mono)
        if code == HOLD_NONE and self.t_first is None:
            self.t_first = t          # the excitation's clock starts at its first command that is not a hold
        if (code, self.safety.detail) != self.logged:
            self.logged = (code, self.safety.detail)
            if code == HOLD_NONE:     # (one call site per severity: rclpy's throttled log requires it)
                self.get_logger().info('excitation running', throttle_duration_sec=1.0)
            else:
                self.get_logger().warn(f'holding phi = {math.degrees(self.safe_phi):g} deg: {HOLD_NAMES[code]} '
                                       f'({self.safety.detail}; {self.safety.guard.rejected} samples rejected)',
                                       throttle_duration_sec=1.0)
        msg = WingCommand()
        msg.header.stamp = stamp
        msg.phi = phi
        if code != HOLD_NONE:
            msg.xi = math.nan         # as the controller's safe command
        self.pub.publish(msg)
        if self.t_first is not None and elapsed >= self.signal.duration and not self.done_future.done():
            self.done_future.set_result(True)

    def on_sample(self, sample: EncoderReading) -> None:
        now = None if not self.timer else self.get_clock().now().nanoseconds * 1e-9
        self.safety.sample(sample.angle, stamp_to_ns(sample.header.stamp) * 1e-9, time.monotonic(), now,
                           bool(sample.fault))
        if self.timer:
            return
        if not self.gate.open:
            self.pending = sample.header.stamp   # answered when the handshake completes
            return
        self.command(sample.header.stamp, from_stamp(sample.header.stamp))

    def on_gate_open(self) -> None:
        if self.pending is not None:
            self.command(self.pending, from_stamp(self.pending))

    def on_timer(self) -> None:
        now = self.get_clock().now()
        self.command(now.to_msg(), now.nanoseconds * 1e-9, time.monotonic())


def main(args=None):
    sys.exit(run_node(ExcitationNode, args, name='excitation'))


if __name__ == '__main__':
    main()
