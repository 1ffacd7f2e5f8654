"""Every node executable refuses a misspelt parameter name and a missing or malformed params file
(exit 2 and a sentence, no traceback): the installed executables, started as processes."""

import os
import subprocess

import pytest

#: package, executable, a misspelling given with -p (closest declared name), one in a params file (closest)
NODES = [
    ('wdm_plant_sim', 'plant_sim', ('publish_rate', 'publish_rate_hz'), ('theta0', 'theta0_deg')),
    ('wdm_controller', 'adaptive_controller', ('rate_h', 'rate_hz'), ('safe_phi', 'safe_phi_deg')),
    ('wdm_hw_bridge', 'hw_bridge', ('safe_phi', 'safe_phi_deg'), ('comand_timeout_s', 'command_timeout_s')),
    ('wdm_experiments', 'excitation', ('duration', 'duration_s'), ('offset', 'offset_deg')),
]


def executable(package, name):
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix
    try:
        path = os.path.join(get_package_prefix(package), 'lib', package, name)
    except PackageNotFoundError:
        pytest.skip(f'{package} not installed')
    if not os.path.exists(path):
        pytest.skip(f'{path} missing: build {package}')
    return path


def run(cmd, tmp_path):
    env = dict(os.environ, ROS_DOMAIN_ID=os.environ.get('WDM_TEST_DOMAIN_ID', '0'))
    return subprocess.run(cmd, capture_output=True, text=True, timeout=60, env=env, cwd=tmp_path)


@pytest.mark.faults
@pytest.mark.parametrize('package, name, cli, infile', NODES, ids=[n[1] for n in NODES])
def test_misspelt_parameters_refuse_start(tmp_path, package, name, cli, infile):
    params = tmp_path / 'params.yaml'
    params.write_text(f'{name}:\n  ros__parameters:\n    use_sim_time: false\n    {infile[0]}: 1.0\n')
    out = run([executable(package, name), '--ros-args', '--params-file', str(params),
               '-p', f'{cli[0]}:=2.0'], tmp_path)
    assert out.returncode == 2, out.stderr[-2000:]
    assert f"'{cli[0]}' (closest declared parameter: '{cli[1]}')" in out.stderr
    assert f"'{infile[0]}' (closest declared parameter: '{infile[1]}')" in out.stderr
    assert 'use_sim_time' not in out.stderr.split('refusing to start')[-1]
    assert 'Traceback' not in out.stderr


@pytest.mark.faults
def test_bad_params_files_refuse_start(tmp_path):
    """A malformed file, then a missing one (the first bad file is named); the other cases of
    config_check.check_params_file are in test_wdm_ros_run.py."""
    params = tmp_path / 'params.yaml'
    params.write_text('plant_sim:\n  ros__parameters:\n    publish_rate_hz: [1, 2\n')
    out = run([executable('wdm_plant_sim', 'plant_sim'), '--ros-args', '--params-file', str(params),
               '--params-file', str(tmp_path / 'missing.yaml')], tmp_path)
    assert out.returncode == 2, out.stderr[-2000:]
    assert f"the params file '{params}' (--params-file) is not valid YAML at line" in out.stderr
    assert 'Traceback' not in out.stderr


@pytest.mark.faults
def test_a_params_file_rcl_rejects_is_exit_2(tmp_path):
    """Valid YAML that rcl cannot take (a parameter without a value): rcl's reason, exit 2."""
    params = tmp_path / 'params.yaml'
    params.write_text('plant_sim:\n  ros__parameters:\n    publish_rate_hz:\n')
    out = run([executable('wdm_plant_sim', 'plant_sim'), '--ros-args', '--params-file', str(params)], tmp_path)
    assert out.returncode == 2, out.stderr[-2000:]
    assert 'refusing to start' in out.stderr and 'Traceback' not in out.stderr
