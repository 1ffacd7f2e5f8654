"""`ros2 run wdm_bags recover DIR`: rebuild a readable bag after SIGKILL / power loss / full disk.

Reads every complete record of the bag's .mcap (the file may stop in the middle of a chunk),
writes a new indexed MCAP in its place and a version-9 metadata.yaml.  Pure Python.
"""

import argparse
import sys
from pathlib import Path
from typing import List, Optional

from .bagfile import recover_bag


def main(argv: Optional[List[str]] = None) -> int:
    p = argparse.ArgumentParser(prog='recover', description=__doc__.split('\n')[0])
    p.add_argument('bag', help='bag directory (holding the .mcap)')
    p.add_argument('--keep-original', action='store_true',
                   help='keep the damaged file as *.mcap.orig')
    p.add_argument('-o', '--output',
                   help='write the recovered bag to this new directory (original untouched)')
    args = p.parse_args(sys.argv[1:] if argv is None else argv)
    try:
        res = recover_bag(Path(args.bag), keep_original=args.keep_original,
                          out_dir=Path(args.output) if args.output else None)
    except (FileNotFoundError, OSError) as exc:
        print(f'recover: {exc}', file=sys.stderr)
        return 1
    state = f'the file was cut off ({res.error})' if res.truncated else 'the file was complete'
    print(f'recover: {res.bag_dir}: {state}; recovered {res.message_count} messages')
    for topic, count in sorted(res.per_topic.items()):
        print(f'  {topic}: {count}')
    print(f'recover: wrote {res.mcap_path} and {res.bag_dir / "metadata.yaml"}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
