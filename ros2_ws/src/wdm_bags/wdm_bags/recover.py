"""`ros2 run wdm_bags recover RUN`: rebuild a readable bag after SIGKILL / power loss / full disk.

Walks the bag's .mcap record by record, checking every chunk's CRC: copies every intact
chunk before and after a damaged one (and the records of a cut-off chunk up to the cut),
one source chunk per new chunk, writes a new indexed MCAP in its place and a version-9
metadata.yaml, and prints the messages kept and lost per topic.  Pure Python.
"""

import argparse
import sys
from pathlib import Path
from typing import List, Optional

from . import runpath
from .bagfile import recover_bag


def main(argv: Optional[List[str]] = None) -> int:
    p = argparse.ArgumentParser(prog='recover', description=__doc__.split('\n')[0])
    p.add_argument('bag', help='run directory (bags/<run>/), bag directory or its .mcap file')
    p.add_argument('--keep-original', action='store_true',
                   help='keep the damaged file as *.mcap.orig')
    p.add_argument('-o', '--output',
                   help='write the recovered bag to this new directory (original untouched)')
    args = p.parse_args(sys.argv[1:] if argv is None else argv)
    try:
        res = recover_bag(runpath.resolve(args.bag).bag_dir, keep_original=args.keep_original,
                          out_dir=Path(args.output) if args.output else None)
    except (FileNotFoundError, OSError, runpath.RunPathError) as exc:
        print(f'recover: {exc}', file=sys.stderr)
        return 1
    if res.damage:
        print(f'recover: {args.bag}: {len(res.damage)} damaged part(s) skipped:')
        for d in res.damage:
            print(f'  - {d.describe()}')
    elif res.truncated:
        print(f'recover: {args.bag}: the recording was not closed (no summary); every '
              f'complete chunk is kept')
    else:
        print(f'recover: {args.bag}: no damage found')
    unknown = any(v is None for v in res.lost.values())
    total_lost = sum(v for v in res.lost.values() if v)
    more = ' + an unknown number (a chunk cut off before its index)' if unknown else ''
    print(f'recover: kept {res.message_count} messages in {res.chunks_kept} chunks; lost '
          f'{total_lost}{more}')
    for topic, count in sorted(res.per_topic.items()):
        lost = res.lost.get(topic)
        print(f'  {topic}: kept {count}, lost {"unknown" if lost is None else lost}')
    print(f'recover: wrote {res.mcap_path} and {res.bag_dir / "metadata.yaml"}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
