"""plant_sim node: the simulated WDM rig (wdm_core.plant.Plant) on the ROS graph.

Real time (default): the plant is integrated up to the wall clock with the
newest valid wing command held; /wdm/encoder and /wdm/wing_angle are published
at publish_rate_hz, stamped with the sample time.  Lockstep (lockstep: true; the
protocol of docs/controller.md, "Batch runner = lockstep ROS run"): at t_k = k * step_period
it publishes /clock = t_k, then the samples stamped t_k, waits for the /wdm/wing_cmd stamped t_k, holds
that phi to t_(k+1), and repeats; it exits 0 at max_sim_time_s.  With ready_wait_for set
(scripts/experiment.sh sets it) the first sample waits for the start-up handshake of
wdm_ros.readiness (every named consumer matched in both directions), so no consumer misses a
step; without it the first sample is re-sent every 0.5 s until a command answers it.
"""

import math
import sys

from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.task import Future
from rosgraph_msgs.msg import Clock

from wdm_core.errors import ConfigError
from wdm_core.sim_config import DEFAULT_STEP_PERIOD, REALISM_DEFAULTS, build_plant, plant_sim_config, trim_summary
from wdm_msgs.msg import EncoderReading, WingAngle, WingCommand
from wdm_ros.params import ParamSpec, declare_params
from wdm_ros.readiness import Announcer, ReadyGate, parse_wait_for, wait_all_acked
from wdm_ros.run import run_node
from wdm_ros.time import ns_to_stamp, stamp_to_ns, to_stamp
from wdm_ros.topics import CLOCK, ENCODER, PITCH_FRAME, WING_ANGLE, WING_CMD, WING_FRAME, rig_qos

SPECS = [
    ParamSpec('plant_params', 'table1', 'plant parameter set: wdm_core data name '
              '(table1, experiment, validation_fig4) or a YAML path'),
    ParamSpec('test_model', 'none', 'test model: none, delta_wing, f18, or a YAML path'),
    ParamSpec('u_inf', 0.0, 'tunnel speed, m/s (0 = the parameter file\'s)', 0.0, 100.0),
    ParamSpec('q_inf', -1.0, 'dynamic pressure, Pa (< 0 = from u_inf with the file\'s air density)',
              -1.0, 10000.0),
    ParamSpec('inertia', 0.0, 'manipulator inertia J, kg m^2 (0 = the file\'s value)'),
    # No default: unset = the parameter set's value (wdm_core.sim_config); set = replaces it.
    ParamSpec('damping_scale', Parameter.Type.DOUBLE, 'scale on the induced angle alpha_i (paper Figs. 4-5: '
              '1.5); unset = the parameter set\'s value', 0.0, 10.0),
    ParamSpec('angle_offset_deg', Parameter.Type.DOUBLE, 'offset added to the measured pitch angle, deg '
              '(paper: 0.47); unset = the parameter set\'s value', -10.0, 10.0),
    ParamSpec('stall_enabled', Parameter.Type.BOOL, 'NACA 0012 stall model (false = linear lift); '
              'unset = the parameter set\'s value'),
    ParamSpec('servo_rate_limit_deg_s', 400.0, 'servo rate limit, deg/s', 1.0, 10000.0),
    ParamSpec('servo_min_deg', -45.0, 'servo travel, lower limit, deg', -90.0, 90.0),
    ParamSpec('servo_max_deg', 45.0, 'servo travel, upper limit, deg', -90.0, 90.0),
    ParamSpec('servo_time_constant_s', 0.02, 'servo first-order lag, s (0 = none)', 0.0, 1.0),
    ParamSpec('counts_per_rev', 2048, 'pitch encoder counts per revolution', 1, 1 << 30),
    ParamSpec('publish_rate_hz', 61.03, 'encoder publish rate in real-time mode, Hz', 0.1, 10000.0),
    ParamSpec('integration_rate_hz', 1000.0, 'minimum RK4 sub-step rate, Hz', 1000.0, 1e6),
    ParamSpec('theta0_deg', 0.0, 'initial pitch angle (at rest, servo trimmed), deg', -180.0, 180.0),
    ParamSpec('lockstep', False, 'lockstep sim-time mode: publish /clock, one step per command'),
    ParamSpec('step_period_s', DEFAULT_STEP_PERIOD, 'lockstep step period, s', 1e-4, 1.0),
    ParamSpec('max_sim_time_s', 0.0, 'end the run (exit 0) at this sim time, s (0 = unlimited)',
              0.0, 1e7),
    ParamSpec('ready_wait_for', '', 'lockstep: comma-separated node names (e.g. adaptive_controller,'
              'wdm_bag_recorder) whose start-up announcement on /wdm/ready the first sample waits for, '
              'matched in both directions (wdm_ros.readiness); empty = start at once'),
    ParamSpec('turbulence_rms', REALISM_DEFAULTS['turbulence_rms'], 'turbulence torque RMS, N m '
              '(first-order Gauss-Markov; 0 = off)', 0.0, 100.0),
    ParamSpec('turbulence_bandwidth_hz', REALISM_DEFAULTS['turbulence_bandwidth_hz'],
              'turbulence torque corner frequency, Hz', 1e-3, 1000.0),
    ParamSpec('encoder_jitter_counts', REALISM_DEFAULTS['encoder_jitter_counts'], 'Gaussian encoder jitter '
              '(standard deviation) added before quantization, counts (0 = off)', 0.0, 1000.0),
    ParamSpec('noise_seed', REALISM_DEFAULTS['noise_seed'], 'seed of the turbulence and jitter draws '
              '(same seed, same run)', 0, 2**31 - 1),
]


class PlantSimNode(Node):
    """Wires the core Plant to /wdm/wing_cmd, /wdm/encoder, /wdm/wing_angle (and /clock)."""

    def __init__(self):
        super().__init__('plant_sim')
        values = declare_params(self, SPECS)
        try:
            wait_for = parse_wait_for(values.pop('ready_wait_for'))
        except ValueError as exc:
            raise ConfigError('ready_wait_for', str(exc)) from None
        self.cfg = plant_sim_config(values)
        self.plant = build_plant(self.cfg)
        self.phi_cmd = self.plant.last_command  # trim incidence until a command arrives
        self.exit_code = 0
        self.done_future = Future()
        qos = rig_qos()
        self.encoder_pub = self.create_publisher(EncoderReading, ENCODER, qos)
        self.wing_pub = self.create_publisher(WingAngle, WING_ANGLE, qos)
        self.gate = None
        self.cmd_sub = self.create_subscription(WingCommand, WING_CMD, self.on_command, qos)
        self.announcer = Announcer(self, lambda: (self.cmd_sub,))
        self.get_logger().info(('lockstep' if self.cfg.lockstep else 'real time') + ': '
                               + trim_summary(self.cfg))
        if self.cfg.lockstep:
            self.k = 0
            self.stamp_ns = 0
            self.first_timer = None
            self.clock_pub = self.create_publisher(
                Clock, CLOCK, QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
            if wait_for:   # the handshake guarantees delivery: the first sample is sent once
                self.gate = ReadyGate(self, (self.clock_pub, self.encoder_pub, self.wing_pub), wait_for,
                                      on_open=self.publish_step)
            else:
                self.publish_step()
                self.first_timer = self.create_timer(0.5, self.publish_step)
        else:
            self.start_ns = self.get_clock().now().nanoseconds
            self.create_timer(1.0 / self.cfg.publish_rate_hz, self.on_tick)

    # -- helpers ---------------------------------------------------------------
    def valid_phi(self, msg: WingCommand) -> bool:
        if math.isfinite(msg.phi):
            return True
        self.get_logger().warning(f'rejected non-finite wing command phi={msg.phi!r}; '
                                  f'holding {math.degrees(self.phi_cmd):.3f} deg', throttle_duration_sec=2.0)
        return False

    def publish_sample(self, stamp) -> None:
        s = self.plant.sample()
        enc = EncoderReading(counts=s.counts, angle=s.theta_measured,
                             counts_per_rev=self.cfg.counts_per_rev)
        enc.header.stamp, enc.header.frame_id = stamp, PITCH_FRAME
        wing = WingAngle(phi=s.phi_measured)
        wing.header.stamp, wing.header.frame_id = stamp, WING_FRAME
        self.encoder_pub.publish(enc)
        self.wing_pub.publish(wing)

    def finish(self) -> None:
        self.get_logger().info(f'max_sim_time_s reached at t = {self.plant.t:.6f} s; exiting')
        pubs = [self.encoder_pub, self.wing_pub] + ([self.clock_pub] if self.cfg.lockstep else [])
        late = wait_all_acked(pubs, 5.0)   # every reliable reader has every sample before we go
        if late:
            self.get_logger().warning(f'not acknowledged by every subscriber within 5 s: {", ".join(late)}')
        if not self.done_future.done():
            self.done_future.set_result(True)

    # -- real time --------------------------------------------------------------
    def advance_to_now(self) -> int:
        now_ns = self.get_clock().now().nanoseconds
        t = max(self.plant.t, (now_ns - self.start_ns) * 1e-9)
        if self.cfg.max_sim_time > 0.0:
            t = min(t, self.cfg.max_sim_time)
        self.plant.advance(self.phi_cmd, t)
        return self.start_ns + int(round(self.plant.t * 1e9))

    def on_tick(self) -> None:
        if self.done_future.done():
            return
        stamp_ns = self.advance_to_now()
        self.publish_sample(ns_to_stamp(stamp_ns))
        if 0.0 < self.cfg.max_sim_time <= self.plant.t:
            self.finish()

    # -- commands ---------------------------------------------------------------
    def on_command(self, msg: WingCommand) -> None:
        if self.done_future.done():
            return
        if not self.cfg.lockstep:
            self.advance_to_now()  # the old command held up to its arrival
            if self.valid_phi(msg):
                self.phi_cmd = msg.phi
            return
        if self.gate is not None and not self.gate.open:
            return   # no sample published yet: nothing to answer
        if stamp_to_ns(msg.header.stamp) != self.stamp_ns:
            self.get_logger().debug(f'ignoring wing command stamped {stamp_to_ns(msg.header.stamp)} ns '
                                    f'(waiting for {self.stamp_ns} ns)')
            return
        if self.first_timer is not None:
            self.first_timer.cancel()
            self.destroy_timer(self.first_timer)
            self.first_timer = None
        if self.valid_phi(msg):
            self.phi_cmd = msg.phi
        t_next = (self.k + 1) * self.cfg.step_period
        if self.cfg.max_sim_time > 0.0 and t_next > self.cfg.max_sim_time + 1e-12:
            self.finish()
            return
        self.plant.advance(self.phi_cmd, t_next)
        self.k += 1
        self.publish_step()

    # -- lockstep ---------------------------------------------------------------
    def publish_step(self) -> None:
        """Publish /clock = t_k, then the samples stamped t_k."""
        stamp = to_stamp(self.plant.t)
        self.stamp_ns = stamp_to_ns(stamp)
        self.clock_pub.publish(Clock(clock=stamp))
        self.publish_sample(stamp)


def main(args=None):
    sys.exit(run_node(PlantSimNode, args, name='plant_sim'))


if __name__ == '__main__':
    main()
