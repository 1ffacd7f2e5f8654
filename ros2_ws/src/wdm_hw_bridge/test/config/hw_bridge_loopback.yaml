# hw_bridge with the test-only loopback backend (wdm_hw_bridge/test/hw_loopback_backend.py): the third of
# the three things a new backend is (its module, its REGISTRY line, this file).
hw_bridge:
  ros__parameters:
    backend: 'loopback'
    require_zero: false
    encoder_stale_s: 0.5
