#!/usr/bin/env python3
"""Regenerate (or check) the parameter tables in README.md from the nodes' own declarations.

Each node declares its parameters once, as ``ParamSpec`` lists (or tuples of
name, default, description, min, max); this script renders them between the
markers ``<!-- BEGIN params:NODE -->`` and ``<!-- END params:NODE -->``.

    python scripts/readme_tables.py           # rewrite README.md
    python scripts/readme_tables.py --check   # exit 1 if README.md is out of date

Needs the ROS environment (``source scripts/env.sh``): the node modules import rclpy.
"""

from __future__ import annotations

import argparse
import importlib
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / 'README.md'

# node name -> (module, attribute holding the declarations)
NODES = {
    'plant_sim': ('wdm_plant_sim.plant_sim', 'SPECS'),
    'adaptive_controller': ('wdm_controller.params', 'SPECS'),
    'hw_bridge': ('wdm_hw_bridge.config', 'PARAMS'),
    'excitation': ('wdm_experiments.excitation_node', 'SPECS'),
    'foxglove_bridge': ('wdm_foxglove.bridge', 'SPECS'),
}


def _rows(node: str):
    module_name, attr = NODES[node]
    specs = getattr(importlib.import_module(module_name), attr)
    for spec in specs:
        if isinstance(spec, tuple):
            name, default, description, lo, hi = spec
        else:
            name, default, description = spec.name, spec.default, spec.description
            lo, hi = spec.min_value, spec.max_value
        if lo is None and hi is None:
            rng = ''
        else:
            rng = f'[{"" if lo is None else lo}, {"" if hi is None else hi}]'
        yield name, default, rng, description


def render(node: str) -> str:
    """Markdown table of one node's parameters."""
    lines = ['| parameter | default | range | description |', '|---|---|---|---|']
    for name, default, rng, description in _rows(node):
        text = str(description).replace('|', '\\|').replace('\n', ' ')
        if type(default).__name__ == 'Type':   # rclpy Parameter.Type: declared without a value
            cell = f'unset ({default.name.lower()})'
        else:
            cell = '`' + repr(default).replace('|', '\\|') + '`'
        lines.append(f'| `{name}` | {cell} | {rng} | {text} |')
    return '\n'.join(lines)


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
