"""scripts/bench.sh's Python imports and runs one very short measurement (not a benchmark run)."""
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_bench_imports_and_times_a_few_controller_steps(tmp_path):
    p = subprocess.run([sys.executable, str(ROOT / 'bench' / 'run_all.py'), '--smoke', '--work', str(tmp_path)],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr[-3000:]
    assert 'controller step compute time' in p.stdout


def test_period_error_stats_of_known_ticks():
    sys.path.insert(0, str(ROOT / 'bench'))
    from timing_baselines import period_error_stats
    ticks = [0.0, 0.010, 0.021, 0.030]          # periods 10, 11, 9 ms against 10 ms
    s = period_error_stats(ticks, 0.010)
    assert s['n'] == 3
    assert abs(s['max_ms'] - 1.0) < 1e-9 and abs(s['p50_ms'] - 1.0) < 1e-9


def test_plain_loop_ticks_on_deadlines():
    sys.path.insert(0, str(ROOT / 'bench'))
    from timing_baselines import period_error_stats, plain_loop
    s = period_error_stats(plain_loop(20, 0.005), 0.005)
    assert s['n'] == 19 and s['p50_ms'] < 5.0
    json.dumps(s)
