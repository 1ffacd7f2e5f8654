"""`ros2 run wdm_bags record [-o DIR] [TOPICS... | --all | --regex RE]`: record to an MCAP bag.

Raw (serialized) subscriptions: the bytes are stored exactly as received.  Log time = the
receive time the middleware reports (system clock, ns); header stamps are untouched.
The subscription QoS adapts to the publishers like rosbag2's (reliable when every publisher
is reliable, transient-local when every one is), depth 10000.  Each topic's channel is
created once its publishers are known, with their offered QoS (recorder.Recorder).  SIGINT/SIGTERM close the bag
(summary + metadata.yaml).  A write error (unwritable path, full disk) stops the recording
with a message; what was flushed stays in the file for `recover`.
"""

import argparse
import re
import signal
import sys
import time
from pathlib import Path
from typing import List, Optional

from . import bagfile as bf
from .cliargs import split_ros_args
from .recorder import RIG_TOPICS, Recorder
from .runinfo import parse_meta, repo_root, run_config


def default_bag_dir(name: Optional[str]) -> Path:
    """bags/<name or UTC timestamp>/ under the repository root ($WDM_BAGS_DIR overrides)."""
    import os
    base = Path(os.environ.get('WDM_BAGS_DIR') or repo_root() / 'bags')
    return base / (name or time.strftime('%Y%m%d-%H%M%S', time.gmtime()))


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='record', description=__doc__.split('\n')[0])
    p.add_argument('topics', nargs='*', help='topics to record (default: the rig topics)')
    p.add_argument('-o', '--output', help='bag directory (default bags/<name or timestamp>)')
    p.add_argument('--name', help='bag name under bags/ (ignored with -o)')
    p.add_argument('-a', '--all', action='store_true', help='record every topic')
    p.add_argument('-e', '--regex', help='record topics matching this regular expression')
    p.add_argument('-x', '--exclude', help='do not record topics matching this expression')
    p.add_argument('--include-hidden', action='store_true', help='also hidden topics (/_x)')
    p.add_argument('--experiment', default='', help='experiment name (stored in the bag)')
    p.add_argument('--test-model', default='', help='test model name (stored in the bag)')
    p.add_argument('--params-file', action='append', default=[],
                   help='parameter file in use (stored as an attachment); repeatable')
    p.add_argument('--attach', action='append', default=[],
                   help='any file to store as an attachment; repeatable')
    p.add_argument('--meta', action='append', default=[], metavar='KEY=VALUE',
                   help='extra key=value stored in custom_data; repeatable')
    p.add_argument('--flush-period', type=float, default=0.5,
                   help='seconds between chunk flushes + fsync (bounds loss on SIGKILL)')
    p.add_argument('--no-fsync', action='store_true', help='flush without fsync')
    p.add_argument('--compression', choices=['zstd', 'lz4', 'none'], default='zstd',
                   help='MCAP chunk compression')
    p.add_argument('--max-duration', type=float, default=0.0,
                   help='stop after this many seconds (0 = until SIGINT/SIGTERM)')
    p.add_argument('--discovery-period', type=float, default=0.1,
                   help='seconds between topic discovery polls')
    return p


def make_selector(args):
    include = re.compile(args.regex) if args.regex else None
    exclude = re.compile(args.exclude) if args.exclude else None
    explicit = set(args.topics) if args.topics else None
    if not (args.all or include or explicit):
        explicit = set(RIG_TOPICS)

    def select(topic: str) -> bool:
        if exclude and exclude.search(topic):
            return False
        if explicit is not None and topic in explicit:
            return True
        hidden = any(part.startswith('_') for part in topic.split('/'))
        if hidden and not args.include_hidden:
            return False
        if args.all:
            return True
        return bool(include and include.search(topic))
    return select


def main(argv: Optional[List[str]] = None) -> int:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    argv = sys.argv if argv is None else argv
    ours, ros_argv = split_ros_args(argv)
    args = build_parser().parse_args(ours)
    try:
        custom, attachments = run_config(parse_meta(args.meta), args.params_file, args.attach,
                                         args.experiment, args.test_model)
    except (ValueError, OSError) as exc:
        print(f'record: {exc}', file=sys.stderr)
        return 2
    bag_dir = Path(args.output) if args.output else default_bag_dir(args.name)
    writer = bf.BagWriter(bag_dir, custom_data=custom, attachments=attachments,
                          flush_period_s=args.flush_period, fsync=not args.no_fsync,
                          compression=args.compression)
    try:
        writer.open()
    except bf.BagWriteError as exc:
        print(f'record: cannot create the bag: {exc}\n  Fix: choose a writable directory '
              f'with -o DIR (or set WDM_BAGS_DIR), or a new name.', file=sys.stderr)
        return 1

    stop = {'flag': False}

    def on_signal(signum, _frame):
        stop['flag'] = True
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)

    rclpy.init(args=ros_argv, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('wdm_bag_recorder', enable_rosout=False,
                             start_parameter_services=False)
    rec = Recorder(node, writer, make_selector(args))
    rec.presubscribe()
    from wdm_ros.readiness import Announcer  # the lockstep start-up handshake (wdm_ros.readiness)
    announcer = Announcer(node, lambda: rec.subs)  # noqa: F841 (its timer runs in spin_once)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    print(f'record: writing {bag_dir}', file=sys.stderr, flush=True)
    started = time.monotonic()
    next_discovery = 0.0
    next_flush = started + args.flush_period
    try:
        while not stop['flag'] and not rec.error:
            now = time.monotonic()
            if now >= next_discovery:
                rec.discover()
                rec.report_matches()
                next_discovery = now + args.discovery_period
            if now >= next_flush:
                try:
                    writer.flush()
                except bf.BagWriteError as exc:
                    rec.error = str(exc)
                next_flush = now + args.flush_period
            if args.max_duration and now - started >= args.max_duration:
                break
            executor.spin_once(timeout_sec=0.05)
        # Take what is still queued in the middleware before closing.
        deadline = time.monotonic() + 0.3
        while not rec.error and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.02)
        if not rec.error:
            rec.close_pending()
    finally:
        for sub in rec.subs:
            node.destroy_subscription(sub)
        node.destroy_node()
        rclpy.try_shutdown()
    return _finish(writer, rec, bag_dir)


def _finish(writer: bf.BagWriter, rec: Recorder, bag_dir: Path) -> int:
    if not rec.error:
        try:
            writer.close()
        except bf.BagWriteError as exc:
            rec.error = str(exc)
    if rec.error:
        writer.abandon()
        print(f'record: ERROR while writing the bag: {rec.error}\n'
              f'  Recording stopped.  {writer.flushed_count} of {writer.message_count} '
              f'messages were flushed to {writer.mcap_path} and stay readable.\n'
              f'  Fix the cause (free disk space / file size limit / permissions), then run\n'
              f'    ros2 run wdm_bags recover {bag_dir}', file=sys.stderr, flush=True)
        return 1
    counts = ', '.join(f'{t.name}: {t.message_count}' for t in writer.topics.values())
    print(f'record: closed {bag_dir} ({writer.message_count} messages; {counts or "no topics"})',
          file=sys.stderr, flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
