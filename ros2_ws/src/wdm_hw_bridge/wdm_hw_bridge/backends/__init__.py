"""Device backends behind one small interface (see ``base.Backend``)."""

from .base import Backend, BackendError, EncoderSample, PollResult


def make_backend(cfg, safe_pulse_us: float) -> Backend:
    """Build the backend named by ``cfg.backend`` ('serial' or 'sysfs')."""
    if cfg.backend == 'sysfs':
        from .sysfs import SysfsBackend
        return SysfsBackend(cfg)
    from .serial_board import SerialBackend
    return SerialBackend(cfg, safe_pulse_us)


__all__ = ['Backend', 'BackendError', 'EncoderSample', 'PollResult', 'make_backend']
