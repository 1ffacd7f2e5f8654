"""The bridge's device-unit conversions use the core's one rounding rule (wdm_core.encoder.nearest_count)."""
import dataclasses
import math

import pytest

from wdm_core.encoder import angle_to_counts, nearest_count
from wdm_hw_bridge.mapping import EncoderMap

STEP = 2 * math.pi / 2048


def test_encoder_map_rounds_as_the_plants_encoder():
    m = EncoderMap(2048)
    for k in (0.5, 2.5, -1.5, 7.25, -0.49):
        assert m.counts(k * STEP) == angle_to_counts(k * STEP, 2048) == nearest_count(k)
    assert m.zero_at(100, 2.5 * STEP) == 100 - 3         # round() would make it 100 - 2
    assert m.angle(100) == pytest.approx(3 * STEP)
    with pytest.raises(ValueError, match='finite'):
        m.counts(math.nan)


def test_emulated_wing_encoder_rounds_as_the_plants_encoder():
    from wdm_hw_bridge.emulator.rig import Rig, RigOptions
    rig = Rig(RigOptions())
    cpr = rig.opts.wing_counts_per_rev
    rig.sample = dataclasses.replace(rig.sample, phi_measured=2.5 * 2 * math.pi / cpr)
    assert rig.wing_counts() == 3


def test_bridge_messages_use_the_shared_frame_ids():
    """The bridge's EncoderReading / WingAngle carry wdm_ros.topics' frame ids, as plant_sim's do
    (wdm_controller/test/test_controller_lockstep.py checks the simulator's in a recorded bag)."""
    pytest.importorskip('wdm_msgs')
    from builtin_interfaces.msg import Time

    from wdm_hw_bridge.bridge import Reading
    from wdm_hw_bridge.messages import reading_msgs
    from wdm_ros.topics import PITCH_FRAME, WING_FRAME
    enc, wing = reading_msgs(Reading(t=0.0, counts=5, theta=5 * STEP, phi=0.1), Time(sec=1), 2048)
    assert (enc.header.frame_id, wing.header.frame_id) == (PITCH_FRAME, WING_FRAME)
