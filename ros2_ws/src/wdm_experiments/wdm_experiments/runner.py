"""Run one of the paper's experiments with the real nodes (``scripts/experiment.sh`` is this command):

  experiment NAME [--cycles N] [--realtime] [--out DIR] [--warm ESTIMATES.yaml]
                  [--hardware emulated-serial|emulated-sysfs] [--live]

NAME: delta_nonadaptive | delta_adaptive | delta_high_rate | delta_large_high_rate |
      f18_no_inertia | f18_adaptive | open_loop_excitation |
      delta_beyond | delta_high_rate_beyond | delta_large_high_rate_beyond | f18_beyond
Lockstep (sim time, faster than real time, deterministic) unless --realtime.  Results go to
DIR/<name>_<UTC timestamp>/ (DIR default: bags/): bag/ (wdm_bags record: the record), then from the bag
csv/ (wdm_bags export: controller_state.csv, estimates.csv, wing_cmd.csv), estimates.yaml (the final
estimates: pass it to --warm for a warm start), summary.txt, summary.json (wdm_bags summary), logs/.
Prints the per-cycle summary.
--live: also start wdm_foxglove's foxglove_bridge (Foxglove: ws://127.0.0.1:8765); implies --realtime.
--hardware: the emulated rig (wdm_hw_bridge's emulator + hw_bridge) instead of plant_sim; implies --realtime.
Uses ROS_DOMAIN_ID from the environment (a random one in 100..199 if unset).

The nodes are started, watched and stopped by wdm_ros.supervisor: each one's log in logs/, readiness
taken from the graph (each node's own /wdm/ready announcement), a node that dies stops the run with
its exit code (2 = it refused its configuration) and the tail of its log.
"""
from __future__ import annotations

import argparse
import os
import random
import sys
import time
from pathlib import Path
from typing import Optional, Sequence

import yaml

from wdm_core.errors import ConfigError
from wdm_experiments.catalog import RUNNABLE, find_config
from wdm_ros.supervisor import Announced, NodeFailed, Supervisor, exit_on_signals, find_executable

MANEUVER_PERIOD_S = 16.7        # s per cycle of the paper's maneuvers (the --cycles unit)
REALTIME_MARGIN_S = 5.0         # s the real-time plant runs beyond the maneuvers (the controller's start-up)
HARDWARE_MARGIN_S = 3.0         # s the emulated-hardware run lasts beyond them (likewise)
HARDWARE_MODES = {'emulated-serial': 'serial', 'emulated-sysfs': 'sysfs'}
READY_TIMEOUT_S = 120.0         # s a node may take to announce itself (a loaded machine)


def parse_args(argv: Optional[Sequence[str]]) -> argparse.Namespace:
    usage = __doc__.split('\n\n')[1].strip()
    ap = argparse.ArgumentParser(prog='experiment.sh', usage=usage, description=__doc__.split('\n')[0])
    ap.add_argument('name', metavar='NAME')
    ap.add_argument('--cycles', type=float, default=8.0)
    ap.add_argument('--realtime', action='store_true')
    ap.add_argument('--out', default=None)
    ap.add_argument('--warm', default=None)
    ap.add_argument('--hardware', default=None)
    ap.add_argument('--live', action='store_true')
    args = ap.parse_args(argv)
    if args.name not in RUNNABLE:
        ap.error(f"unknown experiment '{args.name}'; choose one of {', '.join(RUNNABLE)}")
    if args.hardware is not None and args.hardware not in HARDWARE_MODES:
        ap.error('--hardware must be emulated-serial or emulated-sysfs')
    if args.hardware and args.name == 'open_loop_excitation':
        ap.error('--hardware is for the closed-loop experiments')
    if not args.cycles > 0:
        ap.error(f'--cycles must be > 0, got {args.cycles}')
    # real time: lockstep's start gate counts subscribers; the emulated board runs on the wall clock
    args.realtime = args.realtime or args.live or bool(args.hardware)
    return args


def _installed(package: str, executable: str) -> bool:
    try:
        find_executable(package, executable)
        return True
    except FileNotFoundError:
        return False


def _plant_block(path: str) -> dict:
    data = yaml.safe_load(Path(path).read_text()) or {}
    return (data.get('plant_sim') or {}).get('ros__parameters') or {}


def run_experiment(args: argparse.Namespace) -> int:
    name = args.name
    files = {'exp': find_config(name), 'ctl': find_config('adaptive_controller'), 'plant': find_config('plant_sim')}
    duration = round(args.cycles * MANEUVER_PERIOD_S, 6)
    root = Path(os.environ.get('WDM_ROOT', os.getcwd()))
    out = Path(args.out) if args.out else root / 'bags'
    run = (out / f'{name}_{time.strftime("%Y%m%d-%H%M%S", time.gmtime())}').resolve()
    (run / 'logs').mkdir(parents=True, exist_ok=True)
    warm = str(Path(args.warm).resolve()) if args.warm else None
    lockstep = not args.realtime
    driver = 'excitation' if name == 'open_loop_excitation' else 'adaptive_controller'
    if not _installed('wdm_bags', 'record'):
        raise FileNotFoundError('wdm_bags record is not installed (the run is recorded to a bag only)')

    plant_args = ['--ros-args', '--params-file', files['plant'], '--params-file', files['exp']]
    ctl_args = ['--ros-args', '--params-file', files['ctl'], '--params-file', files['exp']]
    if lockstep:
        plant_args += ['-p', f'max_sim_time_s:={duration}']
    else:
        # real time: the controller starts its maneuver clock at its first fresh sample, ~2 s after start-up
        plant_args += ['-p', f'max_sim_time_s:={duration + REALTIME_MARGIN_S}', '-p', 'lockstep:=false']
        ctl_args += ['-p', 'trigger:=timer', '-p', 'use_sim_time:=false']
    if warm:
        ctl_args += ['-p', f'estimates_file:={warm}']
    if lockstep:
        # the start-up handshake of wdm_ros.readiness (README "Topics"): the plant publishes its first
        # sample only once the driver and the bag recorder have matched its topics (announced on
        # /wdm/ready) and its publishers matched them; the controller's first step waits likewise.
        ctl_args += ['-p', 'ready_wait_for:=plant_sim,wdm_bag_recorder']
        plant_args += ['-p', f'ready_wait_for:={driver},wdm_bag_recorder']
    mode = 'real time' if args.realtime else 'lockstep'
    print(f'[experiment] {name}: {args.cycles:g} cycles ({duration:g} s sim time), {mode}, '
          f'ROS_DOMAIN_ID={os.environ["ROS_DOMAIN_ID"]} -> {run}', flush=True)

    t0 = time.monotonic()
    with Supervisor(run / 'logs') as sup:
        announced = Announced()
        # In lockstep the handshake orders the first message, so the nodes start together and each
        # one's readiness is checked afterwards; in real time each is ready before the next starts.
        wait = None if lockstep else announced
        sup.start('record', 'wdm_bags', 'record',
                  ['-o', run / 'bag', '--all', '--experiment', name,
                   '--params-file', files['exp'], '--params-file', files['ctl']],
                  ready=wait, timeout=READY_TIMEOUT_S)
        if args.live:
            from ament_index_python.packages import get_package_share_directory
            fox_cfg = Path(get_package_share_directory('wdm_foxglove')) / 'config' / 'foxglove_bridge.yaml'
            sup.start('foxglove_bridge', 'wdm_foxglove', 'foxglove_bridge', ['--ros-args', '--params-file', fox_cfg])
            print('[experiment] live: open Foxglove > Open connection > Foxglove WebSocket > ws://127.0.0.1:8765')
        if args.hardware:
            from wdm_hw_bridge.run_emulated import start_rig
            block = _plant_block(files['exp'])
            test_model, theta0 = block.get('test_model', 'none'), block.get('theta0_deg', 0.0)
            hw_mode = HARDWARE_MODES[args.hardware]
            print(f'[experiment] starting the emulated rig ({hw_mode}, test model {test_model}, theta0 {theta0} deg)')
            start_rig(sup, hw_mode, run / 'hw', test_model, emulator_args=['--theta0-deg', str(theta0)])
            sup.start('controller', 'wdm_controller', 'adaptive_controller', ctl_args, ready=announced,
                      timeout=READY_TIMEOUT_S)
            t0 = time.monotonic()
            sup.watch(duration + HARDWARE_MARGIN_S)   # + the controller's start-up before its maneuver clock runs
            wall = time.monotonic() - t0
            sup.stop(sup.procs[-1])                   # the controller, then (close) the bridge, the emulator ...
            print(f'[experiment] emulated-hardware run finished after {wall:.1f} s')
        else:
            if driver == 'excitation':
                exc_args = ['--ros-args', '--params-file', files['exp'], '-p', f'duration_s:={duration}']
                exc_args += (['-p', 'trigger:=timer'] if args.realtime else
                             ['-p', 'trigger:=sample', '-p', 'use_sim_time:=true',
                              '-p', 'ready_wait_for:=plant_sim,wdm_bag_recorder'])
                drv = sup.start('excitation', 'wdm_experiments', 'excitation', exc_args, ready=wait,
                                timeout=READY_TIMEOUT_S, expect_exit=True)
            else:
                drv = sup.start('controller', 'wdm_controller', 'adaptive_controller', ctl_args, ready=wait,
                                timeout=READY_TIMEOUT_S)
            t0 = time.monotonic()
            plant = sup.start('plant_sim', 'wdm_plant_sim', 'plant_sim', plant_args, expect_exit=True)
            if lockstep:     # every node that stays up must have announced itself (no sleeps, no log lines)
                for proc in sup.procs:
                    if proc is not plant and proc.name != 'foxglove_bridge' and proc.alive():
                        sup.wait_ready(proc, announced, READY_TIMEOUT_S)
            rc = sup.wait_exit(plant)       # the plant ends the run; a node dying meanwhile raises NodeFailed
            wall = time.monotonic() - t0
            # end of run, in order: the driver first -- it waits until every subscriber acknowledged its
            # last messages -- then (close) the recorders, which write what is still queued
            sup.stop(drv)
            if rc != 0:
                print(f'experiment.sh: plant_sim exited with {rc} (see {plant.log}):\n{plant.tail(5)}',
                      file=sys.stderr)
                return rc
    print(f'[experiment] run finished in {wall:.1f} s wall for {duration:g} s '
          f'{"real time" if args.realtime else "sim time"}')
    # from the bag: the CSV files (wdm_bags export) and, of a closed-loop run, the per-cycle summary and the
    # final estimates (wdm_bags summary: summary.txt, summary.json, estimates.yaml)
    from wdm_bags import export, summary
    tables = export.read_tables(run / 'bag')
    export.write_tables(run / 'csv', tables)
    if name != 'open_loop_excitation':
        if summary.main([str(run)]) != 0:
            return 1
    else:
        rows = len(tables.get('wing_cmd', ([], []))[1])
        print(f'[experiment] open-loop excitation recorded; wing_cmd rows: {rows}')
    print(f'[experiment] results in {run}')
    return 0


def main(argv: Optional[Sequence[str]] = None) -> int:
    args = parse_args(argv)
    os.environ.setdefault('ROS_DOMAIN_ID', str(random.randint(100, 199)))
    exit_on_signals()
    try:
        return run_experiment(args)
    except NodeFailed as exc:
        print(f'experiment.sh: {exc}', file=sys.stderr)
        return exc.exit_code
    except ConfigError as exc:
        print(f'experiment.sh: {exc}', file=sys.stderr)
        return 2
    except FileNotFoundError as exc:
        print(f'experiment.sh: {exc}; build first: bash scripts/setup.sh', file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print('experiment.sh: interrupted; the nodes were stopped', file=sys.stderr)
        return 130


if __name__ == '__main__':
    sys.exit(main())
