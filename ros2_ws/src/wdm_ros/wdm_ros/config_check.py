"""Start-up checks of a node's ROS arguments: the params files, and parameter names nobody declares.

``run_node`` (``wdm_ros/run.py``) calls ``check_ros_args`` before ``rclpy.init`` (rcl would
otherwise stop with exit 1 and a traceback on a missing or malformed params file) and
``unknown_parameter_error`` once the node has declared its parameters.
"""

from __future__ import annotations

import difflib
import os
from typing import List, Optional, Sequence

import yaml

#: Parameters rclpy itself declares or reads; never reported as unknown.
ROS_RESERVED = frozenset({'use_sim_time', 'start_type_description_service'})
ROS_RESERVED_PREFIXES = ('qos_overrides.',)


def _ros_arg_sections(argv: Sequence[str]) -> List[List[str]]:
    """The arguments between each ``--ros-args`` and the next ``--`` (or the end)."""
    sections, current = [], None
    for arg in argv:
        if arg == '--ros-args':
            current = []
            sections.append(current)
        elif arg == '--' and current is not None:
            current = None
        elif current is not None:
            current.append(arg)
    return sections


def _has_ros_parameters(tree) -> bool:
    if not isinstance(tree, dict):
        return False
    return 'ros__parameters' in tree or any(_has_ros_parameters(v) for v in tree.values())


def check_params_file(path: str) -> Optional[str]:
    """None if ``path`` is a readable YAML params file, else a sentence naming the problem and the fix."""
    if not os.path.exists(path):
        return (f"the params file '{path}' (--params-file) does not exist; "
                'fix the path (relative paths are from the current directory)')
    if not os.path.isfile(path):
        return f"the params file '{path}' (--params-file) is not a file; give the path of a YAML file"
    try:
        with open(path) as fh:
            tree = yaml.safe_load(fh)
    except OSError as exc:
        return f"the params file '{path}' (--params-file) cannot be read ({exc.strerror}); check its permissions"
    except yaml.YAMLError as exc:
        where = ''
        mark = getattr(exc, 'problem_mark', None)
        if mark is not None:
            where = f' at line {mark.line + 1}, column {mark.column + 1}'
        problem = getattr(exc, 'problem', None) or str(exc).splitlines()[0]
        return (f"the params file '{path}' (--params-file) is not valid YAML{where}: {problem}; "
                'fix the file (layout: node_name: ros__parameters: name: value)')
    if not _has_ros_parameters(tree):
        return (f"the params file '{path}' (--params-file) has no 'ros__parameters' section; "
                'the layout is node_name: ros__parameters: name: value')
    return None


def check_ros_args(argv: Sequence[str]) -> Optional[str]:
    """None if every ``--params-file`` in ``argv`` is usable, else the first problem as a sentence."""
    for section in _ros_arg_sections(argv):
        for i, arg in enumerate(section):
            if arg == '--params-file':
                if i + 1 >= len(section):
                    return '--params-file is the last argument; give it the path of a YAML file'
                problem = check_params_file(section[i + 1])
                if problem:
                    return problem
    return None


def _reserved(name: str) -> bool:
    return name in ROS_RESERVED or name.startswith(ROS_RESERVED_PREFIXES)


def unknown_parameters(node) -> List[str]:
    """Names set for ``node`` (params files, ``-p``, overrides) that it has not declared, sorted."""
    overrides = getattr(node, '_parameter_overrides', None) or {}   # rclpy keeps them only here
    return sorted(n for n in overrides if not _reserved(n) and not node.has_parameter(n))


def unknown_parameter_error(node) -> Optional[str]:
    """None if every parameter set for ``node`` is declared, else a sentence naming each unknown
    name and the closest declared one (``difflib``); a name in the node's ``renamed_parameters``
    ({old: sentence naming the new name}) gets that sentence instead."""
    unknown = unknown_parameters(node)
    if not unknown:
        return None
    renamed = getattr(node, 'renamed_parameters', None) or {}   # {old name: sentence naming the new one}
    old = [n for n in unknown if n in renamed]
    if old:
        return (f"parameter '{old[0]}' {renamed[old[0]]} (node '{node.get_name()}', set in a params file or "
                'with -p)')
    declared = [n for n in node.list_parameters([], 0).names if not _reserved(n)]
    parts = []
    for name in unknown:
        close = difflib.get_close_matches(name, declared, n=1, cutoff=0.0)
        parts.append(f"'{name}'" + (f" (closest declared parameter: '{close[0]}')" if close else ''))
    return (f"unknown parameter{'s' if len(parts) > 1 else ''} {', '.join(parts)} for node "
            f"'{node.get_name()}', set in a params file or with -p; it would be ignored and the default "
            'used. Fix the name (the declared parameters and their defaults are in the package\'s '
            'config/*.yaml)')
