"""A load generator for tests and benchmarks: publishes the rig's topics at set rates.

`python -m wdm_bags.rig_publisher --duration 10 --encoder-hz 1000 --rate-hz 61.03`
Every message carries its sequence number (EncoderReading.counts, the header stamps'
nanoseconds field of the others is the publish time); at the end it prints one JSON line
{"published": {topic: count}} on stdout.  It waits until every topic has a subscriber
(``--wait-subscribers``), so nothing is published into the void.
"""

import argparse
import json
import sys
import time
from typing import List, Optional


def main(argv: Optional[List[str]] = None) -> int:
    import rclpy

    from wdm_msgs.msg import ControllerState, EncoderReading, ParameterEstimates, WingAngle, WingCommand
    from wdm_ros.topics import estimates_qos, rig_qos

    p = argparse.ArgumentParser(prog='rig_publisher')
    p.add_argument('--duration', type=float, default=5.0, help='seconds of publishing')
    p.add_argument('--encoder-hz', type=float, default=61.03)
    p.add_argument('--rate-hz', type=float, default=61.03, help='rate of the other topics')
    p.add_argument('--wait-subscribers', type=float, default=20.0,
                   help='seconds to wait for a subscriber on every topic')
    p.add_argument('--depth', type=int, default=0,
                   help='KEEP_LAST depth of the rig publishers (0 = the rig QoS of wdm_ros.topics)')
    p.add_argument('--topics', default='encoder,wing_cmd,wing_angle,estimates,controller_state')
    args = p.parse_args(sys.argv[1:] if argv is None else argv)

    rclpy.init()
    node = rclpy.create_node('wdm_rig_publisher')
    rig, latched = rig_qos(), estimates_qos()
    if args.depth > 0:
        rig.depth = latched.depth = args.depth
    table = {
        'encoder': ('/wdm/encoder', EncoderReading, rig, args.encoder_hz),
        'wing_cmd': ('/wdm/wing_cmd', WingCommand, rig, args.rate_hz),
        'wing_angle': ('/wdm/wing_angle', WingAngle, rig, args.rate_hz),
        'estimates': ('/wdm/estimates', ParameterEstimates, latched, args.rate_hz),
        'controller_state': ('/wdm/controller_state', ControllerState, rig, args.rate_hz),
    }
    chosen = [table[k] for k in args.topics.split(',') if k]
    pubs = [(topic, node.create_publisher(cls, topic, qos), cls, 1.0 / hz)
            for topic, cls, qos, hz in chosen]
    deadline = time.monotonic() + args.wait_subscribers
    while time.monotonic() < deadline:
        if all(pub.get_subscription_count() > 0 for _, pub, _, _ in pubs):
            break
        time.sleep(0.05)
    else:
        print(json.dumps({'error': 'no subscriber'}), flush=True)
    time.sleep(0.5)  # let the reliable readers finish matching

    counts = {topic: 0 for topic, _, _, _ in pubs}
    start = time.monotonic()
    next_due = [start for _ in pubs]
    end = start + args.duration
    while True:
        now = time.monotonic()
        if now >= end:
            break
        for i, (topic, pub, cls, period) in enumerate(pubs):
            while next_due[i] <= now and next_due[i] < end:
                msg = cls()
                t_ns = time.time_ns()
                msg.header.stamp.sec = t_ns // 1_000_000_000
                msg.header.stamp.nanosec = t_ns % 1_000_000_000
                msg.header.frame_id = str(counts[topic])
                if cls is EncoderReading:
                    msg.counts = counts[topic]
                    msg.counts_per_rev = 2048
                pub.publish(msg)
                counts[topic] += 1
                next_due[i] += period
        sleep = min(next_due) - time.monotonic()
        if sleep > 0:
            time.sleep(sleep)
    time.sleep(1.0)  # let retransmissions finish before the publishers go away
    print(json.dumps({'published': counts, 'duration_s': time.monotonic() - start}), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
