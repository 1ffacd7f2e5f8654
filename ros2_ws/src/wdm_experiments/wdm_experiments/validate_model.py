"""`ros2 run wdm_experiments validate_model BAG`: Eq. (2) against a recorded open-loop run (Figs. 3-5).

Takes phi(t) from /wdm/wing_angle (WingAngle.phi) and the measured Theta(t) from
/wdm/encoder (EncoderReading.angle), simulates Eq. (2) (``wdm_core.model.f``) with the recorded
phi interpolated linearly between its samples (``--phi-hold zoh``: held), fixed-step RK4,
compares the simulated measured angle theta_sim + angle_offset at the encoder's sample
times, and fits
damping_scale and angle_offset (plus any ``--fit`` PlantParams field) by least squares.
Prints the fitted values and the RMS error before and after; ``--out DIR`` adds a plot
(experiment solid, simulation dashed) and ``validation.json``.  Runs without ROS.
"""

import argparse
import dataclasses
import json
import math
import sys
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from wdm_bags import runpath
from wdm_bags.bagfile import BagReader
from wdm_bags.decode import typestore_for

ENCODER_TYPE = 'wdm_msgs/msg/EncoderReading'
WING_ANGLE_TYPE = 'wdm_msgs/msg/WingAngle'
# Fields whose value is an angle (fit and print in deg at the edges).
_ANGLE_FIELDS = {'angle_offset', 'psi', 'gamma', 'stall_angle'}


def read_open_loop(bag: Path, start_s: float = 0.0, duration_s: float = 0.0,
                   skip_damaged: bool = False
                   ) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(t_phi (s), phi (rad), t_theta (s), theta (rad)) from a bag; times from header stamps,
    relative to the first encoder sample; optionally cut to [start_s, start_s + duration_s]."""
    reader = BagReader(bag, skip_damaged=skip_damaged)
    enc = [t.name for t in reader.topics.values() if t.msgtype == ENCODER_TYPE]
    wing = [t.name for t in reader.topics.values() if t.msgtype == WING_ANGLE_TYPE]
    if not enc or not wing:
        raise ValueError(f'{bag}: needs {ENCODER_TYPE} and {WING_ANGLE_TYPE} topics '
                         f'(found {sorted(reader.topics)})')
    store = typestore_for(reader.topics[n] for n in (enc[0], wing[0]))
    tp, phi, tt, theta = [], [], [], []
    for item in reader.messages(topics=[enc[0], wing[0]]):
        if item.topic == enc[0]:
            m = store.deserialize_cdr(item.data, ENCODER_TYPE)
            tt.append(m.header.stamp.sec + m.header.stamp.nanosec * 1e-9)
            theta.append(m.angle)
        else:
            m = store.deserialize_cdr(item.data, WING_ANGLE_TYPE)
            tp.append(m.header.stamp.sec + m.header.stamp.nanosec * 1e-9)
            phi.append(m.phi)
    if len(tt) < 10 or len(tp) < 2:
        raise ValueError(f'{bag}: too few samples ({len(tt)} encoder, {len(tp)} wing angle)')
    tt_a, th_a = np.array(tt), np.array(theta)
    tp_a, ph_a = np.array(tp), np.array(phi)
    order_t, order_p = np.argsort(tt_a, kind='stable'), np.argsort(tp_a, kind='stable')
    tt_a, th_a, tp_a, ph_a = tt_a[order_t], th_a[order_t], tp_a[order_p], ph_a[order_p]
    # A sample re-sent with the same stamp (the lockstep plant repeats sample 0 until the
    # first command) counts once: keep the last of equal stamps.
    last_t = np.append(np.diff(tt_a) > 0, True)
    last_p = np.append(np.diff(tp_a) > 0, True)
    tt_a, th_a, tp_a, ph_a = tt_a[last_t], th_a[last_t], tp_a[last_p], ph_a[last_p]
    t0 = tt_a[0] + start_s
    keep = tt_a >= t0
    if duration_s > 0:
        keep &= tt_a <= t0 + duration_s
    return tp_a - t0, ph_a, tt_a[keep] - t0, th_a[keep]


def phi_function(t_phi: np.ndarray, phi: np.ndarray, hold: str = 'linear'):
    """phi(t) (rad) from samples: 'linear' interpolation or 'zoh' (held until the next)."""
    import bisect
    tp = [float(x) for x in t_phi]
    ph = [float(x) for x in phi]
    last = len(tp) - 1

    def at(t: float) -> float:
        i = bisect.bisect_right(tp, t + 1e-12) - 1
        if i < 0:
            return ph[0]
        if i >= last or hold == 'zoh':
            return ph[min(i, last)]
        w = (t - tp[i]) / (tp[i + 1] - tp[i]) if tp[i + 1] > tp[i] else 0.0
        return ph[i] + w * (ph[i + 1] - ph[i])
    return at


def simulate(params, t_phi: np.ndarray, phi: np.ndarray, t_out: np.ndarray,
             theta0: float, theta_dot0: float, step_s: float = 0.002,
             hold: str = 'linear') -> np.ndarray:
    """Measured angle (rad) theta + angle_offset at t_out (s), Eq. (2) driven by phi (rad).

    ``params`` is a ``wdm_core.model.PlantModel``; phi between its sample times t_phi (s)
    comes from ``phi_function`` (``hold``); fixed-step RK4, steps of at most step_s (s),
    ending exactly on every output time.
    """
    from wdm_core.model import f
    from wdm_core.rk4 import rk4_step
    u_at = phi_function(t_phi, phi, hold)

    def deriv(t: float, x) -> tuple:
        return tuple(f(t, x, [u_at(t)], params))

    x = np.array([theta0, theta_dot0], dtype=float)
    out = np.full(len(t_out), np.nan)
    out[0] = x[0]
    for k in range(1, len(t_out)):
        t, t_end = float(t_out[k - 1]), float(t_out[k])
        n = max(1, int(math.ceil((t_end - t) / step_s - 1e-9)))
        h = (t_end - t) / n
        for _ in range(n):
            x = np.array(rk4_step(deriv, t, x, h))
            t += h
        if not np.all(np.isfinite(x)):
            break
        out[k] = x[0]
    return out + params.p.angle_offset


def initial_state(t: np.ndarray, theta_meas: np.ndarray, offset: float) -> Tuple[float, float]:
    """(theta0, theta_dot0) from the first samples: true angle = measured - offset."""
    n = min(6, len(t))
    span = float(t[n - 1] - t[0]) if n else 0.0
    slope = float(np.polyfit(t[:n], theta_meas[:n], 1)[0]) if n >= 2 and span > 0 else 0.0
    return float(theta_meas[0]) - offset, slope


def rms(x: np.ndarray) -> float:
    """Root mean square (same unit as x); NaN-safe (NaN -> inf)."""
    if not np.all(np.isfinite(x)):
        return float('inf')
    return float(np.sqrt(np.mean(np.square(x))))


def fit(plant, t_phi, phi, t, theta_meas, names: Sequence[str], step_s: float,
        hold: str = 'linear') -> Tuple[object, Dict[str, float], float, float]:
    """Least-squares fit of the named PlantParams fields.

    Returns (fitted PlantModel, {field: value (SI)}, RMS before (rad), RMS after (rad)).
    """
    from scipy.optimize import least_squares

    def model_with(values):
        p = dataclasses.replace(plant.p, **dict(zip(names, values)))
        return dataclasses.replace(plant, p=p)

    def residual(values):
        pm = model_with(values)
        th0, thd0 = initial_state(t, theta_meas, pm.p.angle_offset)
        sim = simulate(pm, t_phi, phi, t, th0, thd0, step_s, hold)
        r = sim - theta_meas
        return np.where(np.isfinite(r), r, 1.0)

    x0 = np.array([float(getattr(plant.p, n)) for n in names])
    before = rms(residual(x0))
    scale = np.array([max(abs(v), math.radians(1.0) if n in _ANGLE_FIELDS else 0.1)
                      for n, v in zip(names, x0)])
    result = least_squares(residual, x0, x_scale=scale, diff_step=1e-4, xtol=1e-6,
                           ftol=1e-8, max_nfev=60)
    after = rms(residual(result.x))
    return model_with(result.x), dict(zip(names, map(float, result.x))), before, after


def _shown(name: str, value: float) -> str:
    if name in _ANGLE_FIELDS:
        return f'{math.degrees(value):.4f} deg'
    return f'{value:.5g}'


def main(argv: Optional[List[str]] = None) -> int:
    p = argparse.ArgumentParser(prog='validate_model', description=__doc__.split('\n')[0])
    p.add_argument('bag', help='open-loop run (encoder + wing angle): run directory, bag directory or .mcap file')
    p.add_argument('--plant-params', default='table1',
                   help='wdm_core plant parameters (name or YAML path), default table1')
    p.add_argument('--test-model', default='none', help='test model mounted (default none)')
    p.add_argument('--fit', action='append', default=[],
                   help='also fit this PlantParams field (e.g. lift_slope); repeatable')
    p.add_argument('--no-fit', action='store_true', help='only report the RMS error')
    p.add_argument('--start', type=float, default=0.0, help='skip the first seconds')
    p.add_argument('--duration', type=float, default=0.0, help='use this many seconds (0 = all)')
    p.add_argument('--step', type=float, default=0.002, help='RK4 step (s)')
    p.add_argument('--phi-hold', choices=['linear', 'zoh'], default='linear',
                   help='phi between samples: linear interpolation or zero-order hold')
    p.add_argument('--out', help='directory for validation.png and validation.json')
    p.add_argument('--skip-damaged', action='store_true',
                   help='use the intact chunks of a damaged bag instead of refusing it')
    args = p.parse_args(sys.argv[1:] if argv is None else argv)
    try:
        from wdm_core.errors import ConfigError
        from wdm_core.model import PlantModel
        from wdm_core.params import load_plant_params, load_test_model
    except ImportError as exc:
        print(f'validate_model: wdm_core is needed ({exc})', file=sys.stderr)
        return 2
    try:
        plant = PlantModel(load_plant_params(args.plant_params),
                           load_test_model(args.test_model))
        t_phi, phi, t, theta = read_open_loop(runpath.resolve(args.bag).bag, args.start, args.duration,
                                             args.skip_damaged)
    except (ConfigError, ValueError, OSError) as exc:
        print(f'validate_model: {exc}', file=sys.stderr)
        return 2
    names = ['damping_scale', 'angle_offset'] + [n for n in args.fit
                                                  if n not in ('damping_scale', 'angle_offset')]
    unknown = [n for n in names if not hasattr(plant.p, n)]
    if unknown:
        print(f'validate_model: --fit {unknown[0]}: not a PlantParams field', file=sys.stderr)
        return 2
    th0, thd0 = initial_state(t, theta, plant.p.angle_offset)
    sim0 = simulate(plant, t_phi, phi, t, th0, thd0, args.step, args.phi_hold)
    before = rms(sim0 - theta)
    print(f'validate_model: {args.bag}: {len(t)} encoder samples over {t[-1] - t[0]:.1f} s, '
          f'{len(phi)} wing-angle samples; plant {args.plant_params}, test model '
          f'{args.test_model}')
    print(f'RMS error before fit: {math.degrees(before):.3f} deg')
    result = {'bag': str(args.bag), 'rms_before_deg': math.degrees(before),
              'initial': {n: float(getattr(plant.p, n)) for n in names}}
    fitted_plant = plant
    if not args.no_fit:
        fitted_plant, values, _b, after = fit(plant, t_phi, phi, t, theta, names, args.step,
                                                 args.phi_hold)
        print(f'{"parameter":<16} {"initial":>16} {"fitted":>16}')
        for n in names:
            print(f'{n:<16} {_shown(n, getattr(plant.p, n)):>16} {_shown(n, values[n]):>16}')
        print(f'RMS error after fit:  {math.degrees(after):.3f} deg')
        result.update(fitted=values, rms_after_deg=math.degrees(after))
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / 'validation.json').write_text(json.dumps(result, indent=1))
        _plot(out / 'validation.png', t, theta, sim0, fitted_plant, t_phi, phi, args.step,
              args.phi_hold)
        print(f'validate_model: wrote {out / "validation.png"} and {out / "validation.json"}')
    return 0


def _plot(path: Path, t, theta, sim0, fitted_plant, t_phi, phi, step, hold) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    th0, thd0 = initial_state(t, theta, fitted_plant.p.angle_offset)
    sim1 = simulate(fitted_plant, t_phi, phi, t, th0, thd0, step, hold)
    fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    axes[0].plot(t, np.degrees(theta), 'k-', lw=1, label='experiment')
    axes[0].plot(t, np.degrees(sim0), 'r--', lw=1, label='simulation (initial)')
    axes[0].legend()
    axes[0].set_ylabel('pitch angle (deg)')
    axes[1].plot(t, np.degrees(theta), 'k-', lw=1, label='experiment')
    axes[1].plot(t, np.degrees(sim1), 'b--', lw=1, label='simulation (fitted)')
    axes[1].legend()
    axes[1].set_ylabel('pitch angle (deg)')
    axes[2].step(t_phi, np.degrees(phi), where='post', lw=1)
    axes[2].set_ylabel('wing incidence phi (deg)')
    axes[2].set_xlabel('time (s)')
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


if __name__ == '__main__':
    sys.exit(main())
