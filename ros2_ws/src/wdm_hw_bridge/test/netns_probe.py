"""Probe for test_hw_two_hosts.py, run on the bridge's side of the link (``ip netns exec``).

``python netns_probe.py OUT``: writes one JSON line per /wdm/wing_cmd and /wdm/controller_state
message it receives (stamp ns, receipt time ns on the host clock, phi / xi / sample_age s) to OUT,
flushed per line, until SIGINT.  ``python netns_probe.py --talk`` / ``--listen OUT`` publish or
receive std_msgs/String on /wdm_netns_probe (the discovery checks).
"""

import json
import math
import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException
from std_msgs.msg import String

from wdm_msgs.msg import ControllerState, WingCommand
from wdm_ros import topics
from wdm_ros.time import stamp_to_ns


def main(argv):
    rclpy.init()
    node = rclpy.create_node('netns_probe')
    out = None
    if argv[1] == '--talk':
        pub = node.create_publisher(String, '/wdm_netns_probe', 10)
        node.create_timer(0.05, lambda: pub.publish(String(data='hello across the link')))
    else:
        out = open(argv[-1], 'w')

        def write(kind, msg, **values):
            values = {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in values.items()}
            out.write(json.dumps(dict(kind=kind, rx=time.time_ns(), **values)) + '\n')
            out.flush()

        if argv[1] == '--listen':
            node.create_subscription(String, '/wdm_netns_probe', lambda m: write('hello', m, data=m.data), 10)
        else:
            node.create_subscription(WingCommand, topics.WING_CMD, lambda m: write(
                'cmd', m, stamp=stamp_to_ns(m.header.stamp), phi=m.phi, xi=m.xi), topics.rig_qos())
            node.create_subscription(ControllerState, topics.CONTROLLER_STATE, lambda m: write(
                'state', m, stamp=stamp_to_ns(m.header.stamp), xi=m.xi, sample_age=m.sample_age), topics.rig_qos())
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if out is not None:
            out.close()
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()


if __name__ == '__main__':
    main(sys.argv)
