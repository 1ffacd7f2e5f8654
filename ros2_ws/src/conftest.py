"""The one fixture the packages' integration tests start node processes with (issue 13).

``nodes``: a ``wdm_ros.supervisor.Supervisor`` on the test's private ROS domain (WDM_TEST_DOMAIN_ID),
logging each process to ``<tmp_path>/logs/<name>.log``; it starts executables by package and name
(``nodes.start('plant', 'wdm_plant_sim', 'plant_sim', [...], ready=Announced())``), waits for
readiness on the ROS graph, and stops everything (SIGINT, SIGTERM, SIGKILL) when the test ends.

``cpu_load``: two CPU-bound processes beside the test (the team's load standard), ended afterwards.
"""
import os
import subprocess

import pytest


@pytest.fixture
def nodes(tmp_path):
    from wdm_ros.supervisor import Supervisor
    env = dict(os.environ, PYTHONUNBUFFERED='1')
    if os.environ.get('WDM_TEST_DOMAIN_ID'):
        env['ROS_DOMAIN_ID'] = os.environ['WDM_TEST_DOMAIN_ID']
    with Supervisor(tmp_path / 'logs', env) as sup:
        yield sup


@pytest.fixture
def cpu_load():
    procs = [subprocess.Popen(['sh', '-c', 'while :; do :; done']) for _ in range(2)]
    yield procs
    for p in procs:
        p.kill()
        p.wait()
