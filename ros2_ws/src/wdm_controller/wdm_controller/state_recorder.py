"""state_recorder: writes /wdm/controller_state, /wdm/estimates and /wdm/wing_cmd to CSV files (SI units).

Parameter ``out_dir`` (required): writes controller_state.csv, estimates.csv, wing_cmd.csv there, one row
per message, stamps in ns; the estimates' columns are beta_<name>, one per basis function named in the messages'
basis_names (wdm_core/basis.py), so estimates.csv gets its header with its first row.  Announces its
subscriptions' match state on /wdm/ready (wdm_ros.readiness), so that a lockstep controller listing it in
ready_wait_for publishes no step before it listens.  Used by scripts/experiment.sh for the per-cycle summary
(the bag from wdm_bags' record holds everything; these CSVs are a plain-text companion).
"""
import csv
import os
import sys

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from wdm_core import basis
from wdm_core.errors import ConfigError
from wdm_msgs.msg import ControllerState, ParameterEstimates, WingCommand
from wdm_ros import topics
from wdm_ros.params import ParamSpec, declare_params
from wdm_ros.readiness import Announcer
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
        self.est_w = self._open(os.path.join(out, 'estimates.csv'), None)   # header: with the first message
        self.est_columns = None
        self.cmd_w = self._open(os.path.join(out, 'wing_cmd.csv'), ('stamp_ns', 'phi', 'xi', 'saturated'))
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
        self.wired = ((self.create_subscription(ControllerState, topics.CONTROLLER_STATE, self._on_state, qos),
                       ControllerState, self._on_state),
                      (self.create_subscription(ParameterEstimates, topics.ESTIMATES, self._on_est, qos),
                       ParameterEstimates, self._on_est),
                      (self.create_subscription(WingCommand, topics.WING_CMD, self._on_cmd, qos),
                       WingCommand, self._on_cmd))
        self.announcer = Announcer(self, lambda: [w[0] for w in self.wired])

    def _open(self, path, header):
        fh = open(path, 'w', newline='', encoding='utf-8')
        self.files.append(fh)
        w = csv.writer(fh)
        if header is not None:
            w.writerow(header)
        return w

    def _on_state(self, m: ControllerState) -> None:
        self.state_w.writerow([stamp_to_ns(m.header.stamp)] + [getattr(m, f) for f in STATE_FIELDS])

    def _on_est(self, m: ParameterEstimates) -> None:
        if self.est_columns is None:
            try:
                names = basis.names_of_recording(list(m.basis_names), len(m.beta))
            except ValueError:   # a publisher not naming its basis: the values' positions
                names = tuple(str(i) for i in range(len(m.beta)))
            self.est_columns = (('stamp_ns',) + basis.labels(names)
                                + ('inertia_ratio', 'inertia', 'adapting', 'in_deadband'))
            self.est_w.writerow(self.est_columns)
        self.est_w.writerow([stamp_to_ns(m.header.stamp), *m.beta, m.inertia_ratio, m.inertia, int(m.adapting),
                             int(m.in_deadband)])

    def _on_cmd(self, m: WingCommand) -> None:
        self.cmd_w.writerow([stamp_to_ns(m.header.stamp), m.phi, m.xi, int(m.saturated)])

    def on_shutdown(self) -> None:
        """Write what is still queued (received, not yet taken: the publishers wait for acknowledgement
        at their end), then close the files."""
        for sub, cls, callback in self.wired:
            try:
                while True:
                    with sub.handle:
                        taken = sub.handle.take_message(cls, False)
                    if taken is None:
                        break
                    callback(taken[0])
            except Exception as exc:  # noqa: BLE001 (a shut-down context: keep what was written)
                print(f'[state_recorder] could not drain {sub.topic_name}: {exc}', file=sys.stderr, flush=True)
        for fh in self.files:
            fh.close()


def main(args=None):
    sys.exit(run_node(StateRecorder, args, name='state_recorder'))


if __name__ == '__main__':
    main()
