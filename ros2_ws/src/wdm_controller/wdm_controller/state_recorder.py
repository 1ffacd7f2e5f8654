"""state_recorder: writes /wdm/controller_state, /wdm/estimates and /wdm/wing_cmd to CSV files (SI units).

Parameter ``out_dir`` (required): writes controller_state.csv, estimates.csv, wing_cmd.csv there, one row
per message, stamps in ns.  Logs 'ready: ...' once the three publishers are discovered, so that a script can
start the lockstep plant only then (no message lost).  Used by scripts/experiment.sh for the per-cycle summary (the bag from
wdm_bags' record holds everything; these CSVs are a plain-text companion).
"""
import csv
import os
import sys

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from wdm_msgs.msg import ControllerState, ParameterEstimates, WingCommand

from wdm_core.errors import ConfigError
from wdm_ros import topics
from wdm_ros.params import ParamSpec, declare_params
from wdm_ros.run import run_node
from wdm_ros.time import stamp_to_ns

STATE_FIELDS = ('theta_d', 'theta_d_dot', 'theta_d_ddot', 'theta', 'theta_dot', 'theta_ddot', 'e', 'e_dot', 'e1',
                'xi', 'phi_cmd', 'maneuver_cycle', 'sample_age')


class StateRecorder(Node):
    def __init__(self) -> None:
        super().__init__('state_recorder')
        values = declare_params(self, [ParamSpec('out_dir', '', 'Directory for the CSV files (created)')])
        out = values['out_dir']
        if not out:
            raise ConfigError('out_dir', 'give the directory for the CSV files (-p out_dir:=DIR)')
        os.makedirs(out, exist_ok=True)
        self.files = []
        self.state_w = self._open(os.path.join(out, 'controller_state.csv'), ('stamp_ns',) + STATE_FIELDS)
        self.est_w = self._open(os.path.join(out, 'estimates.csv'),
                                ('stamp_ns', 'beta0', 'beta1', 'beta2', 'beta3', 'inertia_ratio', 'inertia',
                                 'adapting', 'in_deadband'))
        self.cmd_w = self._open(os.path.join(out, 'wing_cmd.csv'), ('stamp_ns', 'phi', 'xi', 'saturated'))
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
        self.create_subscription(ControllerState, topics.CONTROLLER_STATE, self._on_state, qos)
        self.create_subscription(ParameterEstimates, topics.ESTIMATES, self._on_est, qos)
        self.create_subscription(WingCommand, topics.WING_CMD, self._on_cmd, qos)
        self.ready_timer = self.create_timer(0.1, self._check_ready)

    def _check_ready(self) -> None:
        """Log 'ready' once the controller's publishers are discovered (scripts wait for it)."""
        if all(self.count_publishers(t) > 0 for t in (topics.CONTROLLER_STATE, topics.ESTIMATES, topics.WING_CMD)):
            self.get_logger().info('ready: controller topics discovered')
            self.ready_timer.cancel()

    def _open(self, path, header):
        fh = open(path, 'w', newline='', encoding='utf-8')
        self.files.append(fh)
        w = csv.writer(fh)
        w.writerow(header)
        return w

    def _on_state(self, m: ControllerState) -> None:
        self.state_w.writerow([stamp_to_ns(m.header.stamp)] + [getattr(m, f) for f in STATE_FIELDS])

    def _on_est(self, m: ParameterEstimates) -> None:
        self.est_w.writerow([stamp_to_ns(m.header.stamp), *m.beta, m.inertia_ratio, m.inertia, int(m.adapting),
                             int(m.in_deadband)])

    def _on_cmd(self, m: WingCommand) -> None:
        self.cmd_w.writerow([stamp_to_ns(m.header.stamp), m.phi, m.xi, int(m.saturated)])

    def on_shutdown(self) -> None:
        for fh in self.files:
            fh.close()


def main(args=None):
    sys.exit(run_node(StateRecorder, args, name='state_recorder'))


if __name__ == '__main__':
    main()
