#!/usr/bin/env python3
"""Recorder benchmark: messages published against messages recorded, per topic.

  python ros2_ws/src/wdm_bags/bench/bench_record.py --quick            # 2 x 15 s
  python ros2_ws/src/wdm_bags/bench/bench_record.py --duration 1800    # the 30-minute run
  python ros2_ws/src/wdm_bags/bench/bench_record.py --duration 60 --encoder-hz 61.03

Starts the installed `record` executable and the load generator
(`python -m wdm_bags.rig_publisher`: the five rig topics, encoder at --encoder-hz, the others
at 61.03 Hz, reliable, rig QoS) in separate processes on $ROS_DOMAIN_ID, stops the recorder
with SIGINT, then reads the bag back: counts, sequence gaps and duplicates per topic (every
message carries its index), the recorder's CPU time and the bag size.  Exit code 1 on any
drop.  Needs `source scripts/env.sh` and a built wdm_bags.
"""

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from wdm_bags.bagfile import BagReader  # noqa: E402
from wdm_bags.decode import typestore_for  # noqa: E402

WS = HERE.parents[2]


def cpu_seconds(pid: int) -> float:
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def one_run(duration: float, encoder_hz: float, out: Path, depth: int = 0) -> dict:
    record = WS / 'install' / 'wdm_bags' / 'lib' / 'wdm_bags' / 'record'
    bag = out / f'bench_{int(duration)}s_{encoder_hz:g}hz'
    rec = subprocess.Popen([str(record), '-o', str(bag), '--experiment', 'bench_record'],
                           stderr=subprocess.PIPE, text=True)
    time.sleep(1.0)
    t0 = time.monotonic()
    pub = subprocess.run([sys.executable, '-m', 'wdm_bags.rig_publisher', '--duration',
                          str(duration), '--encoder-hz', str(encoder_hz),
                          '--depth', str(depth)],
                         capture_output=True, text=True, timeout=duration + 120,
                         env=dict(os.environ, PYTHONPATH=str(HERE.parent) + os.pathsep
                                  + os.environ.get('PYTHONPATH', '')))
    wall = time.monotonic() - t0
    cpu = cpu_seconds(rec.pid)
    rec.send_signal(signal.SIGINT)
    _, err = rec.communicate(timeout=60)
    published = json.loads(pub.stdout.strip().splitlines()[-1])['published']
    reader = BagReader(bag)
    store = typestore_for(reader.topics.values())
    seqs = {t: [] for t in published}
    for item in reader.messages(list(published)):
        msgtype = reader.topics[item.topic].msgtype
        msg = store.deserialize_cdr(item.data, msgtype)
        seqs[item.topic].append(msg.counts if item.topic == '/wdm/encoder'
                                else int(msg.header.frame_id))
    topics = {}
    for topic, n_pub in published.items():
        got = seqs[topic]
        unique = set(got)
        topics[topic] = {'published': n_pub, 'recorded': len(got),
                         'missing': len(set(range(n_pub)) - unique),
                         'duplicates': len(got) - len(unique),
                         'in_order': got == sorted(got)}
    size = sum(p.stat().st_size for p in bag.iterdir())
    return {'duration_s': duration, 'encoder_hz': encoder_hz, 'pub_depth': depth,
            'wall_s': round(wall, 1),
            'recorder_rc': rec.returncode, 'recorder_cpu_s': round(cpu, 2),
            'recorder_cpu_percent': round(100 * cpu / max(wall, 1e-9), 1),
            'bag_bytes': size, 'topics': topics}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('--duration', type=float, default=0.0, help='seconds of publishing')
    p.add_argument('--encoder-hz', type=float, default=1000.0)
    p.add_argument('--pub-depth', type=int, default=0,
                   help='KEEP_LAST depth of the load publishers (0 = the rig QoS of wdm_ros.topics)')
    p.add_argument('--quick', action='store_true', help='15 s at 61.03 Hz and 15 s at 1 kHz')
    p.add_argument('--out', help='where the bags go (default: a temporary directory)')
    p.add_argument('--json', help='also write the results here')
    args = p.parse_args()
    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix='wdm_bench_'))
    out.mkdir(parents=True, exist_ok=True)
    runs = [(15.0, 61.03), (15.0, 1000.0)] if args.quick or not args.duration else \
        [(args.duration, args.encoder_hz)]
    results, bad = [], False
    for duration, hz in runs:
        r = one_run(duration, hz, out, args.pub_depth)
        results.append(r)
        print(f'\n== {duration:g} s, encoder {hz:g} Hz, other rig topics 61.03 Hz '
              f'(publisher depth {r["pub_depth"]}, wall {r["wall_s"]} s, '
              f'recorder CPU {r["recorder_cpu_percent"]} % of a core, '
              f'bag {r["bag_bytes"] / 1e6:.1f} MB, recorder exit {r["recorder_rc"]})')
        print(f'{"topic":<24}{"published":>10}{"recorded":>10}{"missing":>9}{"dups":>6}'
              f'{"order":>7}')
        for topic, t in r['topics'].items():
            print(f'{topic:<24}{t["published"]:>10}{t["recorded"]:>10}{t["missing"]:>9}'
                  f'{t["duplicates"]:>6}{"ok" if t["in_order"] else "NO":>7}')
            bad |= bool(t['missing'] or t['duplicates'] or not t['in_order'])
        bad |= r['recorder_rc'] != 0
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=1))
    print('\nRESULT:', 'DROPS OR ERRORS' if bad else 'zero dropped messages')
    return 1 if bad else 0


if __name__ == '__main__':
    sys.exit(main())
