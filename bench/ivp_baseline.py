"""The straightforward baseline: the same closed loop with scipy.integrate.solve_ivp.

Same model (wdm_core.model.pitch_acceleration, Eq. (2)), same servo (the rate-limited first-order lag
of wdm_core.servo, as a third state), same encoder quantization, same controller
(wdm_core.control.AdaptiveController) stepping every 1/61.03 s with the command held between steps;
the plant is integrated by ``solve_ivp`` (RK45, rtol 1e-6, atol 1e-9) from step to step instead of
the fixed-step RK4 of wdm_core.plant.Plant.  Returns the trajectory so it can be checked against the
batch runner.
"""
from __future__ import annotations

import math
import time
from typing import Dict, Tuple

import numpy as np
from scipy.integrate import solve_ivp
from wdm_experiments.catalog import experiment_files

from wdm_core import batch
from wdm_core.control import settings_from_params
from wdm_core.encoder import angle_to_counts, counts_to_angle
from wdm_core.model import pitch_acceleration
from wdm_core.sim_config import build_plant, plant_sim_config


def configs(experiment: str) -> Tuple[dict, dict]:
    """(plant_sim values, adaptive_controller values) of an experiment, as the batch runner reads them."""
    files = experiment_files(experiment)
    return batch.merged_params(files, 'plant_sim'), batch.merged_params(files, 'adaptive_controller')


def run_ivp(plant_values: dict, ctl_values: dict, duration: float, rtol: float = 1e-6,
            atol: float = 1e-9) -> Dict[str, np.ndarray]:
    """Closed loop over ``duration`` (s) with solve_ivp between control steps; theta (rad) per step."""
    pcfg = plant_sim_config({**plant_values, 'lockstep': True, 'max_sim_time_s': float(duration)})
    plant0 = build_plant(pcfg)                 # only for the initial state and the servo's parameters
    servo = plant0.servo
    p, tm = pcfg.plant_model.p, pcfg.plant_model.test_model
    ctl = settings_from_params(ctl_values).make_controller()
    cpr = pcfg.counts_per_rev

    def rhs(t, x, phi_cmd):
        target = servo.clip(phi_cmd)
        return (x[1], pitch_acceleration(x[0], x[1], x[2], p, tm), servo.rate(x[2], target))

    x = np.array([plant0.theta, plant0.theta_dot, servo.phi])
    n = int(math.floor(duration / pcfg.step_period + 1e-9)) + 1
    thetas = np.empty(n)
    t_ns0 = None
    for k in range(n):
        t_k = k * pcfg.step_period
        ns = int(round(t_k * 1e9))
        t_ns0 = ns if t_ns0 is None else t_ns0
        theta_meas = counts_to_angle(angle_to_counts(x[0] + p.angle_offset, cpr), cpr)
        res = ctl.step((ns - t_ns0) * 1e-9, theta_meas, True)
        thetas[k] = x[0]
        if k == n - 1:
            break
        sol = solve_ivp(rhs, (t_k, (k + 1) * pcfg.step_period), x, args=(res.phi,), method='RK45',
                        rtol=rtol, atol=atol)
        x = sol.y[:, -1]
        x[2] = servo.clip(x[2])
    return {'theta': thetas}


def run_batch_rows(plant_values: dict, ctl_values: dict, duration: float) -> np.ndarray:
    """theta_true (rad) per step from the batch runner (wdm_core.batch.run)."""
    r = batch.run(plant_values, ctl_values, duration=duration, keep_rows=True)
    return np.array([row['theta_true'] for row in r.rows])


def speed(fn, duration: float) -> float:
    """Simulated seconds per wall second of fn(duration)."""
    t0 = time.perf_counter()
    fn(duration)
    return duration / (time.perf_counter() - t0)
