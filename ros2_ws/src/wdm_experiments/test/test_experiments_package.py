"""The package boundary of issue 13: the core knows no experiment and no other package; the moved
executables keep their old names working; the launch files name only executables that exist."""

import ast
import os
import runpy
import subprocess
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1]
SRC = PKG.parent


def test_the_core_does_not_look_into_other_packages():
    for path in (SRC / 'wdm_core' / 'wdm_core').glob('*.py'):
        text = path.read_text()
        for needle in ('AMENT_PREFIX_PATH', "'share/", 'import wdm_experiments', 'from wdm_experiments',
                       'wdm_controller/config', 'EXPERIMENTS'):
            assert needle not in text, f'{path.name}: {needle}'


def test_every_experiment_has_its_file_and_the_batch_cli_knows_them():
    from wdm_experiments.catalog import EXPERIMENTS, RUNNABLE, experiment_files
    assert {p.stem for p in (PKG / 'config').glob('*.yaml')} == set(RUNNABLE) | {'excitation'}
    for name in EXPERIMENTS:
        files = experiment_files(name)
        assert [Path(f).name for f in files] == ['plant_sim.yaml', 'adaptive_controller.yaml', f'{name}.yaml']


def _launch_nodes(path: Path):
    tree = ast.parse(path.read_text(), str(path))
    for call in ast.walk(tree):
        if isinstance(call, ast.Call) and getattr(call.func, 'id', '') == 'Node':
            kw = {k.arg: k.value.value for k in call.keywords if isinstance(k.value, ast.Constant)}
            yield kw['package'], kw['executable']


def test_launch_files_are_python_and_name_installed_executables():
    from wdm_ros.supervisor import find_executable
    files = sorted((PKG / 'launch').glob('*.launch.py'))
    assert len(files) == 2
    for path in files:
        nodes = list(_launch_nodes(path))
        assert nodes, path
        for package, executable in nodes:
            find_executable(package, executable)        # raises if it is not installed


def test_old_names_of_moved_executables_still_work(tmp_path):
    """`ros2 run wdm_bags validate_model ARGS` names the new place and starts wdm_experiments'
    executable with the same arguments (a stand-in executable under a prefix shows what it got)."""
    from wdm_ros.supervisor import find_executable
    old = find_executable('wdm_bags', 'validate_model')
    prefix = tmp_path / 'prefix'
    stand_in = prefix / 'lib' / 'wdm_experiments' / 'validate_model'
    stand_in.parent.mkdir(parents=True)
    stand_in.write_text('#!/bin/sh\necho "new validate_model got: $*"\n')
    stand_in.chmod(0o755)
    env = dict(os.environ, AMENT_PREFIX_PATH=str(prefix))
    res = subprocess.run([str(old), 'BAG', '--fit', 'mass'], capture_output=True, text=True, timeout=60, env=env)
    assert res.returncode == 0, res.stderr
    assert 'moved to wdm_experiments; use `ros2 run wdm_experiments validate_model`' in res.stderr
    assert res.stdout.strip() == 'new validate_model got: BAG --fit mass'
    res = subprocess.run([str(old)], capture_output=True, text=True, timeout=60,
                         env=dict(os.environ, AMENT_PREFIX_PATH=str(tmp_path / 'empty')))
    assert res.returncode == 2 and 'wdm_experiments is not installed' in res.stderr
    with pytest.raises(SystemExit) as err:          # python -m wdm_core.batch
        runpy.run_module('wdm_core.batch', run_name='__main__')
    assert 'run `wdm_batch ...` or `python -m wdm_experiments.batch_cli ...`' in str(err.value.code)
    assert find_executable('wdm_experiments', 'wdm_batch')


@pytest.mark.parametrize('argv, message', [
    (['nope'], "unknown experiment 'nope'"),
    (['open_loop_excitation', '--hardware', 'emulated-serial'], '--hardware is for the closed-loop'),
    (['delta_adaptive', '--hardware', 'real'], '--hardware must be emulated-serial or emulated-sysfs'),
    (['delta_adaptive', '--cycles', 'nan'], '--cycles must be > 0'),
    (['delta_adaptive', '--cycles', '-1'], '--cycles must be > 0'),
])
def test_runner_refuses_bad_options_with_a_sentence(argv, message, capsys):
    from wdm_experiments.runner import parse_args
    with pytest.raises(SystemExit) as err:
        parse_args(argv)
    assert err.value.code == 2
    assert message in capsys.readouterr().err
