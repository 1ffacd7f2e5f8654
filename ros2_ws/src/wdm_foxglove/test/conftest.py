"""Fixtures of the wdm_foxglove tests: real node processes under the ``nodes`` supervisor
(ros2_ws/src/conftest.py), the bridge's URL from the kernel, an rclpy context on the same domain.

The bridge is ready when its process has a listening TCP socket (``Listening``: read from
/proc/<pid>/fd and /proc/<pid>/net/tcp{,6}, not from its log), so ``port:=0`` (any free port)
is tested as users run it and no port has to be reserved by the test beforehand.
"""

import os
import socket
import sys
from pathlib import Path
from typing import List, Tuple

import pytest

from wdm_ros.supervisor import Readiness

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))   # ws_client.py, the independent Foxglove-protocol client


def _address(hex_addr: str) -> str:
    """An address of /proc/net/tcp{,6} (32-bit words in host byte order, little-endian here) as text."""
    raw = bytes.fromhex(hex_addr)
    raw = b''.join(raw[i:i + 4][::-1] for i in range(0, len(raw), 4))
    return socket.inet_ntop(socket.AF_INET if len(raw) == 4 else socket.AF_INET6, raw)


def listening_tcp(pid: int) -> List[Tuple[str, int]]:
    """(address, port) of every TCP socket in LISTEN state that the process ``pid`` holds open."""
    inodes = set()
    try:
        fds = os.listdir(f'/proc/{pid}/fd')
    except OSError:
        return []
    for fd in fds:
        try:
            link = os.readlink(f'/proc/{pid}/fd/{fd}')
        except OSError:        # closed meanwhile
            continue
        if link.startswith('socket:['):
            inodes.add(link[len('socket:['):-1])
    found = []
    for table in ('tcp', 'tcp6'):
        try:
            rows = Path(f'/proc/{pid}/net/{table}').read_text().splitlines()[1:]
        except OSError:
            continue
        for row in rows:
            fields = row.split()
            local, state, inode = fields[1], fields[3], fields[9]
            if state == '0A' and inode in inodes:          # 0A = TCP_LISTEN
                host, port = local.split(':')
                found.append((_address(host), int(port, 16)))
    return found


class Listening(Readiness):
    """The process listens on exactly one TCP socket; ``address`` = (host, port) once it does."""

    def __init__(self) -> None:
        self.address = None

    def check(self, sup, proc) -> str:
        found = listening_tcp(proc.pid)
        if len(found) > 1:
            raise AssertionError(f'{proc.name} listens on {found}: which one is the WebSocket server?')
        if not found:
            return 'no listening TCP socket yet'
        self.address = found[0]
        return ''


@pytest.fixture
def start_bridge(nodes):
    """start_bridge(name='bridge', *params) -> (Proc, ws URL): foxglove_bridge on any free port
    (``port:=0``), returned once it listens; ``params`` are extra ``-p`` overrides."""
    def start(name='bridge', *params):
        args = ['--ros-args', '-p', 'port:=0', '-p', 'discovery_period_s:=0.2']
        for p in params:
            args += ['-p', p]
        ready = Listening()
        proc = nodes.start(name, 'wdm_foxglove', 'foxglove_bridge', args, ready=ready, timeout=30)
        host, port = ready.address
        return proc, f'ws://{f"[{host}]" if ":" in host else host}:{port}'
    return start


@pytest.fixture
def rclpy_context(nodes):
    """An rclpy context on the supervisor's domain for the test's own node."""
    rclpy = pytest.importorskip('rclpy')
    from rclpy.context import Context
    ctx = Context()
    rclpy.init(context=ctx, domain_id=nodes.domain_id)
    yield ctx
    rclpy.try_shutdown(context=ctx)
