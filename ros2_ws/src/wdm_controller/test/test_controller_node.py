"""The adaptive_controller node as a process: refuses bad configs, holds a safe command without samples,
services (disable adaptation, reset, save to YAML), warm start from the saved file, estimates topics."""
import math
import time
from pathlib import Path

import pytest
import yaml

pytest.importorskip('rclpy')
from wdm_ros.supervisor import Announced  # noqa: E402

CFG = Path(__file__).resolve().parents[1] / 'config' / 'adaptive_controller.yaml'


@pytest.mark.parametrize('override,param', [('kd:=6.0', 'kd'), ('trigger:=often', 'trigger'),
                                            ('known_terms:=no_such_table', 'known_terms'),
                                            ('trajectory:=loop', 'trajectory'), ('safe_phi_deg:=80.0', 'safe_phi_deg'),
                                            # the old name of beta_initial
                                            ('beta0:=[0.0,0.0,0.0,0.0]', "beta0' was renamed 'beta_initial")])
def test_invalid_config_refuses_to_start_naming_the_parameter(nodes, override, param):
    proc = nodes.start('controller', 'wdm_controller', 'adaptive_controller',
                       ['--ros-args', '--params-file', CFG, '-p', override], expect_exit=True)
    assert nodes.wait_exit(proc, 60) == 2, proc.tail()
    assert f"'{param}" in proc.log.read_text(), proc.tail()


@pytest.fixture()
def ros_node(nodes):
    """A test node on the supervisor's domain, and the supervisor."""
    import rclpy
    rclpy.init(domain_id=nodes.domain_id)
    node = rclpy.create_node('test_controller_node')
    try:
        yield node, nodes
    finally:
        node.destroy_node()
        rclpy.shutdown()


def _spin_until(node, cond, timeout):
    import rclpy
    end = time.monotonic() + timeout
    while time.monotonic() < end and not cond():
        rclpy.spin_once(node, timeout_sec=0.05)
    return cond()


def _call(node, client, request, timeout=10.0):
    import rclpy
    assert client.wait_for_service(timeout_sec=timeout)
    fut = client.call_async(request)
    rclpy.spin_until_future_complete(node, fut, timeout_sec=timeout)
    assert fut.done()
    return fut.result()


def test_stale_hold_services_and_warm_start(ros_node, tmp_path):
    from std_msgs.msg import Float64MultiArray
    from std_srvs.srv import SetBool, Trigger

    from wdm_msgs.msg import EncoderReading, ParameterEstimates, WingCommand
    from wdm_msgs.srv import SaveEstimates
    from wdm_ros import topics
    node, nodes = ros_node
    est_file = tmp_path / 'est.yaml'
    est_file.write_text('beta: [0.1, 0.2, 0.3, 0.4]\ninertia_ratio: 1.25\n')
    ctl = nodes.start('controller', 'wdm_controller', 'adaptive_controller',
                      ['--ros-args', '--params-file', CFG, '-p', 'safe_phi_deg:=3.0',
                       '-p', f'estimates_file:={est_file}'], ready=Announced())
    cmds, arrays, ests = [], [], []
    node.create_subscription(WingCommand, topics.WING_CMD, cmds.append, topics.rig_qos())
    node.create_subscription(Float64MultiArray, topics.ESTIMATES_ARRAY, arrays.append, topics.estimates_qos())
    node.create_subscription(ParameterEstimates, topics.ESTIMATES, ests.append, topics.estimates_qos())
    # no encoder at all: the safe command, flagged
    assert _spin_until(node, lambda: len(cmds) >= 10 and arrays, 20.0)
    assert all(c.phi == pytest.approx(math.radians(3.0)) for c in cmds[-5:])
    labels = arrays[-1].layout.dim[0].label.split(',')
    last = dict(zip(labels, arrays[-1].data))
    assert last['holding_safe'] == 1.0 and math.isinf(last['sample_age'])
    # warm start: the estimates from the file
    assert ests[-1].beta.tolist() == pytest.approx([0.1, 0.2, 0.3, 0.4])
    # the estimates name their basis (wdm_core.basis); the array labels are beta_<name>
    assert list(ests[-1].basis_names) == ['gravity', 'stiffness', 'damping', 'stiffness_nl']
    assert labels[:5] == ['beta_gravity', 'beta_stiffness', 'beta_damping', 'beta_stiffness_nl', 'inertia_ratio']
    assert ests[-1].inertia_ratio == pytest.approx(1.25)
    # fresh samples: control resumes (phi no longer the safe value), flag cleared
    pub = node.create_publisher(EncoderReading, topics.ENCODER, topics.rig_qos())
    nodes.wait_ready(ctl, Announced({topics.ENCODER: 1}))     # its encoder subscription has matched ours

    def feed():
        msg = EncoderReading(angle=math.radians(10.0), counts=57, counts_per_rev=2048)
        msg.header.stamp = node.get_clock().now().to_msg()
        pub.publish(msg)

    def controlling():
        return (cmds[-1].phi != pytest.approx(math.radians(3.0))
                and dict(zip(labels, arrays[-1].data))['holding_safe'] == 0.0)
    # at least 3 s, and on until the controller is seen in control: under load a gap in this loop's
    # samples (the test process not scheduled) is a real stale hold, and resuming takes resume_samples
    n0 = len(cmds)
    t0 = time.monotonic()
    while time.monotonic() < t0 + 20.0 and not (time.monotonic() > t0 + 3.0 and controlling()):
        feed()
        _spin_until(node, lambda: False, 0.016)
    assert len(cmds) > n0 + 20
    assert cmds[-1].phi != pytest.approx(math.radians(3.0))
    assert dict(zip(labels, arrays[-1].data))['holding_safe'] == 0.0
    # services
    r = _call(node, node.create_client(SetBool, '/adaptive_controller/set_adaptation'), SetBool.Request(data=False))
    assert r.success
    assert _spin_until(node, lambda: not ests[-1].adapting, 5.0)
    r = _call(node, node.create_client(Trigger, '/adaptive_controller/reset_estimates'), Trigger.Request())
    assert r.success
    assert _spin_until(node, lambda: list(ests[-1].beta) == [0.0] * 4 and ests[-1].inertia_ratio == 1.0, 5.0)
    out = tmp_path / 'saved.yaml'
    r = _call(node, node.create_client(SaveEstimates, '/adaptive_controller/save_estimates'),
              SaveEstimates.Request(path=str(out)))
    assert r.success and r.path == str(out)
    saved = yaml.safe_load(out.read_text())
    assert saved['beta'] == [0.0] * 4 and saved['inertia_ratio'] == 1.0
    assert nodes.stop(ctl) == 0, ctl.tail()
