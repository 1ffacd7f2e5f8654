"""The table and docs/benchmarks.md from a results JSON of bench/run_all.py.

``python bench/report.py bench/results/latest_full.json`` regenerates the document from saved results
(every number in it comes from that file).  Verdicts are computed here from the numbers, not written by
hand.
"""
from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Dict, List

MODE_LABEL = {'executor': 'rclpy timer (executor)', 'thread': 'own thread',
              'thread_rt': 'own thread at FIFO 50 (thread_priority)',
              'thread_rt_node': 'own thread, controller process FIFO 50 (chrt)',
              'sample': 'sample-triggered', 'sample_rt': 'sample-triggered, plant + controller FIFO 50',
              'enc1k_rt': 'encoder 1 kHz, own thread, plant + controller FIFO 50'}


def f(x, d=3) -> str:
    if x is None:
        return 'n/a'
    try:
        if x != x:
            return 'n/a'
    except TypeError:
        return str(x)
    if isinstance(x, int):
        return str(x)
    if abs(x) >= 100:
        return f'{x:.0f}'
    if abs(x) >= 10:
        return f'{x:.1f}'
    return f'{x:.{d}f}'


def resummarize(r: Dict) -> Dict:
    """Recompute the loop medians from the saved per-run results (so older result files get every column)."""
    loop = r.get('loop')
    if loop and loop.get('runs') and not loop.get('_resummarized'):
        import loop_bench
        loop['summary'] = {m: loop_bench.summarize(rs) for m, rs in loop['runs'].items() if rs}
        loop['_resummarized'] = True
    return r


def verdict(ok: bool) -> str:
    return 'met' if ok else 'MISSED'


def summary_rows(r: Dict) -> List[List[str]]:
    rows = []
    resummarize(r)
    loop = r.get('loop', {}).get('summary', {})
    for m in ('executor', 'thread', 'thread_rt', 'thread_rt_node'):
        s = loop.get(m)
        if not s:
            continue
        rows.append(['1', f'controller period error p50/p99/max, {MODE_LABEL[m]} ({s["n_periods"]} periods x '
                     f'{s["repeats"]})', f'{f(s["ctl_p50_ms"])} / {f(s["ctl_p99_ms"])} / {f(s["ctl_max_ms"])} ms',
                     f'plain loop p99 {f(s["plain_p99_ms"])} ms', f'{f(s["ctl_p99_over_plain_p99"], 2)}x',
                     '<= 1.5x', verdict(s['ctl_p99_over_plain_p99'] <= 1.5)])
    for m in ('thread_rt', 'thread_rt_node'):
        s = loop.get(m)
        if s and s.get('fifo_applied'):
            ratio = s['ctl_p99_over_fifo_p99']
            rows.append(['1', f'same, {MODE_LABEL[m]}, against the plain loop at the same SCHED_FIFO priority',
                         f'p99 {f(s["ctl_p99_ms"])} ms', f'plain loop SCHED_FIFO 50 p99 {f(s["fifo_p99_ms"])} ms',
                         f'{f(ratio, 2)}x', '<= 1.5x', verdict(ratio <= 1.5)])
    s = loop.get('executor')
    if s:
        rows.append(['1', 'bare rclpy timer period error p50/p99/max (anchor, same runs)',
                     f'{f(s["rclpy_p50_ms"])} / {f(s["rclpy_p99_ms"])} / {f(s["rclpy_max_ms"])} ms',
                     f'plain loop p99 {f(s["plain_p99_ms"])} ms', f'{f(s["rclpy_p99_over_plain_p99"], 2)}x',
                     '', ''])
    for m in ('executor', 'thread', 'thread_rt', 'thread_rt_node', 'sample', 'sample_rt', 'enc1k_rt'):
        s = loop.get(m)
        if not s:
            continue
        rows.append(['2', f'sample age at the step p50/p99, {MODE_LABEL[m]}',
                     f'{f(s["sample_age_p50_ms"])} / {f(s["sample_age_p99_ms"])} ms'
                     + (' (0 by construction)' if m.startswith('sample') else ''),
                     f'period {f(1e3 / 61.03, 2)} ms', f'{f(s["sample_age_p99_ms"] / (1e3 / 61.03), 2)} T', '', ''])
        rows.append(['2', f'encoder-to-command latency p50/p99, {MODE_LABEL[m]}',
                     f'{f(s["enc_to_cmd_latency_p50_ms"])} / {f(s["enc_to_cmd_latency_p99_ms"])} ms',
                     f'one DDS hop (encoder, probe) p99 {f(s["encoder_transport_p99_ms"])} ms',
                     f'{f(s["enc_to_cmd_latency_p99_ms"] / s["encoder_transport_p99_ms"], 2)}x',
                     '<= 2 ms (real time)', verdict(s['enc_to_cmd_latency_p99_ms'] <= 2.0)])
    s = loop.get('executor')
    if s:
        rows.append(['3', 'CPU at 61 Hz, % of one core: plant_sim / adaptive_controller / record (executor)',
                     f'{f(s["cpu_plant_sim_pct"], 1)} / {f(s["cpu_adaptive_controller_pct"], 1)} / '
                     f'{f(s["cpu_record_pct"], 1)} %', f'bare rclpy timer {f(s["cpu_anchor_rclpy_pct"], 1)} %',
                     f'{f(s["cpu_adaptive_controller_pct"] / s["cpu_anchor_rclpy_pct"], 1)}x (controller)', '', ''])
    st = r.get('step')
    if st:
        rows.append(['3', f'controller step compute time p50/p99 ({st["n_steps"]} steps x {len(st["repeats"])})',
                     f'{f(st["step_p50_us"], 1)} / {f(st["step_p99_us"], 1)} us',
                     f'plant.advance p50 {f(st["plant_advance_p50_us"], 1)} us',
                     f'{f(st["step_p50_us"] / st["plant_advance_p50_us"], 2)}x',
                     'median < 100 us', verdict(st['step_p50_us'] < 100.0)])
    sim = r.get('sim')
    if sim:
        d = sim['duration_s']
        rows.append(['4', f'lockstep closed loop, sim s per wall s (steady; end to end incl. start-up), {f(d)} s',
                     f'{f(sim["lockstep_steady_median"], 1)} ({f(sim["lockstep_end_to_end_median"], 1)})',
                     f'solve_ivp {f(sim["solve_ivp_median"], 1)}', f'{f(sim["lockstep_over_ivp"], 2)}x', '', ''])
        rows.append(['4', 'batch runner, sim s per wall s', f'{f(sim["batch_median"], 1)}',
                     f'solve_ivp {f(sim["solve_ivp_median"], 1)}', f'{f(sim["batch_over_ivp"], 2)}x', '', ''])
        rows.append(['4', 'same, sim s per CPU s: lockstep (2 processes) / batch / solve_ivp',
                     f'{f(sim["lockstep_steady_cpu_median"], 1)} / {f(sim["batch_cpu_median"], 1)} / '
                     f'{f(sim["solve_ivp_cpu_median"], 1)}', 'solve_ivp',
                     f'{f(sim["lockstep_over_ivp_cpu"], 2)}x / {f(sim["batch_over_ivp_cpu"], 2)}x', '', ''])
    rec = r.get('recording')
    if rec:
        for key, label in (('rig_61hz', 'every rig topic at 61.03 Hz'), ('encoder_1khz', 'encoder at 1 kHz')):
            x = rec[key]
            rows.append(['5', f'recorded / published, {label}, {f(x["duration_s"])} s',
                         f'{x["total_recorded"]} / {x["total_published"]} (missing {x["total_missing"]}, '
                         f'dups {x["total_duplicates"]})', f'recorder CPU {f(x["recorder_cpu_percent"], 1)} %', '',
                         'zero lost', verdict(x['total_missing'] == 0 and x['total_duplicates'] == 0
                                              and x['all_in_order'])])
    pl = r.get('player')
    if pl:
        rows.append(['5', f'player inter-message timing error p50/p99 ({pl["repeats"]} plays)',
                     f'{f(pl["interval_err_p50_ms"])} / {f(pl["interval_err_p99_ms"])} ms',
                     f'plain loop p99 {f(pl["plain_p99_ms"])} ms', f'{f(pl["ratio_p99"], 2)}x', '', ''])
    an = r.get('analysis')
    if an:
        b = an['bag']
        rows.append(['6', f'compare on a {f(b["duration_s"] / 60, 1)}-min bag ({b["messages"]} msgs), wall '
                     '(with plots / no plots)', f'{f(an["compare_s_median"], 1)} / '
                     f'{f(an["compare_no_plots_s_median"], 1)} s',
                     f'reading every message {f(an["read_all_s_median"], 1)} s',
                     f'{f(an["compare_over_read_all"], 2)}x', '', ''])
    return rows


def table(r: Dict) -> str:
    head = ['#', 'figure', 'value', 'anchor (same run)', 'ratio', 'target', 'verdict']
    lines = ['| ' + ' | '.join(head) + ' |', '|' + '---|' * len(head)]
    lines += ['| ' + ' | '.join(row) + ' |' for row in summary_rows(r)]
    return '\n'.join(lines)


def loop_tables(r: Dict) -> str:
    resummarize(r)
    loop = r.get('loop', {}).get('summary', {})
    if not loop:
        return ''
    out = ['| mode | controller p50/p99/max (ms) | plain loop p50/p99/max (ms) | rclpy timer p50/p99/max (ms) '
           '| plain loop SCHED_FIFO p99/max (ms) | ctl/plain p99 | missed periods | machine busy / steal % |',
           '|---|---|---|---|---|---|---|---|']
    for m, s in loop.items():
        out.append(f'| {MODE_LABEL[m]} | {f(s["ctl_p50_ms"])} / {f(s["ctl_p99_ms"])} / {f(s["ctl_max_ms"])} | '
                   f'{f(s["plain_p50_ms"])} / {f(s["plain_p99_ms"])} / {f(s["plain_max_ms"])} | '
                   f'{f(s["rclpy_p50_ms"])} / {f(s["rclpy_p99_ms"])} / {f(s["rclpy_max_ms"])} | '
                   + (f'{f(s["fifo_p99_ms"])} / {f(s["fifo_max_ms"])}' if s.get('fifo_applied') else 'not permitted')
                   + f' | {f(s["ctl_p99_over_plain_p99"], 2)} | {f(s["missed_periods"], 0)} | '
                   f'{f(s.get("machine_busy_pct"), 0)} / {f(s.get("machine_steal_pct"), 1)} |')
    out += ['', '| mode | sample age p50/p99 (ms) | enc-to-cmd latency p50/p99/max (ms) | step stamp to command '
            'receipt p50/p99 (ms) | encoder hop p50/p99 (ms) |', '|---|---|---|---|---|']
    for m, s in loop.items():
        out.append(f'| {MODE_LABEL[m]} | {f(s["sample_age_p50_ms"])} / {f(s["sample_age_p99_ms"])} | '
                   f'{f(s["enc_to_cmd_latency_p50_ms"])} / {f(s["enc_to_cmd_latency_p99_ms"])} / '
                   f'{f(s["enc_to_cmd_latency_max_ms"])} | {f(s["step_to_cmd_receive_p50_ms"])} / '
                   f'{f(s["step_to_cmd_receive_p99_ms"])} | {f(s["encoder_transport_p50_ms"])} / '
                   f'{f(s["encoder_transport_p99_ms"])} |')
    out += ['', 'Per repeat (p99, ms): controller period error | plain loop | encoder-to-command latency', '',
            '| mode | controller p99 | plain loop p99 | latency p99 |', '|---|---|---|---|']
    for m, s in loop.items():
        out.append(f'| {MODE_LABEL[m]} | ' + ', '.join(f(x) for x in s.get('per_run_ctl_p99_ms', [])) + ' | '
                   + ', '.join(f(x) for x in s.get('per_run_plain_p99_ms', [])) + ' | '
                   + ', '.join(f(x) for x in s.get('per_run_latency_p99_ms', [])) + ' |')
    out += ['', '| mode | plant_sim % | adaptive_controller % | record % | bare rclpy timer % | plain loop % |',
            '|---|---|---|---|---|---|']
    for m, s in loop.items():
        out.append(f'| {MODE_LABEL[m]} | {f(s["cpu_plant_sim_pct"], 1)} | {f(s["cpu_adaptive_controller_pct"], 1)} | '
                   f'{f(s["cpu_record_pct"], 1)} | {f(s["cpu_anchor_rclpy_pct"], 1)} | '
                   f'{f(s["cpu_anchor_plain_pct"], 2)} |')
    return '\n'.join(out)


def rec_tables(r: Dict) -> str:
    rec = r.get('recording')
    if not rec:
        return ''
    out = []
    for key in ('rig_61hz', 'encoder_1khz'):
        x = rec[key]
        out += [f'{f(x["duration_s"])} s, encoder {f(x["encoder_hz"])} Hz (others 61.03 Hz): wall {f(x["wall_s"])} s, '
                f'bag {f(x["bag_bytes"] / 1e6, 1)} MB, recorder exit code {x["recorder_rc"]}', '',
                '| topic | published | recorded | missing | duplicates | in order |', '|---|---|---|---|---|---|']
        for t, v in x['topics'].items():
            out.append(f'| {t} | {v["published"]} | {v["recorded"]} | {v["missing"]} | {v["duplicates"]} | '
                       f'{"yes" if v["in_order"] else "NO"} |')
        out.append('')
    return '\n'.join(out)


def findings(r: Dict) -> List[str]:
    """Sentences on each target, computed from the numbers."""
    out = []
    resummarize(r)
    loop = r.get('loop', {}).get('summary', {})
    ex, th = loop.get('executor'), loop.get('thread')
    if ex and th:
        timing = [m for m in ('executor', 'thread', 'thread_rt', 'thread_rt_node') if m in loop]
        best = min(timing, key=lambda m: loop[m]['ctl_p99_over_plain_p99'])
        out.append('**Timing (1).** Controller p99 period error / plain-loop p99 in the same runs: '
                   + ', '.join(f'{MODE_LABEL[m]} {f(loop[m]["ctl_p99_over_plain_p99"], 2)}x '
                               f'({verdict(loop[m]["ctl_p99_over_plain_p99"] <= 1.5)}; p99 {f(loop[m]["ctl_p99_ms"])} ms)'
                               for m in timing) + '; '
                   f'the bare rclpy timer itself is at {f(ex["rclpy_p99_over_plain_p99"], 2)}x. Lower ratio here: '
                   f'{MODE_LABEL[best]}. Absolute p99 values are set by the shared machine (the plain loop, which '
                   f'does nothing but sleep, shows p99 {f(ex["plain_p99_ms"])} ms and max {f(ex["plain_max_ms"])} ms '
                   f'in the same windows'
                   + ((f'; the same loop at SCHED_FIFO priority 50 has p99 {f(ex["fifo_p99_ms"])} ms, max '
                       f'{f(ex["fifo_max_ms"])} ms: the p99 tail is time spent waiting for a CPU on the saturated machine, '
                       'which a real-time priority removes; the max, tens of ms or more in every mode and anchor, '
                       'SCHED_FIFO included, are stalls of the whole VM that nothing inside it removes' if ex['fifo_p99_ms'] <= 0.5 * ex['plain_p99_ms'] else
                       f'; the same loop at SCHED_FIFO priority 50 still shows p99 {f(ex["fifo_p99_ms"])} ms, max '
                       f'{f(ex["fifo_max_ms"])} ms, so the tail is below the guest scheduler (the VM)')
                      if ex.get('fifo_applied') else '') + f'; all CPUs of the machine were {f(ex.get("machine_busy_pct"), 0)} % busy during '
                   f'the windows (median), steal {f(ex.get("machine_steal_pct"), 1)} %).')
    fresh = {m: loop[m] for m in ('sample_rt', 'enc1k_rt', 'sample', 'thread_rt_node', 'thread', 'executor')
             if m in loop}
    if fresh:
        parts = [f'{MODE_LABEL[m]} p99 {f(s["enc_to_cmd_latency_p99_ms"])} ms (age p99 {f(s["sample_age_p99_ms"])} ms)'
                 for m, s in fresh.items()]
        met = [m for m, s in fresh.items() if s['enc_to_cmd_latency_p99_ms'] <= 2.0]
        best = min(fresh, key=lambda m: fresh[m]['enc_to_cmd_latency_p99_ms'])
        sb = fresh[best]
        txt = ('**Freshness (2).** Encoder-to-command latency: ' + '; '.join(parts) + '. ')
        if met:
            txt += f'Target p99 <= 2 ms met by: {", ".join(MODE_LABEL[m] for m in met)}. '
        else:
            txt += (f'Target p99 <= 2 ms missed in every mode; closest: {MODE_LABEL[best]}, p99 '
                    f'{f(sb["enc_to_cmd_latency_p99_ms"])} ms (per repeat: '
                    + ', '.join(f(x, 2) for x in sb.get('per_run_latency_p99_ms', [])) + ' ms). ')
        txt += (f'In that mode one hop alone (encoder stamp to the probe\'s receipt: the plant\'s publishing plus '
                f'one Fast DDS delivery to a Python subscriber, no controller) takes p50 '
                f'{f(sb["encoder_transport_p50_ms"])} / p99 {f(sb["encoder_transport_p99_ms"])} ms; the command path '
                f'is two such hops (plant -> controller -> probe) plus the step, so its floor is about twice that: the '
                f'measured p99 is {f(sb["enc_to_cmd_latency_p99_ms"] / sb["encoder_transport_p99_ms"], 2)}x one hop. '
                'What is left is the cost of two rclpy (Python) hops on this shared machine, not scheduling or the '
                'control law; a lower figure needs fewer Python layers per hop (not measured here). ')
        txt2 = ''
        cands = [m for m in ('sample_rt', 'enc1k_rt') if m in loop]
        if len(cands) == 2:
            cpu = {m: loop[m]['cpu_plant_sim_pct'] + loop[m]['cpu_adaptive_controller_pct'] + loop[m]['cpu_record_pct']
                   for m in cands}
            best = min(cands, key=lambda m: (loop[m]['enc_to_cmd_latency_p99_ms'], cpu[m]))
            other = [m for m in cands if m != best][0]
            txt2 = (f'Choice: **{MODE_LABEL[best]}** - latency p99 {f(loop[best]["enc_to_cmd_latency_p99_ms"])} ms at '
                    f'{f(cpu[best], 0)} % of a core for plant + controller + recorder, against '
                    f'{f(loop[other]["enc_to_cmd_latency_p99_ms"])} ms at {f(cpu[other], 0)} % for {MODE_LABEL[other]}.')
            if best == 'sample_rt':
                txt2 += (' The period of a sample-triggered loop is the sample stream\'s (on the rig, the encoder '
                         'board\'s hardware clock); its period error in the table is plant_sim\'s publish timer.')
        out.append(txt + txt2)
    st = r.get('step')
    if st:
        out.append(f'**Step time (3).** controller.step median {f(st["step_p50_us"], 1)} us '
                   f'({verdict(st["step_p50_us"] < 100)}, target < 100 us), '
                   f'{f(100 * st["step_p50_us"] * 1e-6 * 61.03, 2)} % of the period.')
    rec = r.get('recording')
    if rec:
        for key in ('rig_61hz', 'encoder_1khz'):
            x = rec[key]
            ok = x['total_missing'] == 0 and x['total_duplicates'] == 0 and x['all_in_order']
            out.append(f'**Recording (5), {key}.** {x["total_recorded"]} of {x["total_published"]} messages recorded '
                       f'over {f(x["duration_s"])} s, {x["total_missing"]} missing, {x["total_duplicates"]} duplicates: '
                       f'{verdict(ok)}.')
    return out


METHOD = """\
## Run it

    bash scripts/setup.sh                  # once (README)
    export ROS_DOMAIN_ID=<yours>           # the nodes run on it (bench.sh picks one in 100..200 if unset)
    scripts/bench.sh --quick               # ~10 min: 600 periods x 2 per mode, 60 s recording, 5-min bag
    scripts/bench.sh                       # ~60 min: 3000 periods x 3 per mode, 30-min recording, 30-min bag
    python bench/report.py bench/results/latest_full.json [--also bench/results/latest_quick.json]
                                           # this document again from saved results

Files: bench/run_all.py (the plan of each mode, JSON, table), bench/loop_bench.py (rig runs),
bench/probe.py (the measuring subscriber), bench/timing_baselines.py (anchors), bench/sim_bench.py
(step time, simulation speed), bench/ivp_baseline.py (solve_ivp closed loop), bench/rec_bench.py
(recorder via wdm_bags' bench/bench_record.py, player), bench/analysis_bench.py (30-min bag, compare),
bench/report.py (this document). Real-time modes use `chrt -f 50` and SCHED_FIFO; where that is not
permitted the anchors and the probe fall back to normal scheduling (the table says "not permitted") and
the `chrt` modes are skipped.

## How it is measured

- **Anchors beside each figure, in the same run.** The plain Python loop sleeping to absolute deadlines
  and the bare rclpy timer (bench/timing_baselines.py) run as their own processes *during* each rig run,
  over the same window, so they see the same load as the controller; ratios are per run, then the median
  over repeats. The rig runs of the modes are interleaved (A, B, C, D, A, B, ...), so a change in the
  machine's load hits every mode alike.
- **A rig run**: `record --all`, `plant_sim` (real time, delta_adaptive configuration), `adaptive_controller`
  (delta_adaptive gains, `use_sim_time false`, one timing mode) and bench/probe.py (one subscriber process)
  on $ROS_DOMAIN_ID; 6 s warm-up, then the window.
- **Period error** comes from the controller's own step stamps: ControllerState.header.stamp is the
  ROS-clock time taken at the start of the step (timer modes) or the sample's stamp (sample mode); steps
  holding the safe command are excluded. A missed period counts where a gap exceeds 1.5 T.
- **Sample age** is ControllerState.sample_age (step time minus the stamp of the newest sample). In
  sample mode the node writes 0 (the step is the sample's arrival); the latency column is then the
  honest figure.
- **Encoder-to-command latency**: in the probe, the receive time of /wdm/wing_cmd minus the stamp of the
  encoder sample that step used (step stamp - sample_age, matched through ControllerState); the plant
  stamps a sample with the ROS-clock time at which it is taken, so this is end to end: plant -> DDS ->
  controller (waiting for its step in timer modes) -> DDS -> probe. The *encoder hop* column is the
  probe's receive time of /wdm/encoder minus its stamp: one DDS hop, the floor of any latency here.
- **CPU** per node: utime+stime from /proc/<pid>/stat over the window, % of one core.
- **Step compute time**: AdaptiveController.step timed with perf_counter_ns in-process on the batch
  runner's closed loop, beside Plant.advance over the same periods.
- **Simulation speed**: delta_adaptive closed loop, same duration for all three. Lockstep: plant_sim
  (lockstep) + adaptive_controller (trigger sample), both on sim time, over DDS; "steady" is the slope
  between a 2 s and the full-length run (start-up removed), "end to end" is the full run's plant process
  start to exit. solve_ivp baseline: bench/ivp_baseline.py (RK45, rtol 1e-6, atol 1e-9, integrated
  between control steps, servo as a third state, same encoder quantization and controller); its
  trajectory is checked against the batch runner's (max difference printed below). CPU-based rates are
  given too, because the wall rate of a one-core job swings with the shared machine's load.
- **Recording**: wdm_bags' own benchmark (ros2_ws/src/wdm_bags/bench/bench_record.py, imported): the
  installed `record` and the numbered-message load generator `wdm_bags.rig_publisher`, counts read back
  from the bag. **Player**: `play --timing-log` on a recorded rig bag with the probe subscribed; the
  error of each inter-message interval against the recorded one, beside the plain loop run at the same time.
- **Comparison**: the batch runner's closed loop written as a rosbag2/MCAP bag with wdm_bags' own writer
  (every rig topic at every step), then the installed `compare` on it, beside reading every message of it.

## Modes measured (the rig runs)

| mode | controller | plant_sim | encoder |
|---|---|---|---|
| rclpy timer (executor) | `trigger timer`, `timing_mode executor` (the default) | normal | 61.03 Hz |
| own thread | `timing_mode thread`: wdm_controller/deadline_loop.py, sleeps to absolute deadlines, steps and publishes from that thread | normal | 61.03 Hz |
| own thread at FIFO 50 (thread_priority) | as above, `thread_priority 50`: only that thread SCHED_FIFO | normal | 61.03 Hz |
| own thread, controller process FIFO 50 (chrt) | as above, the whole process under `chrt -f 50` (executor and DDS threads too) | normal | 61.03 Hz |
| sample-triggered | `trigger sample` in real time | normal | 61.03 Hz |
| sample-triggered, plant + controller FIFO 50 | as above, under `chrt -f 50` | `chrt -f 50` | 61.03 Hz |
| encoder 1 kHz, own thread, plant + controller FIFO 50 | `timing_mode thread`, `thread_priority 50`, under `chrt -f 50` | `chrt -f 50`, `publish_rate_hz 1000` | 1 kHz |

The probe runs at SCHED_FIFO 60 (where permitted) so that the instrument is not the slowest reader on the
loaded machine; the recorder always runs at normal priority.

Why real-time priority matters here, and why a priority on the control thread alone is not enough: on
this machine the CPUs are busy most of the time (column "machine busy"), so a normal-priority process
that wakes at its deadline waits in the run queue for a CPU; that wait, not the timer, is the tail of
every normal-priority figure (the plain loop included). SCHED_FIFO removes the wait (the SCHED_FIFO plain
loop anchor). But a Python thread must also take the GIL to run: with `thread_priority` alone, the
control thread wakes on time and then waits for the GIL held by the node's executor thread, which runs
at normal priority and is itself waiting for a CPU (a priority inversion); the whole process at
SCHED_FIFO (`chrt -f 50 scripts/run_node.sh wdm_controller adaptive_controller ...`) removes that too.
On the rig computer this is how the controller should be started (with `thread_priority` for the loop,
or `chrt` for the node); it needs CAP_SYS_NICE or an rtprio limit (`ulimit -r`, /etc/security/limits.conf).

## Choices for freshness (2)

With the encoder and the control timer both at 61.03 Hz and not synchronised, the newest sample is up to
one period old at the step (its age depends on the phase of the two clocks), so a 2 ms target cannot be met
by a 61 Hz timer-driven step on a 61 Hz stream whatever the transport. Two ways out, both measured:
- *sample-triggered steps* (`trigger: sample` in real time): the step runs when the sample arrives, so
  the age is one DDS hop; the control period then follows the sample stream (the rig's encoder board
  or plant_sim's publish timer) instead of the controller's own clock;
- *a faster encoder stream* (plant_sim `publish_rate_hz: 1000`) with the controller's own 61.03 Hz
  deadline thread: the newest sample is at most 1 ms old plus one hop, the period stays the
  controller's, at the price of ~16x the encoder traffic (CPU of plant, controller and recorder in the
  table above).
The choice between them is computed from the measured numbers (Findings above).
"""


def write_doc(r: Dict, path: Path, json_path: Path) -> None:
    m = r['machine']
    plan = r['plan']
    mode = r['mode']
    sim = r.get('sim', {})
    parts = [
        '# Benchmarks (issue 6)',
        '',
        f'Generated by `scripts/bench.sh{" --quick" if mode == "quick" else ""}` (mode **{mode}**), results file '
        f'`{json_path.relative_to(path.parents[1]) if path.parents[1] in json_path.parents else json_path}`. '
        'Every number below comes from that run; regenerate with `python bench/report.py RESULTS.json`.',
        '',
        f'- Machine: {m["cpu"]}, {m["cores"]}, kernel {m["kernel"]}, Python {m["python"]}; load average at start '
        f'{m["load_avg_at_start"]} (a shared VM: other developers\' builds and tests run beside it).',
        f'- Date: {m["date_utc"]}, git {m["git"]}, run wall time {f(r.get("wall_s", float("nan")) / 60, 1)} min.',
        f'- Plan: {json.dumps(plan)}',
        *[f'- Resumed at {x["utc"]} (UTC, `scripts/bench.sh --resume {json_path.name} --sections {",".join(x["sections"])}`,'
          f' load average then {x["machine"]["load_avg_at_start"]}): the first invocation had stopped after its '
          'earlier sections; every section\'s numbers come from one invocation each.' for x in r.get('resumed', [])],
        '',
        '## Summary (medians over repeats)',
        '',
        table(r),
        '',
        '## Findings',
        '',
        *[f'- {x}' for x in findings(r)],
        '',
    ]
    lt = loop_tables(r)
    if lt:
        parts += ['## Controller loop, freshness and CPU per mode (medians over repeats)', '', lt, '']
    if sim:
        parts += ['## Simulation speed', '',
                  f'{f(sim["duration_s"])} s of delta_adaptive, {sim["repeats"]} repeats; per repeat (sim s per wall s): '
                  f'lockstep steady {", ".join(f(x, 1) for x in sim["lockstep_steady"])}; batch '
                  f'{", ".join(f(x, 1) for x in sim["batch"])}; solve_ivp {", ".join(f(x, 1) for x in sim["solve_ivp"])}. '
                  f'Lockstep start-up (two processes, discovery) about {f(sim["lockstep_startup_s"], 1)} s. '
                  f'solve_ivp against the batch runner: max |theta difference| {f(sim["ivp_vs_batch_max_deg"], 9)} deg '
                  '(the same closed loop).', '']
    an = r.get('analysis')
    if an:
        b = an['bag']
        parts += ['## Comparison CLI', '',
                  f'Bag: {f(b["duration_s"])} s from the batch runner ({b["steps"]} steps, {b["messages"]} messages, '
                  f'{f(b["bag_bytes"] / 1e6, 1)} MB; batch {f(b["batch_wall_s"], 1)} s, writing '
                  f'{f(b["write_wall_s"], 1)} s). Per repeat: compare {", ".join(f(x, 1) for x in an["compare_s"])} s, '
                  f'--no-plots {", ".join(f(x, 1) for x in an["compare_no_plots_s"])} s, reading all messages '
                  f'{", ".join(f(x, 2) for x in an["read_all_s"])} s.', '']
    pl = r.get('player')
    if pl:
        parts += ['## Player', '',
                  f'Bag {Path(pl["bag"]).name} (recorded by the benchmark); per play: interval error p99 '
                  f'{", ".join(f(x["interval_err_ms"]["p99"]) for x in pl["runs"])} ms, max '
                  f'{", ".join(f(x["interval_err_ms"]["max"]) for x in pl["runs"])} ms; lateness against the bag\'s '
                  f'timeline p99 {f(pl["lateness_p99_ms"])} ms (median); plain loop p99 in the same windows '
                  f'{", ".join(f(x["anchor_plain"]["p99_ms"]) for x in pl["runs"])} ms.', '']
    rt = rec_tables(r)
    if rt:
        parts += ['## Recording: published against recorded', '', rt]
    parts += [METHOD]
    parts += kept_sections(path)
    path.write_text('\n'.join(parts) + '\n', encoding='utf-8')


_SECTION = re.compile(r'<!-- BEGIN (\S+) -->.*?<!-- END \1 -->', re.S)


def kept_sections(path: Path) -> List[str]:
    """The ``<!-- BEGIN name --> ... <!-- END name -->`` sections of the existing document.

    Other benchmark scripts (bench/foxglove_bench.py and the like) own such a section each
    and rewrite only it; regenerating the main document keeps them, appended at the end.
    """
    if not path.exists():
        return []
    return ['\n' + m.group(0) + '\n' for m in _SECTION.finditer(path.read_text(encoding='utf-8'))]


def append_other(path: Path, other: Dict, other_json: Path) -> None:
    """Append the summary table of a second run (e.g. the --quick run of the same code) to the document."""
    m = other['machine']
    text = ['', f'## Also: the {other["mode"]} run of {m["date_utc"]} (git {m["git"]}, load average at start '
            f'{m["load_avg_at_start"]}), `{other_json.name}`', '',
            'Same code, shorter runs (plan ' + json.dumps(other['plan']) + '); shown because the verdicts of the '
            'normal-priority modes move with the machine\'s load from run to run.', '', table(other),
            '', *[f'- {x}' for x in findings(other)], '']
    with open(path, 'a', encoding='utf-8') as fh:
        fh.write('\n'.join(text))


if __name__ == '__main__':
    import argparse
    ap = argparse.ArgumentParser(description='docs/benchmarks.md from results JSON')
    ap.add_argument('results')
    ap.add_argument('--also', help='a second results JSON whose summary is appended')
    a = ap.parse_args()
    src = Path(a.results)
    res = json.loads(src.read_text())
    print(table(res))
    root = Path(__file__).resolve().parents[1]
    doc = root / 'docs' / 'benchmarks.md'
    write_doc(res, doc, src.resolve())
    if a.also:
        append_other(doc, json.loads(Path(a.also).read_text()), Path(a.also))
