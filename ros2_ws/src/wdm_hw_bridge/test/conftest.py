"""Shared fixtures of the wdm_hw_bridge tests; this directory's helper modules (hw_harness, the test-only
loopback backend) importable by name (pytest runs with --import-mode=importlib, which adds no test directory
to sys.path)."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))


@pytest.fixture
def cleanup():
    """A list to append emulators and backends to; each is stopped (or closed) after the test."""
    items = []
    yield items
    for item in items:
        item.stop() if hasattr(item, 'stop') else item.close()
