"""The excitation node holds the safe command on bad encoder samples, like the controller (issue 10).

The real node (trigger 'sample': one command per encoder sample, stamped with it, so every reply is tied to
the sample it answers, whatever the machine's load) against samples published by this test: good ones, then
samples marked fault by their source, a NaN angle, an angle outside the plausible range, then good ones
again.  Asserted per sample: the reply to a bad sample is safe_phi_deg (xi NaN, the controller's safe-command
mark); the excitation resumes only after resume_samples good samples, blending from safe_phi_deg back onto
its signal over resume_ramp_s; the excitation clock keeps running through the hold."""

import math
import time

import pytest
from wdm_experiments.excitation_signal import Excitation

from wdm_ros import topics
from wdm_ros.supervisor import Announced

pytestmark = pytest.mark.faults


@pytest.fixture
def rclpy_context(nodes):
    """An rclpy context on the domain of the supervisor ``nodes``."""
    rclpy = pytest.importorskip('rclpy')
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=nodes.domain_id)
    yield ctx
    rclpy.try_shutdown(context=ctx)


T = 0.02            # s between the test's sample stamps
SAFE_DEG = -3.0     # safe_phi_deg (not 0: a hold is told apart from the signal near its zero crossings)
RESUME = 5          # resume_samples
RAMP_S = 0.1        # resume_ramp_s (5 samples)


def test_excitation_holds_safe_on_fault_marked_and_implausible_samples(rclpy_context, nodes):
    from rclpy.executors import SingleThreadedExecutor

    from wdm_msgs.msg import EncoderReading, WingCommand

    node = None
    try:
        import rclpy
        node = rclpy.create_node('excitation_fault_probe', context=rclpy_context)
        ex = SingleThreadedExecutor(context=rclpy_context)
        ex.add_node(node)
        replies = {}
        node.create_subscription(WingCommand, topics.WING_CMD,
                                 lambda m: replies.setdefault(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec, m),
                                 topics.rig_qos())
        pub = node.create_publisher(EncoderReading, topics.ENCODER, topics.rig_qos())
        excitation = nodes.start('excitation', 'wdm_experiments', 'excitation',
                                 ['--ros-args', '-p', 'trigger:=sample', '-p', 'duration_s:=20.0',
                                  '-p', 'ramp_s:=0.0', '-p', f'safe_phi_deg:={SAFE_DEG}',
                                  '-p', f'resume_samples:={RESUME}', '-p', f'resume_ramp_s:={RAMP_S}'],
                                 ready=Announced({topics.ENCODER: 1}), timeout=30.0)  # it has matched our samples
        # (angle rad, fault mark, what the reply must be)
        plan = [(0.1, False, 'run')] * 10 + [(0.1, True, 'safe')] * 5 + [(math.nan, False, 'safe'),
                                                                        (math.radians(100.0), False, 'safe')]
        plan += [(0.1, False, 'safe')] * (RESUME - 1) + [(0.1, False, 'blend')] * 5 + [(0.1, False, 'run')] * 10
        stamps = []
        for k, (angle, fault, _) in enumerate(plan):
            msg = EncoderReading(angle=angle, fault=fault)
            ns = 10**9 + k * int(T * 1e9)
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 10**9)
            stamps.append(ns)
            pub.publish(msg)
            end = time.monotonic() + 10.0                  # in order: wait for the reply to each sample
            resend = time.monotonic() + 0.3
            while ns not in replies and time.monotonic() < end:
                ex.spin_once(timeout_sec=0.02)
                if k == 0 and time.monotonic() > resend:   # its publisher may not have matched us yet:
                    pub.publish(msg)                       # the first sample again (same stamp, same answer)
                    resend = time.monotonic() + 0.3
            assert ns in replies, f'no reply to sample {k}; see {excitation.log}'
        nodes.stop(excitation)
    finally:      # on a failure, the excitation is stopped by the nodes fixture
        if node is not None:
            node.destroy_node()

    signal = Excitation(offset=0.0, amplitudes=tuple(math.radians(a) for a in (4.0, 3.0, 2.0)),
                        frequencies=(0.2, 0.7, 1.4), phases=tuple(math.radians(p) for p in (0.0, 60.0, 150.0)),
                        duration=20.0, ramp=0.0)
    safe = math.radians(SAFE_DEG)
    blend = []
    for k, ((_, _, want), ns) in enumerate(zip(plan, stamps)):
        msg, phi_signal = replies[ns], signal.phi(k * T)   # the excitation clock runs through the hold
        if want == 'safe':
            assert msg.phi == pytest.approx(safe) and math.isnan(msg.xi), (k, msg)
        elif want == 'run':
            assert msg.phi == pytest.approx(phi_signal, abs=1e-9) and not math.isnan(msg.xi), (k, msg)
        else:
            assert not math.isnan(msg.xi), (k, msg)
            blend.append((msg.phi - safe) / (phi_signal - safe))
    assert blend[0] == pytest.approx(0.0) and all(0.0 < w < 1.0 for w in blend[1:])
    assert blend == sorted(blend)
    assert 'holding phi = -3 deg' in excitation.log.read_text()
