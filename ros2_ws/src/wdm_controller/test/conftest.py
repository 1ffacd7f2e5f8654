"""Fixtures shared by the wdm_controller integration tests."""
import subprocess

import pytest


@pytest.fixture
def cpu_load():
    """Two CPU-bound processes beside the test (the team's load standard), ended afterwards."""
    procs = [subprocess.Popen(['sh', '-c', 'while :; do :; done']) for _ in range(2)]
    yield procs
    for p in procs:
        p.kill()
        p.wait()
