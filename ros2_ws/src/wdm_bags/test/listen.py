"""A subscriber process for the player tests: `listen.py TOPIC pkg/msg/Type COUNT TIMEOUT_S OUT`.

Subscribes (reliable, volatile, depth 1000) and announces its side of the match on /wdm/ready
(wdm_ros.readiness, as the project's nodes do, so the player waits for it exactly, and the test's
supervisor knows it is ready: wdm_ros.supervisor.Announced), then writes one line per message to
the file OUT: the message's serialized bytes in hex (raw subscription), and exits after COUNT
messages or TIMEOUT_S seconds.
"""

import importlib
import sys
import time

import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy


def main() -> int:
    topic, msgtype, count, timeout = sys.argv[1], sys.argv[2], int(sys.argv[3]), float(sys.argv[4])
    out = open(sys.argv[5], 'w')
    pkg, ns, name = msgtype.split('/')
    cls = getattr(importlib.import_module(f'{pkg}.{ns}'), name)
    rclpy.init()
    from wdm_ros.readiness import Announcer
    node = rclpy.create_node('bags_test_listen_' + ''.join(c if c.isalnum() else '_' for c in topic),
                             enable_rosout=False)
    got = []
    sub = node.create_subscription(cls, topic, lambda data: got.append(bytes(data)),
                                   QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE),
                                   raw=True)
    Announcer(node, lambda: (sub,))
    end = time.monotonic() + timeout
    shown = 0
    from rclpy.executors import ExternalShutdownException
    try:
        while len(got) < count and time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
            for data in got[shown:]:
                print(data.hex(), file=out, flush=True)
            shown = len(got)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    out.close()
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
