"""`ros2 run wdm_bags whatif BAG --params-file P [-o OUT]`: the controller on a recorded run.

Replays only /wdm/encoder (and /clock) of BAG into a fresh adaptive_controller started with
the given parameter file(s) (other gains, adaptation settings ...), and records the new run
(encoder, command, controller state, estimates) into a new bag, with the source bag and the
parameter files embedded.  By default the controller runs with trigger=sample and
use_sim_time=true, so every control step happens at a recorded sample's stamp, whatever the
replay speed.  Caveat: this is an open-loop replay -- the recorded angle does not respond to
the new commands; it shows what the controller would command and estimate on that motion.
"""

import argparse
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import List, Optional

from . import runpath
from .bagfile import BagReader

CONTROLLER_OUTPUTS = ['/wdm/wing_cmd', '/wdm/controller_state', '/wdm/estimates']
RECORD_TOPICS = ['/wdm/encoder', '/wdm/wing_cmd', '/wdm/controller_state', '/wdm/estimates',
                 '/wdm/estimates_array', '/clock']


def _executable(pkg: str, exe: str) -> Path:
    """<prefix>/lib/<pkg>/<exe> from AMENT_PREFIX_PATH (where `ros2 run` looks)."""
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        path = Path(prefix) / 'lib' / pkg / exe
        if prefix and path.is_file():
            return path
    raise FileNotFoundError(f'no executable {exe!r} of package {pkg!r} in AMENT_PREFIX_PATH '
                            f'(build it: colcon build --packages-select {pkg})')


class MatchWatcher:
    """Forwards the recorder's stderr and notes its 'record: matched TOPIC (N ...' lines."""

    def __init__(self, proc: subprocess.Popen) -> None:
        self.matched = set()
        self.cond = threading.Condition()
        self.thread = threading.Thread(target=self._read, args=(proc,), daemon=True)
        self.thread.start()

    def _read(self, proc: subprocess.Popen) -> None:
        for line in proc.stderr:
            sys.stderr.write(line)
            m = re.match(r'record: matched (\S+) \((\d+) publishers\)', line)
            if m and int(m.group(2)) > 0:
                with self.cond:
                    self.matched.add(m.group(1))
                    self.cond.notify_all()

    def wait(self, topics: List[str], timeout: float) -> bool:
        with self.cond:
            return self.cond.wait_for(lambda: set(topics) <= self.matched, timeout=timeout)


def _stop(proc: subprocess.Popen, name: str, timeout: float = 15.0) -> int:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            print(f'whatif: {name} did not stop on SIGINT; killing it', file=sys.stderr)
            proc.kill()
            proc.wait()
    return proc.returncode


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
    try:
        pkg, exe = args.controller.split('/')
        controller_exe = _executable(pkg, exe)
        record_exe = _executable('wdm_bags', 'record')
        play_exe = _executable('wdm_bags', 'play')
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
    rec_cmd = [str(record_exe), '-o', str(out), *RECORD_TOPICS,
               '--experiment', args.experiment or 'whatif', *meta]
    for path in args.params_file:
        rec_cmd += ['--params-file', str(path)]
    print(f'whatif: recording to {out}', file=sys.stderr, flush=True)
    recorder = subprocess.Popen(rec_cmd, stderr=subprocess.PIPE, text=True)
    watcher = MatchWatcher(recorder)
    controller = None
    try:
        controller = subprocess.Popen([str(controller_exe), *ros])
        # The run starts only once the recorder has matched the controller's outputs.
        if not watcher.wait(CONTROLLER_OUTPUTS, timeout=30.0):
            print(f'whatif: the recorder did not see the controller\'s topics '
                  f'{CONTROLLER_OUTPUTS} within 30 s', file=sys.stderr)
            return 1
        if controller.poll() is not None:
            print(f'whatif: the controller exited with code {controller.returncode} '
                  f'(see its message above)', file=sys.stderr)
            return 1
        play = subprocess.run([str(play_exe), str(args.bag), '--topics', args.encoder_topic,
                               '--clock', '100', '--rate', str(args.rate),
                               '--wait-subscribers', '20', '--subscribers', '2',
                               '--delay', '0.5']
                              + (['--skip-damaged'] if args.skip_damaged else []))
        time.sleep(1.0)
        if play.returncode != 0:
            print('whatif: the replay failed', file=sys.stderr)
            return 1
    finally:
        rc_c = _stop(controller, 'controller') if controller is not None else 0
        rc_r = _stop(recorder, 'recorder')
    if rc_r != 0:
        print(f'whatif: the recorder exited with code {rc_r}', file=sys.stderr)
        return 1
    print(f'whatif: done; new run in {out} (controller exit code {rc_c}).  Compare with:\n'
          f'  ros2 run wdm_bags compare {args.bag} {out}', file=sys.stderr)
    return 0


if __name__ == '__main__':
    sys.exit(main())
