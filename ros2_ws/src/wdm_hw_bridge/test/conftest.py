"""Shared fixtures of the wdm_hw_bridge tests."""

import pytest


@pytest.fixture
def cleanup():
    """A list to append emulators and backends to; each is stopped (or closed) after the test."""
    items = []
    yield items
    for item in items:
        item.stop() if hasattr(item, 'stop') else item.close()
