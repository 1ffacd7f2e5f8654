"""`ros2 run wdm_bags whatif BAG --params-file P [-o OUT]`: the controller on a recorded run.

Replays only /wdm/encoder (and /clock) of BAG into a fresh adaptive_controller started with
the given parameter file(s) (other gains, adaptation settings ...), and records the new run
(encoder, command, controller state, estimates) into a new bag, with the source bag and the
parameter files embedded.  By default the controller runs with trigger=sample and
use_sim_time=true, so every control step happens at a recorded sample's stamp, whatever the
replay speed.  Caveat: this is an open-loop replay -- the recorded angle does not respond to
the new commands; it shows what the controller would command and estimate on that motion.
The recorder, the controller and the player are started, watched and stopped by wdm_ros.supervisor
(the replay starts once the recorder has announced on /wdm/ready that it matched the controller's
outputs); their logs go to ``<output>.logs/`` beside the new bag.
"""

import argparse
import sys
import time
from pathlib import Path
from typing import List, Optional

from . import runpath
from .bagfile import BagReader

CONTROLLER_OUTPUTS = ['/wdm/wing_cmd', '/wdm/controller_state', '/wdm/estimates']
RECORD_TOPICS = ['/wdm/encoder', '/wdm/wing_cmd', '/wdm/controller_state', '/wdm/estimates',
                 '/wdm/estimates_array', '/clock']


def main(argv: Optional[List[str]] = None) -> int:
    p = argparse.ArgumentParser(prog='whatif', description=__doc__.split('\n')[0])
    p.add_argument('bag', help='recorded run with /wdm/encoder: run directory, bag directory or .mcap file')
    p.add_argument('--params-file', action='append', required=True,
                   help='controller parameter file (repeatable, later ones override)')
    p.add_argument('-o', '--output', help='new bag (default bags/whatif-<source>-<time>)')
    p.add_argument('-r', '--rate', type=float, default=1.0, help='replay rate factor')
    p.add_argument('--trigger', choices=['sample', 'timer', 'file'], default='sample',
                   help="controller trigger: 'sample' (default), 'timer', or 'file' = as in "
                        "the parameter file")
    p.add_argument('--encoder-topic', default='/wdm/encoder')
    p.add_argument('--controller', default='wdm_controller/adaptive_controller',
                   help='package/executable of the controller')
    p.add_argument('--set', action='append', default=[], metavar='NAME:=VALUE',
                   help='extra controller parameter (-p NAME:=VALUE); repeatable')
    p.add_argument('--experiment', default='', help='experiment name stored in the new bag')
    p.add_argument('--skip-damaged', action='store_true',
                   help='replay the intact chunks of a damaged source bag instead of refusing it')
    args = p.parse_args(sys.argv[1:] if argv is None else argv)

    try:
        loc = runpath.resolve(args.bag)
        args.bag = str(loc.bag)
        source = BagReader(loc.bag, skip_damaged=args.skip_damaged)
    except (OSError, ValueError) as exc:
        print(f'whatif: {str(exc) or exc.__class__.__name__}', file=sys.stderr)
        return 2
    if args.encoder_topic not in source.topics:
        print(f'whatif: {args.bag} has no {args.encoder_topic}', file=sys.stderr)
        return 2
    for path in args.params_file:
        if not Path(path).is_file():
            print(f'whatif: no parameter file {path}', file=sys.stderr)
            return 2
    from wdm_ros.supervisor import Announced, NodeFailed, Supervisor, exit_on_signals, find_executable
    try:
        pkg, exe = args.controller.split('/')
        for package, name in ((pkg, exe), ('wdm_bags', 'record'), ('wdm_bags', 'play')):
            find_executable(package, name)
    except (ValueError, FileNotFoundError) as exc:
        print(f'whatif: {exc}', file=sys.stderr)
        return 2
    if args.output:
        out = Path(args.output)
    else:
        from .record import default_bag_dir
        out = default_bag_dir(f'whatif-{loc.label}-'
                              f'{time.strftime("%Y%m%d-%H%M%S", time.gmtime())}')

    ros = ['--ros-args']
    for path in args.params_file:
        ros += ['--params-file', str(path)]
    if args.trigger != 'file':
        ros += ['-p', f'trigger:={args.trigger}']
    ros += ['-p', 'use_sim_time:=true']
    for item in args.set:
        ros += ['-p', item]
    meta = ['--meta', f'whatif.source_bag={Path(args.bag).resolve()}',
            '--meta', f'whatif.trigger={args.trigger}', '--meta', f'whatif.rate={args.rate}',
            '--meta', f'whatif.controller_args={" ".join(ros)}']
    for key in ('wdm.git_revision', 'wdm.experiment', 'wdm.test_model'):
        if key in source.custom_data:
            meta += ['--meta', f'whatif.source_{key[4:]}={source.custom_data[key]}']
    rec_args = ['-o', str(out), *RECORD_TOPICS, '--experiment', args.experiment or 'whatif', *meta]
    for path in args.params_file:
        rec_args += ['--params-file', str(path)]
    print(f'whatif: recording to {out}', file=sys.stderr, flush=True)
    exit_on_signals()
    logs = out.parent / f'{out.name}.logs'
    try:
        with Supervisor(logs) as sup:
            recorder = sup.start('record', 'wdm_bags', 'record', rec_args, ready=Announced(), timeout=60.0)
            controller = sup.start('controller', pkg, exe, ros, ready=Announced(), timeout=60.0)
            # The run starts only once the recorder's subscriptions have matched the controller's outputs
            # (the recorder's own announcement on /wdm/ready, not its log).
            sup.wait_ready(recorder, Announced({t: 1 for t in CONTROLLER_OUTPUTS}), timeout=30.0)
            sup.run('play', 'wdm_bags', 'play',
                    [str(args.bag), '--topics', args.encoder_topic, '--clock', '100', '--rate', str(args.rate),
                     '--wait-subscribers', '20', '--subscribers', '2', '--delay', '0.5']
                    + (['--skip-damaged'] if args.skip_damaged else []), timeout=None)
            time.sleep(1.0)     # the controller's steps on the last replayed samples
            rc_c = sup.stop(controller)    # first: it waits until the recorder acknowledged its last messages
            rc_r = sup.stop(recorder)
    except NodeFailed as exc:
        print(f'whatif: {exc}', file=sys.stderr)
        return 1
    if rc_r != 0:
        print(f'whatif: the recorder exited with code {rc_r} (log {logs / "record.log"})', file=sys.stderr)
        return 1
    print(f'whatif: done; new run in {out} (controller exit code {rc_c}).  Compare with:\n'
          f'  ros2 run wdm_bags compare {args.bag} {out}', file=sys.stderr)
    return 0


if __name__ == '__main__':
    sys.exit(main())
