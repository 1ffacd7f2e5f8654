"""The old names of executables that moved to the wdm_experiments package (issue 13).

``ros2 run wdm_bags excitation`` and ``ros2 run wdm_bags validate_model`` still work: they say where
the executable is now and start it with the same arguments (found on AMENT_PREFIX_PATH, where
``ros2 run`` looks; no import of wdm_experiments, which depends on this package, not the reverse).
"""
import os
import sys
from pathlib import Path

NEW_PACKAGE = 'wdm_experiments'


def _forward(exe: str) -> int:
    print(f'wdm_bags {exe}: moved to {NEW_PACKAGE}; use `ros2 run {NEW_PACKAGE} {exe}` '
          f'(or scripts/run_node.sh {NEW_PACKAGE} {exe}); starting it', file=sys.stderr, flush=True)
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        path = Path(prefix) / 'lib' / NEW_PACKAGE / exe
        if prefix and path.is_file():
            os.execv(str(path), [str(path), *sys.argv[1:]])
    print(f'wdm_bags {exe}: {NEW_PACKAGE} is not installed (no lib/{NEW_PACKAGE}/{exe} on '
          f'AMENT_PREFIX_PATH); build it: bash scripts/setup.sh', file=sys.stderr)
    return 2


def excitation() -> int:
    """`ros2 run wdm_bags excitation` -> `ros2 run wdm_experiments excitation`."""
    return _forward('excitation')


def validate_model() -> int:
    """`ros2 run wdm_bags validate_model` -> `ros2 run wdm_experiments validate_model`."""
    return _forward('validate_model')
