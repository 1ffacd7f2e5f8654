"""The backend registry: a new backend is one module, one REGISTRY line and its parameter file; an unknown
backend name is refused naming the registered ones."""
import math
from pathlib import Path

import pytest
import yaml

from wdm_core.errors import ConfigError
from wdm_hw_bridge import backends
from wdm_hw_bridge.bridge import Bridge
from wdm_hw_bridge.config import config_from_params

HERE = Path(__file__).resolve().parent


def test_a_new_backend_is_one_module_one_line_and_its_yaml(monkeypatch):
    # 1. the module: test/hw_loopback_backend.py; 2. the one registry line:
    monkeypatch.setitem(backends.REGISTRY, 'loopback', 'hw_loopback_backend:LoopbackBackend')
    # 3. its parameter file, read as the node reads a --params-file block
    params = yaml.safe_load((HERE / 'config' / 'hw_bridge_loopback.yaml').read_text())['hw_bridge']['ros__parameters']
    bridge = Bridge(config_from_params(params))
    assert bridge.backend.name == 'loopback'
    now = 100.0
    bridge.open(now)
    bridge.activate(now)
    readings = []
    for k in range(1, 201):                     # 1 s at 200 Hz, wing commanded to +5 deg
        now = 100.0 + k * 0.005
        bridge.command(now, math.radians(5.0))
        readings += bridge.step(now)
    assert readings and all(math.isfinite(r.theta) for r in readings)
    assert bridge.backend.pulse_us == pytest.approx(1500.0 + 636.62 * math.radians(5.0), abs=1.0)
    assert bridge.backend.stats()['polls'] >= 200
    bridge.close()


def test_an_unregistered_backend_is_refused_naming_the_registered_ones():
    with pytest.raises(ConfigError) as info:
        config_from_params({'backend': 'loopbak'})
    assert info.value.param == 'backend'
    assert "'serial'" in str(info.value) and "'sysfs'" in str(info.value) and 'REGISTRY' in str(info.value)
    with pytest.raises(KeyError, match='registered: serial, sysfs'):
        backends.backend_class('loopbak')


def test_the_registered_backends_resolve_to_their_classes():
    from wdm_hw_bridge.backends.sysfs import SysfsBackend
    assert backends.backend_class('sysfs') is SysfsBackend
    pytest.importorskip('serial')
    from wdm_hw_bridge.backends.serial_board import SerialBackend
    assert backends.backend_class('serial') is SerialBackend
