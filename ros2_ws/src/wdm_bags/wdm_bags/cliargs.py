"""Split a command line into our own arguments and the ROS ones (``--ros-args ... [--]``).

rclpy's ``remove_ros_args`` also removes every ``a:=b`` word (the deprecated remap syntax),
which would eat ``play --remap OLD:=NEW``; this keeps such words for argparse.
"""

from typing import List, Tuple


def split_ros_args(argv: List[str]) -> Tuple[List[str], List[str]]:
    """(our arguments without argv[0], argv for rclpy.init: [argv[0], '--ros-args', ...])."""
    ours, ros = [], []
    inside = False
    for word in argv[1:]:
        if word == '--ros-args':
            inside = True
            ros.append(word)
        elif inside and word == '--':
            inside = False
        elif inside:
            ros.append(word)
        else:
            ours.append(word)
    return ours, argv[:1] + ros
