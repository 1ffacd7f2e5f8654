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

from wdm_core.control import PARAM_DEFAULTS
from wdm_core.errors import ConfigError
from wdm_core.input_guard import GUARD_PARAM_DEFAULTS as G
from wdm_core.input_guard import HOLD_NAMES, HOLD_NONE, CommandGate, InputGuard, guard_config_from_params
from wdm_experiments.excitation_signal import Excitation
from wdm_msgs.msg import EncoderReading, WingCommand
from wdm_ros.params import ParamSpec, declare_params
from wdm_ros.readiness import Announcer, ReadyGate, parse_wait_for
from wdm_ros.run import run_node
from wdm_ros.time import from_stamp, stamp_to_ns
from wdm_ros.topics import ENCODER, WING_CMD, rig_qos

SPECS = [
    ParamSpec('offset_deg', 0.0, 'mean wing incidence phi (deg)', -45.0, 45.0),
    ParamSpec('amplitudes_deg', [4.0, 3.0, 2.0], 'amplitude of each sine (deg)'),
    ParamSpec('frequencies_hz', [0.2, 0.7, 1.4], 'frequency of each sine (Hz)'),
    ParamSpec('phases_deg', [0.0, 60.0, 150.0], 'phase of each sine (deg); [] = all 0'),
    ParamSpec('duration_s', 30.0, 'length of the excitation (s); the node then exits', 0.1, 3600.0),
    ParamSpec('ramp_s', 2.0, 'raised-cosine fade in/out (s)', 0.0, 600.0),
    ParamSpec('trigger', 'timer',
              "'timer' (real time, rate_hz) or 'sample' (one per encoder sample)"),
    ParamSpec('rate_hz', 61.03, 'command rate in timer mode (Hz)', 1.0, 1000.0),
    ParamSpec('min_subscribers', 1, 'start only once /wdm/wing_cmd has this many subscribers '
              '(plant or servo bridge, + 1 for a recorder), so no command goes unrecorded',
              0, 100),
    ParamSpec('ready_wait_for', '', 'comma-separated node names (e.g. plant_sim,'
              'wdm_bag_recorder) whose /wdm/ready announcement the first command waits for, /wdm/wing_cmd '
              'matched in both directions (wdm_ros.readiness); empty = only min_subscribers'),
    # the controller's input guard (wdm_core/input_guard.py), same names and defaults
    ParamSpec('safe_phi_deg', PARAM_DEFAULTS['safe_phi_deg'], 'phi held while an encoder sample is rejected, '
              'marked fault by its source or (timer) not fresh, deg', -45.0, 45.0),
    ParamSpec('stale_periods', PARAM_DEFAULTS['stale_periods'], 'trigger timer: the newest good sample older '
              'than this many periods of rate_hz holds safe_phi_deg', 0.5, 1000.0),
    ParamSpec('theta_min_deg', G['theta_min_deg'], 'plausible pitch range, lower end, deg', -360.0, 360.0),
    ParamSpec('theta_max_deg', G['theta_max_deg'], 'plausible pitch range, upper end, deg', -360.0, 360.0),
    ParamSpec('max_theta_rate_deg_s', G['max_theta_rate_deg_s'], 'a faster change between samples is a jump, '
              'deg/s', 1.0, 1e6),
    ParamSpec('max_future_s', G['max_future_s'], 'trigger timer: a sample stamped further ahead of the clock is '
              'rejected, s', 0.0, 10.0),
    ParamSpec('resume_samples', G['resume_samples'], 'after a hold: consecutive good samples before the '
              'excitation resumes', 1, 100000),
    ParamSpec('resume_ramp_s', G['resume_ramp_s'], 'after a hold: blend from safe_phi_deg back onto the '
              'excitation over this time, s', 0.0, 60.0),
]


class ExcitationNode(Node):
    """Publishes the excitation; completes done_future at the end."""

    def __init__(self) -> None:
        super().__init__('excitation')
        v = declare_params(self, SPECS)
        if v['trigger'] not in ('timer', 'sample'):
            raise ConfigError('trigger', "must be 'timer' or 'sample'")
        phases = v['phases_deg'] if v['phases_deg'] else []
        self.signal = Excitation(
            offset=math.radians(v['offset_deg']),
            amplitudes=tuple(math.radians(a) for a in v['amplitudes_deg']),
            frequencies=tuple(float(f) for f in v['frequencies_hz']),
            phases=tuple(math.radians(p) for p in phases),
            duration=float(v['duration_s']), ramp=float(v['ramp_s'])).validate()
        self.done_future = Future()
        self.t_first = None
        self.min_subscribers = int(v['min_subscribers'])
        self.waiting_logged = False
        try:
            wait_for = parse_wait_for(v['ready_wait_for'])
        except ValueError as exc:
            raise ConfigError('ready_wait_for', str(exc)) from None
        self.pending = None   # the newest sample's stamp while the handshake is not complete
        self.timer = v['trigger'] == 'timer'
        self.safe_phi = math.radians(v['safe_phi_deg'])
        guard = InputGuard(guard_config_from_params(v, 1.0 / v['rate_hz'], v['stale_periods']))
        self.safety = CommandGate(guard, int(v['resume_samples']), float(v['resume_ramp_s']))
        self.logged = None
        self.pub = self.create_publisher(WingCommand, WING_CMD, rig_qos())
        self.gate = ReadyGate(self, (self.pub,), wait_for, on_open=self.on_gate_open)
        sub = self.create_subscription(EncoderReading, ENCODER, self.on_sample, rig_qos())
        if not self.timer:
            self.announcer = Announcer(self, lambda: (sub,))
        else:
            self.create_timer(1.0 / v['rate_hz'], self.on_timer)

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
