"""The shipped Foxglove layout: well formed, and every plotted path names a rig topic and a field
its message type has (so it plots live from the bridge and from a recorded bag alike)."""

import json
import re
from pathlib import Path

import pytest

from wdm_core import basis

LAYOUT = Path(__file__).resolve().parents[1] / 'foxglove' / 'wdm_layout.json'
TOPIC_TYPES = {   # the rig's topics (README "Topics") and their message classes
    '/wdm/controller_state': ('wdm_msgs.msg', 'ControllerState'),
    '/wdm/estimates': ('wdm_msgs.msg', 'ParameterEstimates'),
    '/wdm/encoder': ('wdm_msgs.msg', 'EncoderReading'),
    '/wdm/wing_cmd': ('wdm_msgs.msg', 'WingCommand'),
    '/wdm/wing_angle': ('wdm_msgs.msg', 'WingAngle'),
}


def _panels(node):
    if isinstance(node, str):
        return [node]
    return _panels(node['first']) + _panels(node['second'])


def test_layout_tree_and_panels():
    layout = json.loads(LAYOUT.read_text())
    ids = _panels(layout['layout'])
    assert sorted(ids) == sorted(layout['configById'])
    assert any(layout['configById'][i].get('topicToRender') == '/diagnostics' for i in ids)


def test_every_plot_path_is_a_field_of_its_topic():
    import importlib
    pytest.importorskip('wdm_msgs')
    layout = json.loads(LAYOUT.read_text())
    paths = [p['value'] for cfg in layout['configById'].values() for p in cfg.get('paths', [])]
    wanted = {'/wdm/controller_state.theta', '/wdm/controller_state.theta_d', '/wdm/controller_state.e',
              '/wdm/controller_state.e1', '/wdm/wing_cmd.phi', '/wdm/wing_angle.phi',
              '/wdm/estimates.inertia_ratio', '/wdm/controller_state.sample_age'} | \
        {f'/wdm/estimates.beta[{i}]' for i in range(4)}
    assert wanted <= set(paths)
    for path in paths:
        m = re.fullmatch(r'(/wdm/[a-z_]+)\.([a-z_0-9]+)(\[(\d+)\])?', path)
        assert m, path
        module, name = TOPIC_TYPES[m.group(1)]
        fields = getattr(importlib.import_module(module), name).get_fields_and_field_types()
        assert m.group(2) in fields, path
        if m.group(3):
            size = re.fullmatch(r'double\[(\d+)\]', fields[m.group(2)])
            if size:
                assert int(m.group(4)) < int(size.group(1)), path
            else:   # beta: one entry per basis function; the layout plots the default basis
                assert fields[m.group(2)] == 'sequence<double>' and m.group(1) == '/wdm/estimates', path
                assert int(m.group(4)) < len(basis.PAPER_BASIS), path


def test_beta_plots_are_labelled_with_the_default_basis():
    """The layout plots beta[i] of the default basis, labelled as the table names them (wdm_core/basis.py)."""
    layout = json.loads(LAYOUT.read_text())
    labels = {p['value']: p.get('label') for cfg in layout['configById'].values() for p in cfg.get('paths', [])}
    for i, label in enumerate(basis.labels(basis.PAPER_BASIS)):
        assert labels[f'/wdm/estimates.beta[{i}]'] == label
