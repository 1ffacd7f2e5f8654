"""Device backends behind one small interface (see ``base.Backend``), chosen by name from REGISTRY.

A new backend is three things (``test_a_new_backend_is_one_module_one_line_and_its_yaml`` in
wdm_hw_bridge/test/test_hw_backend_registry.py builds one that way):

1. one module in this package with a ``base.Backend`` subclass whose constructor takes
   ``(cfg: BridgeConfig, safe_pulse_us: float)``;
2. one line in REGISTRY below: ``'<name>': '.<module>:<Class>'`` (a leading dot: a module of this package;
   without it an importable module anywhere).  The module is imported only when the backend is used, so a
   backend's device library is needed only where it runs;
3. its parameter file, ``config/hw_bridge_<name>.yaml`` (``backend: '<name>'`` and the settings it uses).

A backend that needs parameters the bridge does not declare yet also adds them to the bridge's parameter
table (wdm_hw_bridge/config.py).  ``servo_output: maestro`` puts the servo on a Pololu Maestro in front of any
backend (``maestro.MaestroServo``).
"""

from __future__ import annotations

import importlib
from typing import Dict

from .base import Backend, BackendError, EncoderSample, PollResult

#: backend name (the ``backend`` parameter) -> '.module:Class' (this package) or 'module:Class'
REGISTRY: Dict[str, str] = {
    'serial': '.serial_board:SerialBackend',    # the USB board over the framed serial protocol
    'sysfs': '.sysfs:SysfsBackend',             # Linux counter subsystem + sysfs PWM
}


def backend_class(name: str) -> type:
    """The Backend subclass registered as ``name``; KeyError naming the registered ones."""
    try:
        entry = REGISTRY[name]
    except KeyError:
        raise KeyError(f'no backend {name!r}; registered: {", ".join(sorted(REGISTRY))}') from None
    module, _, cls = entry.partition(':')
    return getattr(importlib.import_module(module, package=__name__), cls)


def make_backend(cfg, safe_pulse_us: float) -> Backend:
    """Build the backend named by ``cfg.backend`` (REGISTRY), servo on a Maestro if asked."""
    backend = backend_class(cfg.backend)(cfg, safe_pulse_us)
    if cfg.servo_output == 'maestro':
        from .maestro import MaestroServo
        backend = MaestroServo(cfg, backend)
    return backend


__all__ = ['REGISTRY', 'Backend', 'BackendError', 'EncoderSample', 'PollResult', 'backend_class', 'make_backend']
