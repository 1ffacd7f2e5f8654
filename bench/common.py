"""Shared helpers of the benchmarks: paths, starting nodes, CPU from /proc, statistics, the machine.

Times: wall-clock intervals use time.monotonic(); stamps compared with ROS header stamps use
time.time_ns() (the ROS clock in real-time mode is the system clock, the same host clock).
"""
from __future__ import annotations

import datetime as _dt
import json
import os
import platform
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Dict, Iterable, List, Optional, Sequence

import numpy as np

BENCH = Path(__file__).resolve().parent
ROOT = BENCH.parent
WS = ROOT / 'ros2_ws'
INSTALL = WS / 'install'
CTL_CFG = WS / 'src' / 'wdm_controller' / 'config'
PLANT_CFG = WS / 'src' / 'wdm_plant_sim' / 'config'
EXP_CFG = WS / 'src' / 'wdm_experiments' / 'config'
PERIOD = 1.0 / 61.03          # s, the paper's control period
EXPERIMENT = 'delta_adaptive'  # the configuration every rig benchmark runs (README's main command)


def exe(pkg: str, name: str) -> str:
    """The installed executable (what `ros2 run pkg name` starts)."""
    path = INSTALL / pkg / 'lib' / pkg / name
    if not path.is_file():
        raise FileNotFoundError(f'{path} missing: run bash scripts/setup.sh')
    return str(path)


def start(cmd: Sequence[str], log: Path, env: Optional[Dict[str, str]] = None) -> subprocess.Popen:
    """Start a process with stdout+stderr to ``log``."""
    fh = open(log, 'w', encoding='utf-8')
    return subprocess.Popen([str(c) for c in cmd], stdout=fh, stderr=subprocess.STDOUT,
                            env=env or os.environ.copy())


def stop(procs: Iterable[subprocess.Popen], timeout_s: float = 15.0) -> List[Optional[int]]:
    """SIGINT each process (the nodes close cleanly), wait, SIGKILL what is left; return the exit codes."""
    procs = list(procs)
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    deadline = time.monotonic() + timeout_s
    codes = []
    for p in procs:
        try:
            codes.append(p.wait(max(0.1, deadline - time.monotonic())))
        except subprocess.TimeoutExpired:
            p.kill()
            codes.append(p.wait())
    return codes


def cpu_seconds(pid: int) -> float:
    """utime + stime of a process (s), from /proc/<pid>/stat."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def pcts(values: Sequence[float], qs: Sequence[float] = (50, 99)) -> Dict[str, float]:
    """Percentiles p<q> and max of ``values`` (same unit), and n."""
    a = np.asarray(values, dtype=float)
    if a.size == 0:
        return {'n': 0, **{f'p{q:g}': float('nan') for q in qs}, 'max': float('nan')}
    out = {'n': int(a.size)}
    out.update({f'p{q:g}': float(np.percentile(a, q)) for q in qs})
    out['max'] = float(a.max())
    return out


def median_of(runs: Sequence[Dict], key: str) -> float:
    """Median over repeats of runs[i][key] (NaN-free values only)."""
    vals = [r[key] for r in runs if r.get(key) is not None and r[key] == r[key]]
    return float(np.median(vals)) if vals else float('nan')


def machine() -> Dict[str, str]:
    """CPU model (lscpu), cores, kernel, Python, date (UTC)."""
    model, cores = platform.processor() or '?', str(os.cpu_count())
    try:
        out = subprocess.run(['lscpu'], capture_output=True, text=True, timeout=10).stdout
        info = dict(line.split(':', 1) for line in out.splitlines() if ':' in line)
        model = info.get('Model name', model).strip()
        cores = f"{info.get('CPU(s)', cores).strip()} CPU(s)"
        hyp = info.get('Hypervisor vendor', '').strip()
        if hyp:
            cores += f', hypervisor {hyp}'
    except (OSError, subprocess.SubprocessError):
        pass
    try:
        rev = subprocess.run(['git', '-C', str(ROOT), 'rev-parse', '--short', 'HEAD'], capture_output=True,
                             text=True, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        rev = '?'
    return {'cpu': model, 'cores': cores, 'kernel': platform.release(), 'python': platform.python_version(),
            'date_utc': _dt.datetime.now(_dt.timezone.utc).strftime('%Y-%m-%d %H:%M UTC'), 'git': rev,
            'ros_domain_id': os.environ.get('ROS_DOMAIN_ID', '0'), 'load_avg_at_start': ' '.join(
                f'{x:.2f}' for x in os.getloadavg())}


def write_json(path: Path, data) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=1, default=float))


def log(msg: str) -> None:
    print(f'[bench {time.strftime("%H:%M:%S")}] {msg}', file=sys.stderr, flush=True)


def proc_stat_cpu() -> List[int]:
    """The machine's aggregate CPU tick counters from /proc/stat (user nice system idle iowait irq softirq steal)."""
    return [int(x) for x in Path('/proc/stat').read_text().splitlines()[0].split()[1:9]]


def machine_load(before: List[int], after: List[int]) -> Dict[str, float]:
    """Busy and steal % of all CPUs between two proc_stat_cpu() readings."""
    d = [b - a for a, b in zip(before, after)]
    total = max(sum(d), 1)
    return {'busy_pct': 100.0 * (total - d[3] - d[4]) / total, 'steal_pct': 100.0 * d[7] / total}
