"""The experiments and where their parameter files are: this package's config/ (experiments) and the
nodes' own config/ (plant_sim.yaml, adaptive_controller.yaml, the base files every experiment layers on).

Pure Python (no rclpy), so the batch runner, the robustness matrix and the core's tests use it without ROS.
"""
from __future__ import annotations

import os
from pathlib import Path

from wdm_core.errors import ConfigError

#: Experiments of issue 3 (files ``<name>.yaml`` in this package's config/).
EXPERIMENTS = ('delta_nonadaptive', 'delta_adaptive', 'delta_high_rate', 'delta_large_high_rate',
               'f18_no_inertia', 'f18_adaptive',
               # issue 11: the same maneuvers and test models with the best law and options found (docs/controller.md)
               'delta_beyond', 'delta_high_rate_beyond', 'delta_large_high_rate_beyond', 'f18_beyond')

#: Every experiment a ROS run can start (scripts/experiment.sh): the closed-loop ones and the open-loop excitation.
RUNNABLE = EXPERIMENTS + ('open_loop_excitation',)

#: Packages whose config/ holds parameter files, in lookup order.
_PACKAGES = ('wdm_experiments', 'wdm_controller', 'wdm_plant_sim')


def config_dirs() -> list[Path]:
    """Where params files are looked up: the source tree (WDM_ROOT, else the tree this file is in)
    and the install shares on AMENT_PREFIX_PATH."""
    dirs = []
    root = os.environ.get('WDM_ROOT')
    if root:
        dirs += [Path(root) / 'ros2_ws/src' / p / 'config' for p in _PACKAGES]
    for parent in Path(__file__).resolve().parents:
        if (parent / 'wdm_experiments/config').is_dir():
            dirs += [parent / p / 'config' for p in _PACKAGES]
            break
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if prefix:
            dirs += [Path(prefix) / 'share' / p / 'config' for p in _PACKAGES]
    return dirs


def find_config(name: str) -> str:
    """Path of a params file: a path as given, else ``<name>.yaml`` in :func:`config_dirs`."""
    if os.path.isfile(name):
        return name
    for d in config_dirs():
        candidate = d / (name if name.endswith('.yaml') else name + '.yaml')
        if candidate.is_file():
            return str(candidate)
    raise ConfigError('params', f'no params file {name!r} (looked in {[str(d) for d in config_dirs()]})')


def experiment_files(name: str) -> list[str]:
    """The params files of an experiment, in the order the ROS run passes them to both nodes."""
    if name not in EXPERIMENTS:
        raise ConfigError('experiment', f'unknown experiment {name!r}; choose one of {list(EXPERIMENTS)}')
    return [find_config('plant_sim'), find_config('adaptive_controller'), find_config(name)]
