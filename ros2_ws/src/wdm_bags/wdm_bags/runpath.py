"""What a tool is given: a run directory, a bag directory or an ``.mcap`` file; one resolver for every tool.

The project's layout (``scripts/experiment.sh``, ``bags/README.md``)::

    bags/<run>/            run directory: bag/, logs/, summary.json, estimates.yaml, ...
    bags/<run>/bag/        bag directory (rosbag2 layout): metadata.yaml, bag_0.mcap
    bags/<run>/bag/bag_0.mcap

``resolve(path)`` accepts any of the three (and any other rosbag2 directory or bare ``.mcap`` file) and
returns the bag to read, the run directory when there is one, and the run's label: the run directory's
name, else the bag directory's, else the file's stem.  ``labels(bags)`` makes them distinct.  Pure Python.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import List, Optional, Sequence

RUN_BAG = 'bag'     # the bag directory's name inside a run directory


class RunPathError(ValueError):
    """The path is none of: run directory, bag directory, .mcap file (the message says which exist)."""


@dataclass(frozen=True)
class BagLocation:
    """A resolved tool argument."""

    given: Path
    bag: Path                   # the bag directory, or a bare .mcap file
    bag_dir: Path               # the directory holding the .mcap file(s)
    run_dir: Optional[Path]     # the run directory (the bag's parent in the project's layout), if any
    label: str


def is_bag_dir(path: Path) -> bool:
    """A rosbag2 directory: metadata.yaml or at least one .mcap file in it."""
    return path.is_dir() and ((path / 'metadata.yaml').is_file() or any(path.glob('*.mcap')))


def resolve(path: str | Path) -> BagLocation:
    """The bag behind a run directory, a bag directory or an .mcap file; RunPathError otherwise."""
    given = Path(path)
    p = given.expanduser()
    if p.is_file():
        if p.suffix != '.mcap':
            raise RunPathError(f'{given}: not an .mcap file, a bag directory or a run directory '
                               f'(give the run directory, its {RUN_BAG}/ directory or the .mcap file in it)')
        bag_dir = p.resolve().parent
        run = bag_dir.parent if bag_dir.name == RUN_BAG else None
        return BagLocation(given, p, bag_dir, run, run.name if run else
                           (bag_dir.name if p.stem == f'{bag_dir.name}_0' else p.stem))
    if not p.exists():
        raise RunPathError(f'{given}: no such file or directory')
    if is_bag_dir(p):
        full = p.resolve()
        run = full.parent if full.name == RUN_BAG else None
        return BagLocation(given, p, p, run, run.name if run else full.name)
    inner = p / RUN_BAG
    if is_bag_dir(inner):
        return BagLocation(given, inner, inner, p, p.resolve().name)
    what = 'an empty bag/ directory' if inner.is_dir() else 'no bag/ directory and no .mcap file'
    raise RunPathError(f'{given}: {what} (is this a run directory of scripts/experiment.sh, a bag directory '
                       f'or an .mcap file?  A run still recording has no bag yet; a killed recorder\'s bag: '
                       f'`ros2 run wdm_bags recover {given}`)')


def labels(locations: Sequence[BagLocation]) -> List[str]:
    """Distinct labels: each run's label; where two clash, the parent directory's name is put before it, and
    where they still clash, a number after it."""
    out = [loc.label for loc in locations]
    dup = {x for x in out if out.count(x) > 1}
    for i, loc in enumerate(locations):
        parent = (loc.run_dir or loc.bag_dir).resolve().parent.name
        if out[i] in dup and parent:
            out[i] = f'{parent}-{out[i]}'
    seen: dict[str, int] = {}
    result = []
    for x in out:
        seen[x] = seen.get(x, 0) + 1
        result.append(x if out.count(x) == 1 else f'{x}-{seen[x]}')
    return result
