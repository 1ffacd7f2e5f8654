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


def test_regenerating_the_document_keeps_other_scripts_sections(tmp_path):
    """bench/report.py rewrites docs/benchmarks.md; the marked sections of other benchmark
    scripts (e.g. bench/foxglove_bench.py's) survive it, with their text unchanged."""
    sys.path.insert(0, str(ROOT / 'bench'))
    from report import write_doc
    results = json.loads((ROOT / 'bench' / 'results' / 'latest_quick.json').read_text())
    doc = tmp_path / 'benchmarks.md'
    section = '<!-- BEGIN other -->\n## Other\n\nmeasured 1.23 ms\n<!-- END other -->'
    doc.write_text('# old\n\nstale text\n\n' + section + '\n', encoding='utf-8')
    write_doc(results, doc, ROOT / 'bench' / 'results' / 'latest_quick.json')
    text = doc.read_text(encoding='utf-8')
    assert 'stale text' not in text
    assert text.count(section) == 1
    write_doc(results, doc, ROOT / 'bench' / 'results' / 'latest_quick.json')
    assert doc.read_text(encoding='utf-8').count(section) == 1
