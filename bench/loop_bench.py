"""Sections 1-3 of issue 6 on the real nodes: controller period error, freshness, CPU per node.

One *rig run* starts, on $ROS_DOMAIN_ID, the recorder (wdm_bags record --all), the plant simulator in
real time (delta_adaptive configuration, encoder at ``encoder_hz``), the adaptive controller in one
timing mode, and the probe (bench/probe.py).  After a warm-up it starts the two anchors of
bench/timing_baselines.py as their own processes (plain absolute-deadline loop, bare rclpy timer), so
they tick N periods *at the same time and under the same load* as the controller; the window of the
anchors is the measuring window for everything else:

* period error: |diff(step stamp) - T| of the controller's own step stamps (ControllerState
  header.stamp: the ROS-clock time at the start of the step in timer mode, the sample's stamp in
  sample mode), steps holding the safe command excluded;
* sample age at the step: ControllerState.sample_age (timer modes; 0 by construction in sample mode);
* encoder-to-command latency: receive time of /wdm/wing_cmd in the probe minus the stamp of the encoder
  sample that step used (= step stamp - sample_age), one process, one host clock;
* CPU of each node over the window, from /proc/<pid>/stat (% of one core).
"""
from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path
from typing import Dict, List

import numpy as np
from common import (
    CTL_CFG,
    EXP_CFG,
    EXPERIMENT,
    PERIOD,
    PLANT_CFG,
    cpu_seconds,
    exe,
    log,
    machine_load,
    pcts,
    proc_stat_cpu,
    start,
    stop,
)
from timing_baselines import period_error_stats

BENCH = Path(__file__).resolve().parent

#: The controller configurations measured (name -> trigger, timing_mode, encoder rate).
MODES: Dict[str, Dict] = {
    'executor': {'trigger': 'timer', 'timing_mode': 'executor', 'encoder_hz': 61.03,
                 'what': 'rclpy timer on the executor (the default), encoder 61.03 Hz'},
    'thread': {'trigger': 'timer', 'timing_mode': 'thread', 'encoder_hz': 61.03,
               'what': 'dedicated thread on absolute deadlines, encoder 61.03 Hz'},
    'thread_rt': {'trigger': 'timer', 'timing_mode': 'thread', 'thread_priority': 50, 'encoder_hz': 61.03,
                  'what': 'dedicated thread at SCHED_FIFO 50 (thread_priority), the rest of the node normal'},
    'thread_rt_node': {'trigger': 'timer', 'timing_mode': 'thread', 'thread_priority': 50, 'encoder_hz': 61.03,
                       'chrt': ('adaptive_controller',),
                       'what': 'dedicated thread, whole controller process at SCHED_FIFO 50 (chrt -f 50)'},
    'sample': {'trigger': 'sample', 'timing_mode': 'executor', 'encoder_hz': 61.03,
               'what': 'one step per encoder sample (sample-triggered), encoder 61.03 Hz'},
    'sample_rt': {'trigger': 'sample', 'timing_mode': 'executor', 'encoder_hz': 61.03,
                  'chrt': ('adaptive_controller', 'plant_sim'),
                  'what': 'sample-triggered, plant and controller processes at SCHED_FIFO 50, encoder 61.03 Hz'},
    'enc1k_rt': {'trigger': 'timer', 'timing_mode': 'thread', 'thread_priority': 50, 'encoder_hz': 1000.0,
                 'chrt': ('adaptive_controller', 'plant_sim'),
                 'what': 'dedicated thread, plant and controller at SCHED_FIFO 50, encoder 1 kHz'},
}
WARMUP_S = 5.0
#: The anchors ticking beside the rig: (name, timing_baselines.py mode, extra args).  plain_fifo: the same
#: plain loop at SCHED_FIFO priority 50 (where permitted), to show what the guest scheduler can and cannot fix.
ANCHORS = (('plain', 'plain', []), ('plain_fifo', 'plain', ['--fifo', '50']), ('rclpy', 'rclpy', []))


def rig_run(mode: str, n_periods: int, work: Path) -> Dict:
    """One rig run in ``mode`` over ``n_periods`` anchor periods; returns its statistics."""
    m = MODES[mode]
    work.mkdir(parents=True, exist_ok=True)
    exp = EXP_CFG / f'{EXPERIMENT}.yaml'
    window_s = n_periods * PERIOD
    probe = start([sys.executable, BENCH / 'probe.py', '--duration', f'{WARMUP_S + window_s + 3.0:.1f}',
                   '--out', work / 'probe.npz'], work / 'probe.log')
    rec = start([exe('wdm_bags', 'record'), '-o', work / 'bag', '--all', '--experiment', f'bench_{mode}'],
                work / 'record.log')
    rt = lambda name: ['chrt', '-f', '50'] if name in m.get('chrt', ()) else []  # noqa: E731
    ctl = start([*rt('adaptive_controller'), exe('wdm_controller', 'adaptive_controller'), '--ros-args',
                 '--params-file', CTL_CFG / 'adaptive_controller.yaml', '--params-file', exp,
                 '-p', f"trigger:={m['trigger']}", '-p', 'use_sim_time:=false',
                 '-p', f"timing_mode:={m['timing_mode']}", '-p', f"thread_priority:={m.get('thread_priority', 0)}"],
                work / 'controller.log')
    plant = start([*rt('plant_sim'), exe('wdm_plant_sim', 'plant_sim'), '--ros-args',
                   '--params-file', PLANT_CFG / 'plant_sim.yaml', '--params-file', exp,
                   '-p', 'lockstep:=false', '-p', f"publish_rate_hz:={m['encoder_hz']}"], work / 'plant.log')
    nodes = {'plant_sim': plant, 'adaptive_controller': ctl, 'record': rec}
    try:
        time.sleep(WARMUP_S)
        for name, p in nodes.items():
            if p.poll() is not None:
                raise RuntimeError(f'{name} exited early ({p.returncode}); see {work}/{name}.log')
        cpu0 = {name: cpu_seconds(p.pid) for name, p in nodes.items()}
        t0, w0, ps0 = time.monotonic(), time.time_ns(), proc_stat_cpu()
        anchors = {name: subprocess.Popen([sys.executable, BENCH / 'timing_baselines.py', which, '--n',
                                           str(n_periods), '--out', str(work / f'anchor_{name}.json'), *extra])
                   for name, which, extra in ANCHORS}
        for which, a in anchors.items():
            if a.wait(timeout=window_s + 60) != 0:
                raise RuntimeError(f'anchor {which} failed')
        t1, w1, ps1 = time.monotonic(), time.time_ns(), proc_stat_cpu()
        cpu1 = {name: cpu_seconds(p.pid) for name, p in nodes.items()}
        probe.wait(timeout=60)
    finally:
        codes = stop([plant, ctl, rec, probe])
    res = {'mode': mode, **m, 'n_periods': n_periods, 'window_s': t1 - t0, 'exit_codes': codes}
    res['cpu_percent'] = {name: 100.0 * (cpu1[name] - cpu0[name]) / (t1 - t0) for name in nodes}
    res['machine'] = machine_load(ps0, ps1)
    for name, _, _ in ANCHORS:
        a = json.loads((work / f'anchor_{name}.json').read_text())
        res[f'anchor_{name}'] = period_error_stats(a['ticks_s'], a['period_s'])
        res[f'anchor_{name}']['cpu_percent'] = 100.0 * a['cpu_s'] / a['wall_s']
        res[f'anchor_{name}']['fifo'] = a.get('fifo', 0)
    probe_data = np.load(work / 'probe.npz')
    res['probe_fifo'] = int(probe_data['fifo'])
    res.update(analyse_probe(probe_data, w0, w1))
    return res


def analyse_probe(d, w0: int, w1: int) -> Dict:
    """Controller period error, sample age, encoder-to-command latency in the window [w0, w1] (ns)."""
    st_ns, age, xi = d['st_ns'], d['st_age'], d['st_xi']
    inwin = (st_ns[:, 1] >= w0) & (st_ns[:, 1] <= w1) & np.isfinite(xi)
    stamps = np.sort(st_ns[inwin, 0])
    err_ms = np.abs(np.diff(stamps) * 1e-9 - PERIOD) * 1e3
    age_by_stamp = dict(zip(st_ns[:, 0].tolist(), age.tolist()))
    cmd = d['cmd']
    lat, hop = [], []
    for stamp, recv in cmd[(cmd[:, 1] >= w0) & (cmd[:, 1] <= w1)].tolist():
        a = age_by_stamp.get(stamp)
        if a is None or not np.isfinite(a):
            continue
        used = stamp - int(round(a * 1e9))
        lat.append((recv - used) * 1e-6)
        hop.append((recv - stamp) * 1e-6)
    enc = d['enc']
    enc_w = enc[(enc[:, 1] >= w0) & (enc[:, 1] <= w1)]
    out = {'controller_period_err_ms': pcts(err_ms),
           'sample_age_ms': pcts(age[inwin] * 1e3),
           'enc_to_cmd_latency_ms': pcts(lat),
           'step_to_cmd_receive_ms': pcts(hop),
           'encoder_transport_ms': pcts((enc_w[:, 1] - enc_w[:, 0]) * 1e-6),
           'steps_in_window': int(inwin.sum()), 'encoder_msgs_in_window': int(len(enc_w))}
    out['controller_period_err_ms']['missed_periods'] = int(np.sum(np.diff(stamps) * 1e-9 > 1.5 * PERIOD))
    return out


def summarize(runs: List[Dict]) -> Dict:
    """Medians over the repeats of one mode (the figures the table shows)."""
    def med(path):
        vals = []
        for r in runs:
            v = r
            for k in path:
                v = v[k]
            vals.append(v)
        return float(np.median(vals))
    s = {'repeats': len(runs), 'n_periods': runs[0]['n_periods'], 'what': runs[0]['what']}
    for key in ('controller_period_err_ms', 'anchor_plain', 'anchor_rclpy', 'anchor_plain_fifo'):
        pre = {'anchor_plain': 'plain', 'anchor_rclpy': 'rclpy', 'anchor_plain_fifo': 'fifo'}.get(key, 'ctl')
        for stat in ('p50', 'p99', 'max'):
            s[f'{pre}_{stat}_ms'] = med((key, stat if key == 'controller_period_err_ms' else f'{stat}_ms'))
    s['ctl_p99_over_plain_p99'] = float(np.median([r['controller_period_err_ms']['p99']
                                                   / r['anchor_plain']['p99_ms'] for r in runs]))
    s['ctl_p99_over_fifo_p99'] = float(np.median([r['controller_period_err_ms']['p99']
                                                  / r['anchor_plain_fifo']['p99_ms'] for r in runs]))
    s['rclpy_p99_over_plain_p99'] = float(np.median([r['anchor_rclpy']['p99_ms'] / r['anchor_plain']['p99_ms']
                                                     for r in runs]))
    for key in ('sample_age_ms', 'enc_to_cmd_latency_ms', 'step_to_cmd_receive_ms', 'encoder_transport_ms'):
        for stat in ('p50', 'p99', 'max'):
            s[f'{key[:-3]}_{stat}_ms'] = med((key, stat))
    for node in runs[0]['cpu_percent']:
        s[f'cpu_{node}_pct'] = med(('cpu_percent', node))
    s['cpu_anchor_rclpy_pct'] = med(('anchor_rclpy', 'cpu_percent'))
    s['cpu_anchor_plain_pct'] = med(('anchor_plain', 'cpu_percent'))
    s['missed_periods'] = med(('controller_period_err_ms', 'missed_periods'))
    s['per_run_ctl_p99_ms'] = [r['controller_period_err_ms']['p99'] for r in runs]
    s['per_run_latency_p99_ms'] = [r['enc_to_cmd_latency_ms']['p99'] for r in runs]
    s['per_run_plain_p99_ms'] = [r['anchor_plain']['p99_ms'] for r in runs]
    s['fifo_applied'] = all(r['anchor_plain_fifo']['fifo'] for r in runs)
    s['machine_busy_pct'] = med(('machine', 'busy_pct'))
    s['machine_steal_pct'] = med(('machine', 'steal_pct'))
    return s


def run(modes: List[str], n_periods: int, repeats: int, work: Path) -> Dict:
    """Every mode ``repeats`` times, interleaved (mode A, B, ..., A, B, ...) so drifts of the shared
    machine's load hit all modes alike; returns {'runs': [...], 'summary': {mode: medians}}."""
    if subprocess.run(['chrt', '-f', '50', 'true'], capture_output=True).returncode != 0:
        skipped = [m for m in modes if MODES[m].get('chrt')]
        log(f'SCHED_FIFO not permitted here (chrt -f 50 failed): skipping {skipped}')
        modes = [m for m in modes if m not in skipped]
    runs: Dict[str, List[Dict]] = {m: [] for m in modes}
    for rep in range(repeats):
        for mode in modes:
            log(f'rig run {mode} #{rep + 1}/{repeats}: {n_periods} periods')
            r = rig_run(mode, n_periods, work / f'{mode}_{rep}')
            log(f"  controller p99 {r['controller_period_err_ms']['p99']:.3f} ms, plain "
                f"{r['anchor_plain']['p99_ms']:.3f} ms, rclpy {r['anchor_rclpy']['p99_ms']:.3f} ms; latency p99 "
                f"{r['enc_to_cmd_latency_ms']['p99']:.2f} ms; cpu {r['cpu_percent']}")
            runs[mode].append(r)
    return {'runs': runs, 'summary': {m: summarize(rs) for m, rs in runs.items()}}


if __name__ == '__main__':
    import argparse
    ap = argparse.ArgumentParser()
    ap.add_argument('--modes', default=','.join(MODES))
    ap.add_argument('--n', type=int, default=600)
    ap.add_argument('--repeats', type=int, default=1)
    ap.add_argument('--work', default='/tmp/wdm_bench_loop')
    a = ap.parse_args()
    out = run(a.modes.split(','), a.n, a.repeats, Path(a.work))
    print(json.dumps(out['summary'], indent=1))
