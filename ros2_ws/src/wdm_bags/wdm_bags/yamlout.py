"""A small block-style YAML emitter laid out like yaml-cpp (what rosbag2 writes).

rosbag2's ``metadata.yaml`` is written by yaml-cpp: two-space indentation, sequences
indented under their key, ``~`` for null, double-quoted strings only where needed.
Emitting the same layout keeps our bags byte-for-byte comparable with the ones Jazzy
writes; PyYAML's emitter would put sequences flush with their key.  Pure Python.
"""

import json
import re
from typing import Any, List

_PLAIN = re.compile(r'^[A-Za-z_/][A-Za-z0-9_/.\-]*$')
_SPECIAL = {'true', 'false', 'yes', 'no', 'on', 'off', 'null', '~', 'y', 'n'}


def scalar(value: Any) -> str:
    """One scalar in YAML form (str, int, float, bool or None)."""
    if value is None:
        return '~'
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, (int, float)):
        return repr(value)
    text = str(value)
    if _PLAIN.match(text) and text.lower() not in _SPECIAL:
        return text
    return json.dumps(text, ensure_ascii=False)


def _emit(value: Any, indent: int, out: List[str]) -> None:
    pad = ' ' * indent
    if isinstance(value, dict):
        for key, item in value.items():
            if isinstance(item, dict) and item:
                out.append(f'{pad}{key}:')
                _emit(item, indent + 2, out)
            elif isinstance(item, list) and item:
                out.append(f'{pad}{key}:')
                _emit(item, indent + 2, out)
            elif isinstance(item, dict):
                out.append(f'{pad}{key}: ~')
            elif isinstance(item, list):
                out.append(f'{pad}{key}: []')
            else:
                out.append(f'{pad}{key}: {scalar(item)}')
    elif isinstance(value, list):
        for item in value:
            if isinstance(item, (dict, list)) and item:
                sub: List[str] = []
                _emit(item, indent + 2, sub)
                first = sub[0][indent + 2:]
                out.append(f'{pad}- {first}')
                out.extend(sub[1:])
            else:
                out.append(f'{pad}- {scalar(item)}')
    else:
        out.append(pad + scalar(value))


def dump(value: Any, indent: int = 0) -> str:
    """Block-style YAML text of nested dicts/lists/scalars (no trailing newline)."""
    out: List[str] = []
    _emit(value, indent, out)
    return '\n'.join(out)
