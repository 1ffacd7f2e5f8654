"""The Foxglove bridge's cost (issue 12): its CPU at 61 Hz with every topic forwarded, and the added
latency from the controller's publish to a WebSocket client's receipt.

    scripts/bench.sh --foxglove [--duration S] [--no-doc] [--doc-from RESULTS.json]

Starts plant_sim (real time), adaptive_controller (timer) and foxglove_bridge, connects the
independent protocol client of ros2_ws/src/wdm_foxglove/test/ws_client.py, subscribes to every
channel, and measures for --duration s: the bridge's CPU (utime + stime from /proc, % of one core;
also over an equal window with no client connected), the latency receipt - publish of every
/wdm/controller_state message (publish = the DDS source timestamp the bridge forwards as the log
time; receipt = time.time_ns() in the client; one host clock), and the same for a plain rclpy
subscriber in a thread of the client process (one DDS hop, the anchor).  Writes
bench/results/foxglove_<UTC>.json and the "Foxglove bridge" section of docs/benchmarks.md.
"""
from __future__ import annotations

import argparse
import asyncio
import datetime as _dt
import json
import os
import re
import struct
import sys
import time
from pathlib import Path

from common import (
    CTL_CFG,
    EXP_CFG,
    EXPERIMENT,
    PLANT_CFG,
    ROOT,
    WS,
    cpu_seconds,
    exe,
    log,
    machine,
    pcts,
    start,
    stop,
    write_json,
)

sys.path.insert(0, str(WS / 'src' / 'wdm_foxglove' / 'test'))
from ws_client import FoxgloveClient  # noqa: E402

DOC = ROOT / 'docs' / 'benchmarks.md'
BEGIN, END = '<!-- BEGIN foxglove -->', '<!-- END foxglove -->'


def _stamp(cdr: bytes):
    """header.stamp (sec, nanosec) of a CDR message that starts with a std_msgs/Header."""
    return struct.unpack_from('<iI', cdr, 4)


def _url(log_path: Path, proc, timeout_s: float = 60.0) -> str:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        m = re.search(r'listening on (ws://[0-9.]+:\d+)', log_path.read_text())
        if m:
            return m.group(1)
        if proc.poll() is not None:
            raise RuntimeError('foxglove_bridge exited: ' + log_path.read_text())
        time.sleep(0.1)
    raise RuntimeError('foxglove_bridge did not start')


class DirectHop:
    """A raw rclpy subscriber on /wdm/controller_state: receipt - source timestamp (one DDS hop)."""

    def __init__(self):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        from wdm_msgs.msg import ControllerState
        from wdm_ros import topics
        rclpy.init()
        self.node = rclpy.create_node('foxglove_bench_direct')
        self.lat_ms, self.on = [], False
        self.recv_ns = {}   # header stamp (sec, nanosec) -> receipt time, ns
        self.node.create_subscription(ControllerState, topics.CONTROLLER_STATE, self.cb,
                                      topics.rig_qos(), raw=True)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        import threading
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()

    def cb(self, data, info):
        now = time.time_ns()
        if self.on and info and info.get('source_timestamp'):
            self.lat_ms.append((now - info['source_timestamp']) * 1e-6)
            self.recv_ns[_stamp(data)] = now


async def _measure(url: str, bridge_pid: int, duration_s: float, direct: DirectHop) -> dict:
    out = {}
    # the bridge idle (graph subscriptions, no client): the anchor of its CPU
    c0, t0 = cpu_seconds(bridge_pid), time.monotonic()
    end = t0 + duration_s
    while time.monotonic() < end:
        await asyncio.sleep(0.1)
    out['cpu_idle_pct'] = 100.0 * (cpu_seconds(bridge_pid) - c0) / (time.monotonic() - t0)
    client = await FoxgloveClient.connect(url)
    try:
        await client.pump(3.0)
        topics = sorted(client.channels)
        await client.subscribe_flowing(topics)
        await client.pump(2.0)
        for t in topics:
            client.received[t] = []
        direct.on = True
        c0, t0 = cpu_seconds(bridge_pid), time.monotonic()
        await client.pump(duration_s)
        wall = time.monotonic() - t0
        out['cpu_pct'] = 100.0 * (cpu_seconds(bridge_pid) - c0) / wall
        direct.on = False
        out['topics'] = {t: {'messages': len(client.received[t]),
                             'rate_hz': len(client.received[t]) / wall} for t in topics}
        frames = client.received.get('/wdm/controller_state', [])
        out['latency_ws_ms'] = pcts([(r - lt) * 1e-6 for r, lt, _ in frames])
        out['latency_direct_ms'] = pcts(direct.lat_ms)
        # per message: WebSocket receipt - direct DDS receipt of the same message (same process)
        pairs = [(r - direct.recv_ns[_stamp(p)]) * 1e-6 for r, _, p in frames if _stamp(p) in direct.recv_ns]
        out['added_ms'] = pcts(pairs)
        out['window_s'] = wall
    finally:
        await client.close()
    return out


def _section(res: dict, json_path: Path) -> str:
    f = lambda x, n=3: f'{x:.{n}g}'  # noqa: E731
    ws, d, a = res['latency_ws_ms'], res['latency_direct_ms'], res['added_ms']
    rows = '\n'.join(f"| `{t}` | {v['messages']} | {v['rate_hz']:.2f} |" for t, v in res['topics'].items())
    return f"""{BEGIN}
## Foxglove bridge (wdm_foxglove, issue 12)

`scripts/bench.sh --foxglove` (bench/foxglove_bench.py), {res['utc']} UTC, git {res['git']}, results
`{json_path.relative_to(ROOT)}`; load average at start {res['machine'].get('load_avg_at_start', '?')} (shared 2-core VM).
plant_sim (real time) + adaptive_controller (timer, 61.03 Hz) + foxglove_bridge (defaults); the test
suite's independent client (`websockets`) subscribed to every channel for {res['window_s']:.0f} s.

| figure | value | anchor (same run) |
|---|---|---|
| bridge CPU, every topic forwarded to one client, % of one core | {f(res['cpu_pct'])} % | no client connected: {f(res['cpu_idle_pct'])} % |
| controller publish -> WebSocket client receipt, `/wdm/controller_state`, p50 / p99 / max | {f(ws['p50'])} / {f(ws['p99'])} / {f(ws['max'])} ms (n = {ws['n']}) | one DDS hop (rclpy subscriber, a thread of the client process) p50 / p99 {f(d['p50'])} / {f(d['p99'])} ms |
| added by the bridge, per message: WebSocket receipt - direct DDS receipt, p50 / p99 | {f(a['p50'])} / {f(a['p99'])} ms (n = {a['n']}) | |

| topic | messages | rate (Hz) |
|---|---|---|
{rows}

Publish time is the DDS source timestamp of the controller's message, which the bridge forwards as
the Foxglove log time; receipt is the client's `time.time_ns()` (one host clock).  The bridge holds
graph subscriptions only while a client watches, so "no client connected" is its idle cost.
`scripts/bench.sh` without `--foxglove` regenerates the rest of this file and keeps this section (`bench/report.py` keeps every marked section).
{END}"""


def write_doc(section: str) -> None:
    text = DOC.read_text() if DOC.exists() else ''
    if BEGIN in text and END in text:
        text = text[:text.index(BEGIN)] + section + text[text.index(END) + len(END):]
    else:
        text = text.rstrip('\n') + '\n\n' + section + '\n'
    DOC.write_text(text)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--duration', type=float, default=60.0, help='measurement window, s (each of two)')
    ap.add_argument('--no-doc', action='store_true', help='do not update docs/benchmarks.md')
    ap.add_argument('--doc-from', type=Path, help='only rewrite the docs section from this results JSON')
    args = ap.parse_args(argv)
    if args.doc_from:
        write_doc(_section(json.loads(args.doc_from.read_text()), args.doc_from.resolve()))
        return 0
    stamp = _dt.datetime.now(_dt.timezone.utc).strftime('%Y%m%d-%H%M%S')
    work = Path(os.environ.get('TMPDIR', '/tmp')) / f'wdm_foxglove_bench_{stamp}'
    work.mkdir(parents=True)
    cfg = EXP_CFG / f'{EXPERIMENT}.yaml'
    procs = [start([exe('wdm_plant_sim', 'plant_sim'), '--ros-args', '--params-file', PLANT_CFG / 'plant_sim.yaml',
                    '--params-file', cfg, '-p', 'lockstep:=false'], work / 'plant_sim.log'),
             start([exe('wdm_controller', 'adaptive_controller'), '--ros-args', '--params-file',
                    CTL_CFG / 'adaptive_controller.yaml', '--params-file', cfg, '-p', 'trigger:=timer',
                    '-p', 'use_sim_time:=false'], work / 'controller.log')]
    bridge = start([exe('wdm_foxglove', 'foxglove_bridge'), '--ros-args', '-p', 'port:=0'], work / 'bridge.log')
    procs.append(bridge)
    direct = None
    try:
        url = _url(work / 'bridge.log', bridge)
        direct = DirectHop()
        log(f'foxglove: bridge at {url}; {args.duration:g} s idle, then {args.duration:g} s with a client')
        time.sleep(3.0)
        res = asyncio.run(_measure(url, bridge.pid, args.duration, direct))
    finally:
        stop(procs)
        if direct is not None:
            direct.executor.shutdown()
            direct.node.destroy_node()
            import rclpy
            rclpy.try_shutdown()
    import subprocess
    res['utc'] = stamp
    res['git'] = subprocess.run(['git', '-C', str(ROOT), 'rev-parse', '--short', 'HEAD'],
                                capture_output=True, text=True).stdout.strip()
    res['machine'] = machine()
    out_json = ROOT / 'bench' / 'results' / f'foxglove_{stamp}.json'
    write_json(out_json, res)
    section = _section(res, out_json)
    print(section)
    if not args.no_doc:
        write_doc(section)
        log(f'wrote the Foxglove section of {DOC}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
