#!/usr/bin/env python3
"""Regenerate (or check) the parameter tables in README.md from the nodes' own declarations.

Each node declares its parameters once, in its schema (``wdm_core.schema.Schema``: name, type,
unit, range or choices, default, live or read-only, description); this script renders
``Schema.markdown()`` between the markers ``<!-- BEGIN params:NODE -->`` and ``<!-- END params:NODE -->``.

    python scripts/readme_tables.py           # rewrite README.md
    python scripts/readme_tables.py --check   # exit 1 if README.md is out of date

The schemas are pure Python (no rclpy); the packages' sources are found through ``scripts/env.sh``'s
environment or, without it, directly in ``ros2_ws/src``.
"""

from __future__ import annotations

import argparse
import importlib
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / 'README.md'
# without the ROS environment: the packages' sources
for _pkg in ('wdm_core', 'wdm_hw_bridge', 'wdm_bags', 'wdm_experiments', 'wdm_foxglove'):
    if str(ROOT / 'ros2_ws' / 'src' / _pkg) not in sys.path:
        sys.path.append(str(ROOT / 'ros2_ws' / 'src' / _pkg))

# node name -> (module, attribute holding its wdm_core.schema.Schema)
NODES = {
    'plant_sim': ('wdm_core.sim_config', 'SCHEMA'),
    'adaptive_controller': ('wdm_core.control', 'SCHEMA'),
    'hw_bridge': ('wdm_hw_bridge.config', 'SCHEMA'),
    'excitation': ('wdm_experiments.excitation_signal', 'SCHEMA'),
    'foxglove_bridge': ('wdm_foxglove.policy', 'SCHEMA'),
}


def render(node: str) -> str:
    """Markdown table of one node's parameters."""
    module_name, attr = NODES[node]
    schema = getattr(importlib.import_module(module_name), attr)
    return schema.markdown()


def update(text: str) -> str:
    """Return README text with every marked table regenerated."""
    for node in NODES:
        pattern = re.compile(
            rf'(<!-- BEGIN params:{node} -->\n).*?(<!-- END params:{node} -->)', re.S)
        if not pattern.search(text):
            raise SystemExit(f'README.md has no markers for node {node!r}')
        text = pattern.sub(lambda m, node=node: m.group(1) + render(node) + '\n' + m.group(2), text)
    return text


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--check', action='store_true', help='only check; exit 1 if out of date')
    args = parser.parse_args()
    old = README.read_text()
    new = update(old)
    if args.check:
        if new != old:
            print('README.md parameter tables are out of date: run python scripts/readme_tables.py',
                  file=sys.stderr)
            return 1
        return 0
    README.write_text(new)
    return 0


if __name__ == '__main__':
    sys.exit(main())
