"""`ros2 run wdm_bags play BAG`: republish a bag's messages with their recorded timing.

Plays our bags and rosbag2's own (metadata versions 4..9). Messages are published as the recorded
serialized bytes, in log-time order, at ``t_wall = t0 + (t_log - t_start) / rate`` (sleep, then a short
busy-wait for the last ``--spin-us``). A topic whose message type is not installed is reported by type
name and skipped; the rest is played (exit code 1 only when nothing at all can be played). A topic
recorded with an older definition of its type (type hash differs from the installed one, e.g.
ParameterEstimates before basis_names) is decoded and re-serialized as the installed type
(wdm_bags/upgrade.py), so subscribers get messages they can read. Subscribers already running when play
starts get the bag from its first message: before it, the player waits (at most ``--match-timeout`` s, 5
by default) until its publishers have matched every compatible subscription discovered in the graph, no
new one has appeared for ``--discovery`` s (1.5) and the last match is ``--delay`` s (0.5) old (for the
subscriber's side of the match). A damaged bag is refused (exit 2, naming file, offset and time range of
the damage) unless ``--skip-damaged``.
"""

import argparse
import importlib
import signal
import sys
import time
from typing import Dict, List, Optional, Tuple

from . import bagfile as bf
from . import runpath
from .cliargs import split_ros_args
from .player import ReadyListener, play_once, publisher_qos, wait_for_discovered, wait_for_subscribers


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='play', description=__doc__.split('\n')[0])
    p.add_argument('bag', help='run directory (bags/<run>/), bag directory or .mcap file')
    p.add_argument('-r', '--rate', type=float, default=1.0, help='rate factor (2 = twice as fast)')
    p.add_argument('--start-offset', type=float, default=0.0,
                   help='start this many seconds into the bag')
    p.add_argument('-l', '--loop', action='store_true', help='play again and again')
    p.add_argument('--topics', nargs='+', help='play only these topics')
    p.add_argument('--exclude-topics', nargs='+', default=[], help='do not play these topics')
    p.add_argument('-m', '--remap', nargs='+', default=[], metavar='OLD:=NEW',
                   help='publish topic OLD as NEW')
    p.add_argument('--clock', nargs='?', type=float, const=100.0, default=0.0, metavar='HZ',
                   help='publish /clock (rosgraph_msgs/Clock) at HZ (default 100) with the '
                        'bag time; a recorded /clock is then not replayed')
    p.add_argument('-d', '--delay', type=float, default=0.5,
                   help='seconds between the last match and the first message')
    p.add_argument('--discovery', type=float, default=1.5,
                   help='with --match-timeout: go once no new subscriber has shown up for '
                        'this many seconds (the running ones are being discovered)')
    p.add_argument('--match-timeout', type=float, default=5.0,
                   help='wait at most this long for the subscribers already in the graph '
                        'to match (0 = do not wait)')
    p.add_argument('--skip-damaged', action='store_true',
                   help='play the intact chunks of a damaged bag instead of refusing it')
    p.add_argument('--wait-subscribers', type=float, default=0.0,
                   help='wait up to this many seconds for a subscriber on every topic')
    p.add_argument('--subscribers', type=int, default=1,
                   help='with --wait-subscribers: how many subscribers each topic needs')
    p.add_argument('--spin-us', type=float, default=300.0,
                   help='busy-wait this long before each message for timing accuracy')
    p.add_argument('--timing-log', help='write topic,log_time_ns,wall_ns per message (CSV)')
    p.add_argument('--info', action='store_true', help='print the bag summary and exit')
    return p


def parse_remaps(items: List[str]) -> Dict[str, str]:
    """{'old': 'new'} from 'old:=new' strings (raises ValueError on a bad item)."""
    out = {}
    for item in items:
        old, sep, new = item.partition(':=')
        if not sep or not old or not new:
            raise ValueError(f'--remap {item!r}: expected OLD:=NEW')
        out[old] = new
    return out


def import_type(msgtype: str):
    """The Python message class of 'pkg/msg/Type' (ImportError/AttributeError if missing)."""
    pkg, ns, name = bf.normalize_type(msgtype).split('/')
    return getattr(importlib.import_module(f'{pkg}.{ns}'), name)


def print_info(reader: bf.BagReader) -> None:
    dur = (reader.end_ns - reader.start_ns) / 1e9
    print(f'bag: {reader.path}\nversion: {reader.metadata.get("version", "-")}  '
          f'messages: {reader.message_count}  duration: {dur:.3f} s')
    for t in sorted(reader.topics.values(), key=lambda x: x.name):
        print(f'  {t.name}  [{t.msgtype}]  {t.message_count} msgs  hash={t.type_hash or "-"}')
    for key, value in sorted(reader.custom_data.items()):
        print(f'  custom_data {key}: {value}')
    for name, data in reader.attachments:
        print(f'  attachment {name} ({len(data)} bytes)')


def select_topics(reader: bf.BagReader, args, remaps: Dict[str, str]
                  ) -> Tuple[Dict[str, Tuple[str, object]], Dict[str, List[str]]]:
    """({topic: (published name, class)}, {missing type: [topics]})."""
    wanted = set(args.topics) if args.topics else set(reader.topics)
    unknown = wanted - set(reader.topics)
    if unknown:
        print(f'play: not in the bag, ignored: {", ".join(sorted(unknown))}', file=sys.stderr)
    chosen, missing = {}, {}
    for name in sorted(wanted & set(reader.topics)):
        if name in args.exclude_topics or (args.clock and name == '/clock'):
            continue
        info = reader.topics[name]
        try:
            cls = import_type(info.msgtype)
        except (ImportError, AttributeError, ValueError):
            missing.setdefault(info.msgtype, []).append(name)
            continue
        chosen[name] = (remaps.get(name, name), cls)
    return chosen, missing


def main(argv: Optional[List[str]] = None) -> int:
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    argv = sys.argv if argv is None else argv
    ours, ros_argv = split_ros_args(argv)
    args = build_parser().parse_args(ours)
    try:
        remaps = parse_remaps(args.remap)
        reader = bf.BagReader(runpath.resolve(args.bag).bag, skip_damaged=args.skip_damaged)
    except (ValueError, OSError, bf.McapError) as exc:
        print(f'play: {str(exc) or exc.__class__.__name__}', file=sys.stderr)
        return 2
    if reader.damage:
        from .integrity import summary_of
        print(f'play: {args.bag} is damaged; --skip-damaged: playing only the intact data '
              f'({reader.message_count} messages):\n{summary_of(reader.damage)}',
              file=sys.stderr, flush=True)
    if args.info:
        print_info(reader)
        return 0
    if args.rate <= 0:
        print('play: --rate must be > 0', file=sys.stderr)
        return 2
    chosen, missing = select_topics(reader, args, remaps)
    for msgtype, topics in sorted(missing.items()):
        print(f'play: message type {msgtype} is not installed; skipping {", ".join(topics)}',
              file=sys.stderr, flush=True)
    if not chosen:
        print('play: nothing to play (no topic with an installed type selected)',
              file=sys.stderr)
        return 1

    stop = {'flag': False}
    signal.signal(signal.SIGINT, lambda *_: stop.update(flag=True))
    signal.signal(signal.SIGTERM, lambda *_: stop.update(flag=True))
    rclpy.init(args=ros_argv, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('wdm_bag_player', enable_rosout=False,
                             start_parameter_services=False)
    pubs = {name: node.create_publisher(cls, out, publisher_qos(reader.topics[name].qos))
            for name, (out, cls) in chosen.items()}
    from .upgrade import upgrader
    upgrades = {name: up for name, (_, cls) in chosen.items()
                if (up := upgrader(reader.topics[name], cls)) is not None}
    for name in sorted(upgrades):
        print(f'play: {name} was recorded with an older {reader.topics[name].msgtype}; converting it to the '
              'installed definition', file=sys.stderr, flush=True)
    clock_pub = None
    if args.clock:
        from rclpy.qos import QoSProfile
        from rosgraph_msgs.msg import Clock
        clock_pub = node.create_publisher(Clock, '/clock', QoSProfile(depth=10))
    if args.match_timeout > 0:
        print(f'play: waiting at most {args.match_timeout:.1f} s for the subscribers in the '
              f'graph to match (until no new one for {args.discovery:.1f} s, and '
              f'{max(0.0, args.delay):.1f} s after the last match)', file=sys.stderr,
              flush=True)
        t_wait = time.monotonic()
        ready = ReadyListener(node)
        seen, pending = wait_for_discovered(node, pubs, args.match_timeout, stop,
                                            args.discovery, max(0.0, args.delay),
                                            announced=ready.table, spin=ready.spin)
        print(f'play: {seen} subscriber(s) matched; waited {time.monotonic() - t_wait:.2f} s'
              + (f'; still unmatched on {", ".join(pending)}' if pending else ''),
              file=sys.stderr, flush=True)
    else:
        time.sleep(max(0.0, args.delay))
    wait_for_subscribers(pubs, args.wait_subscribers, stop, args.subscribers)
    print(f'play: {reader.path}: {len(pubs)} topics at rate {args.rate}', file=sys.stderr,
          flush=True)
    log: List[Tuple[str, int, int]] = []
    count = 0
    try:
        while not stop['flag']:
            count += play_once(reader, pubs, clock_pub, args, stop, log, upgrades)
            if not args.loop:
                break
        # Reliable readers must have every message before the publishers go away.
        from rclpy.duration import Duration
        for pub in pubs.values():
            pub.wait_for_all_acked(Duration(seconds=2.0))
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    if args.timing_log:
        with open(args.timing_log, 'w') as handle:
            handle.write('topic,log_time_ns,wall_ns\n')
            for topic, t_log, t_wall in log:
                handle.write(f'{topic},{t_log},{t_wall}\n')
    print(f'play: published {count} messages', file=sys.stderr, flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
