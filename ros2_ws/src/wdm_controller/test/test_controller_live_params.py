"""Live parameters of the adaptive_controller process, set over DDS with the parameter services: a valid set
takes effect at the next step (seen in /wdm/controller_state and /wdm/estimates), an invalid one is refused
with the reason and changes nothing, a read-only one is refused with "read-only: restart the node ...".

The test is the plant: it publishes the encoder samples itself (trigger 'sample'), so it knows exactly which
step follows a set call."""
import math
import time
from pathlib import Path

import pytest

pytest.importorskip('rclpy')
from wdm_ros.supervisor import Announced  # noqa: E402

CFG = Path(__file__).resolve().parents[1] / 'config' / 'adaptive_controller.yaml'
T_STEP = 1.0 / 61.03


@pytest.fixture()
def rig(nodes):
    """The controller process (trigger 'sample') and a test node publishing samples and reading its topics."""
    import rclpy

    from wdm_msgs.msg import ControllerState, EncoderReading, ParameterEstimates
    from wdm_ros import topics
    from wdm_ros.time import stamp_to_ns
    rclpy.init(domain_id=nodes.domain_id)
    node = rclpy.create_node('test_live_params')
    states, ests = {}, {}
    node.create_subscription(ControllerState, topics.CONTROLLER_STATE,
                             lambda m: states.__setitem__(stamp_to_ns(m.header.stamp), m), topics.rig_qos())
    node.create_subscription(ParameterEstimates, topics.ESTIMATES,
                             lambda m: ests.__setitem__(stamp_to_ns(m.header.stamp), m), topics.estimates_qos())
    pub = node.create_publisher(EncoderReading, topics.ENCODER, topics.rig_qos())

    def spin_until(cond, timeout=20.0):
        end = time.monotonic() + timeout
        while time.monotonic() < end and not cond():
            rclpy.spin_once(node, timeout_sec=0.05)
        return cond()

    def publish(ns):
        msg = EncoderReading(angle=math.radians(10.0), counts=57, counts_per_rev=2048)
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 10**9)
        pub.publish(msg)

    def step(t):
        """Publish the sample stamped t (s) at 10 deg; the (state, estimates) of that step."""
        ns = int(round(t * 1e9))
        publish(ns)
        assert spin_until(lambda: ns in states and ns in ests), f'no step at t = {t} s'
        return states[ns], ests[ns]

    try:
        nodes.start('controller', 'wdm_controller', 'adaptive_controller',
                    ['--ros-args', '--params-file', CFG, '-p', 'trigger:=sample'],
                    ready=Announced({topics.ENCODER: 1}))      # its encoder subscription has matched ours
        # until our subscriptions have matched, outputs are lost (volatile): new samples until one answers
        k = 0
        while not (states and ests):
            publish(int(round(k * T_STEP * 1e9)))
            spin_until(lambda: bool(states and ests), 0.3)
            k += 1
            assert k < 200, 'no output from the controller'
        yield node, step, spin_until, k
    finally:      # the controller: stopped by the nodes fixture
        node.destroy_node()
        rclpy.shutdown()


def test_live_parameters_take_effect_at_the_next_step_and_others_are_refused(rig):
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    from wdm_core.trajectory import Trajectory
    node, step, spin_until, k0 = rig
    client = AsyncParameterClient(node, 'adaptive_controller')
    assert client.wait_for_services(timeout_sec=20.0)

    def call(future):
        assert spin_until(future.done, 20.0)
        return future.result()

    def set_one(name, value):
        result = call(client.set_parameters([Parameter(name, value=value)])).results[0]
        return result.successful, result.reason

    T = T_STEP   # noqa: N806 - the paper's symbol for the period
    steps = [step((k0 + k) * T) for k in range(6)]
    st, est = steps[-1]
    assert st.e1 == pytest.approx(st.e_dot + 8.0 * st.e, abs=1e-12)          # ke = 8 from the params file
    assert est.adapting and not est.in_deadband and list(steps[-2][1].beta) != list(est.beta)
    # gains: ke (with kd, atomically), then g1 = 0 freezes beta from the next step on
    ok = call(client.set_parameters_atomically([Parameter('kd', value=6.0), Parameter('ke', value=4.0)]))
    assert ok.result.successful, ok.result.reason
    st, est = step((k0 + 6) * T)
    assert st.e1 == pytest.approx(st.e_dot + 4.0 * st.e, abs=1e-12)
    assert set_one('g1', 0.0) == (True, '')
    _, est7 = step((k0 + 7) * T)
    _, est8 = step((k0 + 8) * T)
    assert list(est8.beta) == list(est7.beta)            # g1 = 0 from step 7: no beta update
    # an invalid set (SPR: kd = 6 < ke = 7) is refused with the reason and nothing changes
    ok, reason = set_one('ke', 7.0)
    assert not ok and 'SPR condition violated' in reason and 'kd = 6 < ke = 7' in reason, reason
    st, _ = step((k0 + 9) * T)
    assert st.e1 == pytest.approx(st.e_dot + 4.0 * st.e, abs=1e-12)
    got = call(client.get_parameters(['ke'])).values[0].double_value
    assert got == 4.0
    ok, reason = set_one('kp', -1.0)                     # outside the declared range
    assert not ok and reason, reason
    # read-only: refused, saying what to do
    assert set_one('rate_hz', 100.0) == (False, 'read-only: restart the node to change rate_hz')
    assert set_one('known_terms', 'table1') == (False, 'read-only: restart the node to change known_terms')
    # deadband and adapt
    assert set_one('deadband_deg', 10.0) == (True, '')   # |e| = 5 deg is now inside it
    _, est = step((k0 + 10) * T)
    assert est.in_deadband
    assert set_one('adapt', False) == (True, '')
    _, est = step((k0 + 11) * T)
    assert not est.adapting
    # the trajectory preset changes at the next maneuver start, not within the running one
    assert set_one('trajectory', 'high_rate') == (True, '')
    baseline, high_rate = Trajectory.preset('baseline'), Trajectory.preset('high_rate')
    st, _ = step(10.0)                                   # still maneuver 0
    assert st.theta_d == pytest.approx(baseline.evaluate(10.0)[0], abs=1e-12)
    assert abs(baseline.evaluate(10.0)[0] - high_rate.evaluate(10.0)[0]) > 1e-3
    st, _ = step(20.5)                                   # maneuver 1: the new preset
    assert st.maneuver_cycle == 1
    assert st.theta_d == pytest.approx(high_rate.evaluate(20.5)[0], abs=1e-12)
    assert abs(baseline.evaluate(20.5)[0] - high_rate.evaluate(20.5)[0]) > 1e-3
    ok, reason = set_one('trajectory', 'loop')
    assert not ok and "must be one of 'baseline', 'high_rate', 'large_high_rate'" in reason
