"""Device backends behind one small interface (see ``base.Backend``)."""

from .base import Backend, BackendError, EncoderSample, PollResult


def make_backend(cfg, safe_pulse_us: float) -> Backend:
    """Build the backend named by ``cfg.backend`` ('serial' or 'sysfs'), servo on a Maestro if asked."""
    if cfg.backend == 'sysfs':
        from .sysfs import SysfsBackend
        backend = SysfsBackend(cfg, safe_pulse_us)
    else:
        from .serial_board import SerialBackend
        backend = SerialBackend(cfg, safe_pulse_us)
    if cfg.servo_output == 'maestro':
        from .maestro import MaestroServo
        backend = MaestroServo(cfg, backend)
    return backend


__all__ = ['Backend', 'BackendError', 'EncoderSample', 'PollResult', 'make_backend']
