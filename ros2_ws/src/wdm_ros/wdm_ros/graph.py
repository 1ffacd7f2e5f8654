"""The supervisor's view of the ROS graph: /wdm/ready announcements by pid, and node names.

A node of its own (``wdm_supervisor_<pid>``) in a private rclpy context on the graph's domain,
spun in a background thread.  It only subscribes (to /wdm/ready, TRANSIENT_LOCAL, so every
announcement made before it started arrives too); it publishes nothing, so it cannot take part
in, or stand in for anyone in, the lockstep handshake (wdm_ros.readiness).
"""

from __future__ import annotations

import json
import os
import threading
from typing import Dict, Optional, Set

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from std_msgs.msg import String

from wdm_ros.readiness import announcements_qos
from wdm_ros.topics import READY


class GraphWatcher:
    """Announcements on /wdm/ready (newest per pid and per node name) and the graph's node names."""

    def __init__(self, domain_id: int) -> None:
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(f'wdm_supervisor_{os.getpid()}', context=self.context,
                                      start_parameter_services=False)
        self._lock = threading.Lock()
        self._by_pid: Dict[int, Dict[str, int]] = {}
        self._by_name: Dict[str, Dict[str, int]] = {}
        self.node.create_subscription(String, READY, self._on_ready, announcements_qos())
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self._spin, name='wdm_graph_watcher', daemon=True)
        self.thread.start()

    def _spin(self) -> None:
        try:
            while self.context.ok():
                self.executor.spin_once(timeout_sec=0.1)
        except Exception:   # shutdown while spinning  # noqa: BLE001
            pass

    def _on_ready(self, msg: String) -> None:
        try:
            ann = json.loads(msg.data)
            matched = {str(k): int(v) for k, v in ann['matched'].items()}
            name, pid = str(ann['node']), int(ann.get('pid', -1))
        except (ValueError, KeyError, TypeError, AttributeError):
            return
        with self._lock:
            self._by_pid[pid] = matched
            self._by_name[name] = matched

    def announcement_of_pid(self, pid: int) -> Optional[Dict[str, int]]:
        """The newest announcement of the process ``pid`` ({topic: matched publishers}), or None."""
        with self._lock:
            ann = self._by_pid.get(pid)
            return None if ann is None else dict(ann)

    def announcement_of(self, node_name: str) -> Optional[Dict[str, int]]:
        """The newest announcement of the node ``node_name``, or None."""
        with self._lock:
            ann = self._by_name.get(node_name)
            return None if ann is None else dict(ann)

    def node_names(self) -> Set[str]:
        """Names of the nodes in the graph (this watcher's own included)."""
        return {name for name, _ns in self.node.get_node_names_and_namespaces()}

    def close(self) -> None:
        """End the watcher's node and context."""
        rclpy.try_shutdown(context=self.context)
        self.thread.join(timeout=2.0)
        try:
            self.node.destroy_node()
        except Exception:  # noqa: BLE001
            pass
