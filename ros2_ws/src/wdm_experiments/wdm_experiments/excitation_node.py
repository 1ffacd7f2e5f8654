"""`ros2 run wdm_experiments excitation`: open-loop multi-frequency phi on /wdm/wing_cmd.

trigger 'timer' (hardware, real time): publishes at rate_hz, stamped with the node clock.
trigger 'sample' (the lockstep simulator): answers every /wdm/encoder sample with the command
for that sample's stamp (header.stamp copied exactly), as the lockstep protocol requires.
With ready_wait_for set, the first command waits for the start-up handshake of
wdm_ros.readiness (lockstep: scripts/experiment.sh sets it).  Ends by itself (exit 0) after duration_s.  Parameters: config/excitation.yaml.
"""

import sys

from rclpy.node import Node
from rclpy.task import Future

from wdm_core.errors import ConfigError
from wdm_msgs.msg import EncoderReading, WingCommand
from wdm_ros.params import SchemaParams
from wdm_ros.readiness import Announcer, ReadyGate, parse_wait_for
from wdm_ros.run import run_node
from wdm_ros.time import from_stamp
from wdm_ros.topics import ENCODER, WING_CMD, rig_qos

from wdm_experiments.excitation_signal import SCHEMA, excitation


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
        self.pub = self.create_publisher(WingCommand, WING_CMD, rig_qos())
        self.gate = ReadyGate(self, (self.pub,), wait_for, on_open=self.on_gate_open)
        if v.trigger == 'sample':
            sub = self.create_subscription(EncoderReading, ENCODER, self.on_sample, rig_qos())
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

    def command(self, stamp, t: float) -> None:
        if not self.ready():
            return
        if self.t_first is None:
            self.t_first = t
        elapsed = t - self.t_first
        msg = WingCommand()
        msg.header.stamp = stamp
        msg.phi = self.signal.phi(elapsed)
        self.pub.publish(msg)
        if elapsed >= self.signal.duration and not self.done_future.done():
            self.done_future.set_result(True)

    def on_sample(self, sample: EncoderReading) -> None:
        if not self.gate.open:
            self.pending = sample.header.stamp   # answered when the handshake completes
            return
        self.command(sample.header.stamp, from_stamp(sample.header.stamp))

    def on_gate_open(self) -> None:
        if self.pending is not None:
            self.command(self.pending, from_stamp(self.pending))

    def on_timer(self) -> None:
        now = self.get_clock().now()
        self.command(now.to_msg(), now.nanoseconds * 1e-9)


def main(args=None):
    sys.exit(run_node(ExcitationNode, args, name='excitation'))


if __name__ == '__main__':
    main()
