"""Sections 3 (controller step compute time) and 4 (simulation speed) of issue 6.

* step time: AdaptiveController.step timed in-process (perf_counter_ns) on the closed loop of the
  batch runner (delta_adaptive), beside the plant's own advance() over the same periods (anchor);
* simulation speed, simulated s per wall s, same configuration and duration, in the same run:
  the lockstep ROS closed loop (plant_sim lockstep + adaptive_controller trigger sample, both on sim
  time, two processes over DDS; wall time of the plant process from start to exit, and the steady
  rate from two durations, which removes the start-up), the headless batch runner
  (wdm_core.batch.run), and the solve_ivp closed loop (bench/ivp_baseline.py).
"""
from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Dict

import ivp_baseline as ib
import numpy as np
from common import CTL_CFG, EXP_CFG, EXPERIMENT, PLANT_CFG, cpu_seconds, exe, log, pcts, start, stop

from wdm_core.control import settings_from_params
from wdm_core.sim_config import build_plant, plant_sim_config


def step_times(n_steps: int) -> Dict:
    """Per-step compute time (us) of controller.step and of plant.advance over one period."""
    pv, cv = ib.configs(EXPERIMENT)
    pcfg = plant_sim_config({**pv, 'lockstep': True, 'max_sim_time_s': 0.0})
    plant = build_plant(pcfg)
    ctl = settings_from_params(cv).make_controller()
    step_ns, plant_ns = np.empty(n_steps), np.empty(n_steps)
    clock = time.perf_counter_ns
    for k in range(n_steps):
        s = plant.sample()
        t0 = clock()
        res = ctl.step(k * pcfg.step_period, s.theta_measured, True)
        t1 = clock()
        plant.advance(res.phi, (k + 1) * pcfg.step_period)
        t2 = clock()
        step_ns[k], plant_ns[k] = t1 - t0, t2 - t1
    return {'step_us': pcts(step_ns / 1e3), 'plant_advance_us': pcts(plant_ns / 1e3), 'n_steps': n_steps}


def lockstep_wall(duration: float, work: Path) -> tuple:
    """(wall s, CPU s of plant + controller) of a lockstep closed loop of ``duration`` simulated seconds,
    from the plant's start to its exit."""
    work.mkdir(parents=True, exist_ok=True)
    exp = EXP_CFG / f'{EXPERIMENT}.yaml'
    ctl = start([exe('wdm_controller', 'adaptive_controller'), '--ros-args', '--params-file',
                 CTL_CFG / 'adaptive_controller.yaml', '--params-file', exp], work / 'controller.log')
    try:
        time.sleep(3.0)   # the controller up and subscribed (start-up not timed)
        c0 = cpu_seconds(ctl.pid)
        t0 = time.monotonic()
        plant = start([exe('wdm_plant_sim', 'plant_sim'), '--ros-args', '--params-file',
                       PLANT_CFG / 'plant_sim.yaml', '--params-file', exp, '-p', 'lockstep:=true',
                       '-p', f'max_sim_time_s:={duration}'], work / 'plant.log')
        _, status, usage = os.wait4(plant.pid, 0)
        wall = time.monotonic() - t0
        plant.returncode = rc = os.waitstatus_to_exitcode(status)
        cpu = usage.ru_utime + usage.ru_stime + cpu_seconds(ctl.pid) - c0
        if rc != 0:
            raise RuntimeError(f'lockstep plant_sim exited {rc}; see {work}/plant.log')
    finally:
        stop([ctl])
    return wall, cpu


def sim_speed(duration: float, repeats: int, work: Path) -> Dict:
    """Sim s per wall s of lockstep, batch and solve_ivp closed loops; medians over repeats."""
    pv, cv = ib.configs(EXPERIMENT)
    short = 2.0
    out = {'duration_s': duration, 'repeats': repeats, 'lockstep_end_to_end': [], 'lockstep_steady': [],
           'batch': [], 'solve_ivp': [], 'lockstep_steady_cpu': [], 'batch_cpu': [], 'solve_ivp_cpu': []}
    for rep in range(repeats):
        log(f'sim speed #{rep + 1}/{repeats}: {duration:g} s simulated')
        w_long, c_long = lockstep_wall(duration, work / f'lockstep_{rep}_long')
        w_short, c_short = lockstep_wall(short, work / f'lockstep_{rep}_short')
        out['lockstep_end_to_end'].append(duration / w_long)
        out['lockstep_steady'].append((duration - short) / max(w_long - w_short, 1e-9))
        out['lockstep_steady_cpu'].append((duration - short) / max(c_long - c_short, 1e-9))
        out['lockstep_startup_s'] = w_short - short * (w_long - w_short) / (duration - short)
        t0, c0 = time.perf_counter(), time.process_time()
        b = ib.run_batch_rows(pv, cv, duration)
        out['batch'].append(duration / (time.perf_counter() - t0))
        out['batch_cpu'].append(duration / (time.process_time() - c0))
        t0, c0 = time.perf_counter(), time.process_time()
        a = ib.run_ivp(pv, cv, duration)['theta']
        out['solve_ivp'].append(duration / (time.perf_counter() - t0))
        out['solve_ivp_cpu'].append(duration / (time.process_time() - c0))
        out['ivp_vs_batch_max_deg'] = float(np.degrees(np.max(np.abs(a - b))))
    for key in ('lockstep_end_to_end', 'lockstep_steady', 'batch', 'solve_ivp', 'lockstep_steady_cpu',
                'batch_cpu', 'solve_ivp_cpu'):
        out[f'{key}_median'] = float(np.median(out[key]))
    out['batch_over_ivp'] = out['batch_median'] / out['solve_ivp_median']
    out['lockstep_over_ivp'] = out['lockstep_steady_median'] / out['solve_ivp_median']
    out['batch_over_ivp_cpu'] = out['batch_cpu_median'] / out['solve_ivp_cpu_median']
    out['lockstep_over_ivp_cpu'] = out['lockstep_steady_cpu_median'] / out['solve_ivp_cpu_median']
    return out


if __name__ == '__main__':
    import json
    print(json.dumps(step_times(3000), indent=1))
    print(json.dumps(sim_speed(16.7, 1, Path('/tmp/b15_sim')), indent=1))
