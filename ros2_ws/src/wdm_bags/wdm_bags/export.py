"""`ros2 run wdm_bags export RUN [--out DIR]`: a run's controller streams from its bag as CSV files.

RUN is a run directory (``bags/<run>/``), a bag directory or an ``.mcap`` file (wdm_bags.runpath).  Writes,
one row per message in stamp order, stamps in ns, SI units (the files and columns the former state_recorder
node wrote beside the bag; the bag is the one record, these are a plain-text view of it):

- ``controller_state.csv``: stamp_ns, theta_d, theta_d_dot, theta_d_ddot, theta, theta_dot, theta_ddot, e,
  e_dot, e1, xi, phi_cmd, maneuver_cycle, sample_age, rejected_samples, hold_reason, resume_phase
  (/wdm/controller_state);
- ``estimates.csv``: stamp_ns, beta_<name> (one per basis function, wdm_core/basis.py, N m per unit of F_i),
  inertia_ratio, inertia, adapting, in_deadband, then prediction_error_rms, covariance_trace,
  covariance_min_eig where the bag has them (/wdm/estimates);
- ``wing_cmd.csv``: stamp_ns, phi, xi, saturated (/wdm/wing_cmd).

DIR defaults to ``<run directory>/csv`` (``<bag directory>/csv`` without one).  No ROS needed.
"""
from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple

from wdm_core import basis

from . import runpath
from .bagfile import BagReader, McapError
from .decode import typestore_for

STATE_TYPE = 'wdm_msgs/msg/ControllerState'
ESTIMATES_TYPE = 'wdm_msgs/msg/ParameterEstimates'
WING_CMD_TYPE = 'wdm_msgs/msg/WingCommand'
STATE_FIELDS = ('theta_d', 'theta_d_dot', 'theta_d_ddot', 'theta', 'theta_dot', 'theta_ddot', 'e', 'e_dot', 'e1',
                'xi', 'phi_cmd', 'maneuver_cycle', 'sample_age', 'rejected_samples', 'hold_reason', 'resume_phase')
EST_TAIL = ('inertia_ratio', 'inertia', 'adapting', 'in_deadband')
EST_EXTRA = ('prediction_error_rms', 'covariance_trace', 'covariance_min_eig')
CMD_FIELDS = ('phi', 'xi', 'saturated')

Table = Tuple[List[str], List[List[Any]]]


def _ns(header) -> int:
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def _value(x: Any) -> Any:
    return int(x) if isinstance(x, bool) else x


def read_tables(bag: Path, skip_damaged: bool = False) -> Dict[str, Table]:
    """{'controller_state' | 'estimates' | 'wing_cmd': (header, rows sorted by stamp)} of a bag (directory or
    .mcap); a stream the bag does not hold is left out.  Raises BagDamagedError / OSError / McapError."""
    reader = BagReader(bag, skip_damaged=skip_damaged)
    first: Dict[str, str] = {}
    for info in reader.topics.values():
        if info.msgtype in (STATE_TYPE, ESTIMATES_TYPE, WING_CMD_TYPE):
            first.setdefault(info.msgtype, info.name)
    if not first:
        return {}
    store = typestore_for(t for t in reader.topics.values() if t.name in first.values())
    rows: Dict[str, List[Tuple[int, List[Any]]]] = {t: [] for t in first}
    by_topic = {name: msgtype for msgtype, name in first.items()}
    est_header: Optional[List[str]] = None
    for item in reader.messages(topics=list(first.values())):
        msgtype = by_topic[item.topic]
        m = store.deserialize_cdr(item.data, msgtype)
        ns = _ns(m.header)
        if msgtype == STATE_TYPE:
            rows[msgtype].append((ns, [ns] + [_value(getattr(m, f)) for f in STATE_FIELDS]))
        elif msgtype == ESTIMATES_TYPE:
            extra = [f for f in EST_EXTRA if hasattr(m, f)]
            if est_header is None:
                # beta_<name>, one per basis function (wdm_core.basis; a bag from before basis_names: the paper's four)
                names_ = basis.names_of_recording(list(getattr(m, 'basis_names', [])), len(m.beta))
                est_header = ['stamp_ns', *basis.labels(names_), *EST_TAIL, *extra]
            rows[msgtype].append((ns, [ns] + [float(b) for b in m.beta] + [_value(getattr(m, f)) for f in EST_TAIL]
                                  + [getattr(m, f) for f in extra]))
        else:
            rows[msgtype].append((ns, [ns] + [_value(getattr(m, f)) for f in CMD_FIELDS]))
    headers = {STATE_TYPE: ['stamp_ns', *STATE_FIELDS], ESTIMATES_TYPE: est_header or ['stamp_ns'],
               WING_CMD_TYPE: ['stamp_ns', *CMD_FIELDS]}
    names = {STATE_TYPE: 'controller_state', ESTIMATES_TYPE: 'estimates', WING_CMD_TYPE: 'wing_cmd'}
    return {names[t]: (headers[t], [r for _, r in sorted(rows[t], key=lambda x: x[0])]) for t in first}


def write_tables(out_dir: Path, tables: Dict[str, Table]) -> List[Path]:
    """Write each table to ``<out_dir>/<name>.csv``; the paths written."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, (header, rows) in tables.items():
        path = out_dir / f'{name}.csv'
        with open(path, 'w', newline='', encoding='utf-8') as fh:
            w = csv.writer(fh)
            w.writerow(header)
            w.writerows(rows)
        paths.append(path)
    return paths


def main(argv: Optional[Sequence[str]] = None) -> int:
    p = argparse.ArgumentParser(prog='export', description=__doc__.split('\n')[0])
    p.add_argument('run', metavar='RUN', help='run directory (bags/<run>/), bag directory or .mcap file')
    p.add_argument('--out', help='directory for the CSV files (default: RUN/csv)')
    p.add_argument('--skip-damaged', action='store_true',
                   help='export the intact chunks of a damaged bag instead of refusing it')
    args = p.parse_args(sys.argv[1:] if argv is None else argv)
    try:
        loc = runpath.resolve(args.run)
        tables = read_tables(loc.bag, args.skip_damaged)
    except (ValueError, OSError, McapError) as exc:
        print(f'export: {str(exc) or exc.__class__.__name__}', file=sys.stderr)
        return 2
    if not tables:
        print(f'export: {loc.bag} holds none of /wdm/controller_state, /wdm/estimates, /wdm/wing_cmd '
              f'(is this a run of the controller?)', file=sys.stderr)
        return 2
    out = Path(args.out) if args.out else (loc.run_dir or loc.bag_dir) / 'csv'
    for path in write_tables(out, tables):
        print(f'export: wrote {path} ({len(tables[path.stem][1])} rows)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
