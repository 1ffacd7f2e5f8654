"""`ros2 run wdm_bags play BAG`: republish a bag's messages with their recorded timing.

Plays our bags and rosbag2's own (metadata versions 4..9).  Messages are published as the
recorded serialized bytes, in log-time order, at ``t_wall = t0 + (t_log - t_start) / rate``
(sleep, then a short busy-wait for the last ``--spin-us``).  A topic whose message type is not
installed is reported by type name and skipped; the rest is played (exit code 1 only when
nothing at all can be played).
"""

import argparse
import importlib
import signal
import sys
import time
from pathlib import Path
from typing import Dict, List, Optional, Tuple

from . import bagfile as bf
from .cliargs import split_ros_args


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='play', description=__doc__.split('\n')[0])
    p.add_argument('bag', help='bag directory (or .mcap file)')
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
                   help='seconds to wait after creating the publishers (discovery)')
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


def publisher_qos(offers: List[Dict]):
    """The QoS to offer on replay: the recorded one when all publishers agreed."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    reliability, durability = ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE
    if offers:
        rel = {o.get('reliability') for o in offers}
        dur = {o.get('durability') for o in offers}
        if rel == {'best_effort'}:
            reliability = ReliabilityPolicy.BEST_EFFORT
        if dur == {'transient_local'}:
            durability = DurabilityPolicy.TRANSIENT_LOCAL
    depth = 1000
    if durability == DurabilityPolicy.TRANSIENT_LOCAL:
        depth = max(1, max(int(o.get('depth') or 0) for o in offers))
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=reliability,
                      durability=durability)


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
        reader = bf.BagReader(Path(args.bag))
    except (ValueError, OSError, bf.McapError) as exc:
        print(f'play: {exc}', file=sys.stderr)
        return 2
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
    clock_pub = None
    if args.clock:
        from rclpy.qos import QoSProfile
        from rosgraph_msgs.msg import Clock
        clock_pub = node.create_publisher(Clock, '/clock', QoSProfile(depth=10))
    _wait_for_subscribers(pubs, args.wait_subscribers, stop, args.subscribers)
    time.sleep(max(0.0, args.delay))
    print(f'play: {reader.path}: {len(pubs)} topics at rate {args.rate}', file=sys.stderr,
          flush=True)
    log: List[Tuple[str, int, int]] = []
    count = 0
    try:
        while not stop['flag']:
            count += _play_once(reader, pubs, clock_pub, args, stop, log)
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


def _wait_for_subscribers(pubs, timeout: float, stop, needed: int = 1) -> None:
    deadline = time.monotonic() + timeout
    while timeout > 0 and not stop['flag'] and time.monotonic() < deadline:
        if all(p.get_subscription_count() >= needed for p in pubs.values()):
            return
        time.sleep(0.05)


def _play_once(reader, pubs, clock_pub, args, stop, log) -> int:
    from rosgraph_msgs.msg import Clock
    bag0 = reader.start_ns + int(args.start_offset * 1e9)
    spin = args.spin_us * 1e-6
    clock_period = 1.0 / args.clock if args.clock else 0.0
    wall0 = None
    next_clock = 0.0
    count = 0

    def publish_clock(bag_ns: int) -> None:
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(int(bag_ns), 1_000_000_000)
        clock_pub.publish(msg)

    for item in reader.messages(topics=list(pubs), start_ns=bag0):
        if wall0 is None:  # start the clock once the first message is at hand
            wall0 = time.monotonic()
            next_clock = wall0
        target = wall0 + (item.log_time - bag0) / 1e9 / args.rate
        while True:
            if stop['flag']:
                return count
            now = time.monotonic()
            if clock_pub is not None and now >= next_clock:
                publish_clock(bag0 + (now - wall0) * args.rate * 1e9)
                next_clock += clock_period
                continue
            remaining = target - now
            if remaining <= 0:
                break
            wake = min(target, next_clock) if clock_pub is not None else target
            gap = wake - now - spin
            if gap > 0:
                time.sleep(min(gap, 0.1))
        pubs[item.topic].publish(item.data)
        if args.timing_log:
            log.append((item.topic, item.log_time, time.monotonic_ns()))
        count += 1
    return count


if __name__ == '__main__':
    sys.exit(main())
