"""hw_bridge node (installed executable) against the emulator executable, over DDS.

Lifecycle transitions, the services, the watchdog, e-stop, encoder faults seen from
ROS, /diagnostics, invalid configuration, and SIGINT while active.  The servo is
observed at the device (the emulator's state file: the pulse it receives).  The processes
are started and stopped by the ``nodes`` fixture (wdm_ros.supervisor).
"""

import math
import os
import time

import pytest
import rclpy
from ament_index_python.packages import get_package_share_directory
from diagnostic_msgs.msg import DiagnosticArray
from hw_harness import read_state, request_fault, start_emulator
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from rclpy.executors import SingleThreadedExecutor
from std_srvs.srv import Trigger

from wdm_msgs.msg import EncoderReading, WingAngle, WingCommand
from wdm_msgs.srv import SetZero
from wdm_ros import topics
from wdm_ros.supervisor import InGraph
from wdm_ros.time import stamp_to_ns

DEG = math.pi / 180.0
NEUTRAL = 1500.0
US_PER_RAD = 636.62


@pytest.fixture
def ros(nodes):
    ctx = rclpy.Context()            # our own context (independent of other tests), on the nodes' domain
    rclpy.init(context=ctx, domain_id=nodes.domain_id)
    yield ctx
    rclpy.shutdown(context=ctx)


class Probe:
    """The test's side of DDS: subscribes, publishes commands, calls services."""

    def __init__(self, ctx):
        self.node = rclpy.create_node('hw_probe', context=ctx)
        self.enc, self.diag, self.wing = [], [], []
        self.enc_after_ns = 0            # encoder readings stamped before this (system clock ns) are dropped
        self.node.create_subscription(EncoderReading, topics.ENCODER, self._on_enc, topics.rig_qos())
        self.node.create_subscription(WingAngle, topics.WING_ANGLE, lambda m: self.wing.append(m), topics.rig_qos())
        self.node.create_subscription(DiagnosticArray, '/diagnostics', lambda m: self.diag.append(m), 10)
        self.cmd_pub = self.node.create_publisher(WingCommand, topics.WING_CMD, topics.rig_qos())
        self.clients = {name: self.node.create_client(t, f'/hw_bridge/{name}') for name, t in (
            ('get_state', GetState), ('change_state', ChangeState), ('e_stop', Trigger),
            ('reset_estop', Trigger), ('set_zero', SetZero))}
        self.ex = SingleThreadedExecutor(context=ctx)
        self.ex.add_node(self.node)

    def _on_enc(self, msg):
        if stamp_to_ns(msg.header.stamp) >= self.enc_after_ns:
            self.enc.append(msg)

    def clear_enc(self):
        """Forget the readings so far, and any still on their way (a loaded host delivers them late): from
        now on only readings stamped (sampled) after this call."""
        self.enc_after_ns = time.time_ns()
        self.enc.clear()

    def spin(self, seconds, phi=None, rate=61.0):
        """Spin ``seconds``; with ``phi`` (rad, or a function of the monotonic time), publish commands at
        ``rate`` Hz on a fixed schedule: a late wake-up (a loaded host) is made up, not a lower rate."""
        t_end = time.monotonic() + seconds
        next_cmd = time.monotonic()
        while time.monotonic() < t_end:
            while phi is not None and time.monotonic() >= next_cmd:
                msg = WingCommand(phi=phi(time.monotonic()) if callable(phi) else phi)
                msg.header.stamp = self.node.get_clock().now().to_msg()
                self.cmd_pub.publish(msg)
                next_cmd += 1.0 / rate
            self.ex.spin_once(timeout_sec=0.002)

    def until(self, pred, timeout, phi=None):
        t_end = time.monotonic() + timeout
        while time.monotonic() < t_end:
            self.spin(0.05, phi)
            if pred():
                return True
        return False

    def call(self, name, req, timeout=10.0):
        client = self.clients[name]
        assert client.wait_for_service(timeout_sec=timeout), name
        fut = client.call_async(req)
        self.ex.spin_until_future_complete(fut, timeout_sec=timeout)
        assert fut.done(), name
        return fut.result()

    def state(self):
        return self.call('get_state', GetState.Request()).current_state.label

    def transition(self, tid):
        req = ChangeState.Request()
        req.transition.id = tid
        return self.call('change_state', req).success

    def diag_value(self, status_name, key, after_ns=0):
        """The newest received value of ``key`` in status ``status_name``, from a report stamped at or after
        ``after_ns`` (system clock ns; a loaded host delivers older reports late), or None."""
        for arr in reversed(self.diag):
            if stamp_to_ns(arr.header.stamp) < after_ns:
                continue
            for s in arr.status:
                if s.name == status_name:
                    for kv in s.values:
                        if kv.key == key:
                            return kv.value
        return None

    def close(self):
        self.ex.remove_node(self.node)
        self.node.destroy_node()


@pytest.fixture
def rig(tmp_path, ros, nodes):
    """start(mode, emu_args, params) -> (emulator info, bridge Proc): the emulator (ready: its emulator.json),
    then hw_bridge (ready: in the graph; it does not announce); both stopped by ``nodes`` after the test."""
    probe = Probe(ros)

    def start(mode='serial', emu_args=(), params=()):
        _, info = start_emulator(nodes, mode, tmp_path, emu_args)
        dev = ['-p', f'serial_port:={info["serial_port"]}'] if mode == 'serial' else \
            ['-p', 'backend:=sysfs', '-p', f'sysfs_root:={info["sysfs_root"]}',
             '-p', 'max_pitch_rate_deg_s:=3000.0']       # an emulator stall looks like a jump otherwise
        # 0.5 s stale limit: the Python emulator can stall > 0.1 s when processes start on this machine
        bridge = nodes.start('bridge', 'wdm_hw_bridge', 'hw_bridge',
                             ['--ros-args', *dev, '-p', 'encoder_stale_s:=0.5', '-p', 'link_timeout_s:=1.0',
                              '-p', 'board_failsafe_timeout_s:=1.0', *params], ready=InGraph('hw_bridge'))
        return info, bridge

    yield start, probe
    probe.close()


def pulse_of(phi):
    return NEUTRAL + US_PER_RAD * phi


def test_lifecycle_watchdog_estop_and_release(rig, nodes):
    start, probe = rig
    info, bridge = start('serial')
    assert probe.state() == 'unconfigured'
    probe.spin(0.3)
    assert probe.enc == []                                              # nothing before configure
    assert probe.transition(Transition.TRANSITION_CONFIGURE)
    assert probe.until(lambda: len(probe.enc) > 20, 5.0)
    assert probe.state() == 'inactive'
    # commands are ignored while inactive: the board gets no pulses
    probe.spin(0.3, phi=-10 * DEG)
    assert read_state(info)['pulse_us'] is None
    # zero against the (virtual) inclinometer
    incl = float(open(info['inclinometer']).read())
    res = probe.call('set_zero', SetZero.Request(reference_angle=incl * DEG))
    assert res.success, res.message
    probe.clear_enc()
    probe.spin(0.2)
    assert probe.enc[-1].angle == pytest.approx(incl * DEG, abs=0.3 * DEG)
    assert probe.enc[-1].counts_per_rev == 2048
    # activate: the servo follows the commands
    assert probe.transition(Transition.TRANSITION_ACTIVATE)
    assert probe.state() == 'active'
    assert probe.until(lambda: read_state(info).get('pulse_us') == round(pulse_of(-10 * DEG)), 3.0,
                       phi=-10 * DEG)
    # the angle follows the physical rig (the rig's angle now lies among the newest readings)
    probe.spin(1.5, phi=-10 * DEG)
    theta = read_state(info)['theta_deg'] * DEG
    recent = [m.angle for m in probe.enc[-75:]]                        # the last 0.3 s of samples
    assert min(recent) - 0.5 * DEG <= theta <= max(recent) + 0.5 * DEG
    # watchdog: commands stop -> back to neutral within a few periods
    t0 = time.monotonic()
    assert probe.until(lambda: read_state(info).get('pulse_us') == NEUTRAL, 2.0)
    assert time.monotonic() - t0 < 0.5
    assert probe.until(lambda: probe.diag_value('hw_bridge: servo', 'watchdog_tripped') == 'True', 3.0)
    # e-stop latches: commands refused until reset
    assert probe.call('e_stop', Trigger.Request()).success
    probe.spin(0.5, phi=15 * DEG)
    assert read_state(info)['pulse_us'] == NEUTRAL
    assert probe.until(lambda: probe.diag_value('hw_bridge: servo', 'estop_latched') == 'True', 3.0)
    res = probe.call('reset_estop', Trigger.Request())
    assert res.success, res.message
    assert probe.until(lambda: read_state(info).get('pulse_us') == round(pulse_of(15 * DEG)), 3.0,
                       phi=15 * DEG)
    # diagnostics carry rates and counts: a report whose window (1 s, diagnostics_rate_hz) lies in these commands
    fresh = time.time_ns() + 1_000_000_000
    probe.spin(1.2, phi=15 * DEG)
    assert probe.until(lambda: probe.diag_value('hw_bridge: servo', 'command_rate_hz', fresh) is not None, 5.0,
                       phi=15 * DEG)
    assert 150.0 < float(probe.diag_value('hw_bridge: encoder', 'rate_hz', fresh)) < 300.0
    assert 40.0 < float(probe.diag_value('hw_bridge: servo', 'command_rate_hz', fresh)) < 70.0
    assert probe.diag_value('hw_bridge: encoder', 'frame_errors', fresh) == '0'
    # deactivate: to safe, then the pulses stop; the encoder keeps publishing
    assert probe.transition(Transition.TRANSITION_DEACTIVATE)
    assert read_state(info)['pulse_us'] in (NEUTRAL, None)
    assert probe.until(lambda: read_state(info).get('pulse_us') is None, 2.0)
    probe.clear_enc()
    probe.spin(0.3)
    assert len(probe.enc) > 20
    # cleanup closes the port (an e-stop latched now survives it); shutdown finalizes; SIGINT ends cleanly
    assert probe.call('e_stop', Trigger.Request()).success
    assert probe.transition(Transition.TRANSITION_CLEANUP)
    probe.clear_enc()
    probe.spin(0.3)
    assert probe.enc == [] and probe.state() == 'unconfigured'
    # configure again (the port reopens), then shut down from inactive
    assert probe.transition(Transition.TRANSITION_CONFIGURE)
    assert probe.until(lambda: len(probe.enc) > 20, 5.0)
    assert all(m.fault for m in probe.enc)                          # e-stop latched: samples marked fault
    probe.diag.clear()
    assert probe.until(lambda: probe.diag_value('hw_bridge: servo', 'estop_latched') == 'True', 3.0)
    assert probe.transition(Transition.TRANSITION_INACTIVE_SHUTDOWN)
    assert probe.state() == 'finalized'
    probe.clear_enc()
    probe.spin(0.3)
    assert probe.enc == []
    assert nodes.stop(bridge) == 0


def test_require_zero_and_encoder_fault_from_ros(rig):
    start, probe = rig
    info, bridge = start('serial', params=['-p', 'autostart:=true', '-p', 'reconnect_period_s:=0.2'])
    assert probe.until(lambda: len(probe.enc) > 10, 8.0)
    assert probe.until(lambda: probe.state() == 'active', 3.0)
    # not zeroed: closed-loop commands refused, servo held at neutral
    probe.spin(0.5, phi=-10 * DEG)
    assert read_state(info)['pulse_us'] == NEUTRAL
    assert probe.until(lambda: probe.diag_value('hw_bridge: servo', 'refused_not_zeroed') is not None, 3.0)
    res = probe.call('set_zero', SetZero.Request(reference_angle=float(open(info['inclinometer']).read()) * DEG))
    assert res.success, res.message
    assert probe.until(lambda: read_state(info).get('pulse_us') == round(pulse_of(-10 * DEG)), 3.0, phi=-10 * DEG)
    # the board is unplugged: encoder topic stops, servo safe (board failsafe + host), fault reported
    request_fault(info, 'disconnect 0.6')
    assert probe.until(lambda: probe.diag_value('hw_bridge: encoder', 'fault') not in (None, ''), 4.0,
                       phi=-10 * DEG)
    probe.clear_enc()
    probe.spin(1.5, phi=-10 * DEG)                          # reconnected by now, still latched
    assert probe.enc and all(m.fault for m in probe.enc)   # published, marked fault
    assert read_state(info)['pulse_us'] == NEUTRAL
    assert 'device lost' in probe.diag_value('hw_bridge: encoder', 'fault')
    # reset clears the latch; the board restarted, so the zero is gone and commands stay refused
    res = probe.call('reset_estop', Trigger.Request())
    assert res.success and 'not zeroed' in res.message, res.message
    assert probe.until(lambda: len(probe.enc) > 10 and not probe.enc[-1].fault, 3.0)
    probe.spin(0.5, phi=-10 * DEG)
    assert read_state(info)['pulse_us'] == NEUTRAL


def test_sysfs_frozen_encoder_and_sigint_release(rig, nodes):
    start, probe = rig
    info, bridge = start('sysfs', emu_args=['--wing'],
                         params=['-p', 'autostart:=true', '-p', 'require_zero:=false',
                                 '-p', 'frozen_phi_range_deg:=8.0', '-p', 'safe_hold_s:=0.5',
                                 '-p', 'wing_counter_count:=count1'])
    assert probe.until(lambda: probe.state() == 'active' and len(probe.enc) > 10, 8.0)
    assert probe.until(lambda: len(probe.wing) > 10, 2.0)                       # /wdm/wing_angle too
    duty_file = os.path.join(info['sysfs_root'], 'class/pwm/pwmchip0/pwm0/duty_cycle')
    enable = os.path.join(info['sysfs_root'], 'class/pwm/pwmchip0/pwm0/enable')

    def duty():
        for _ in range(20):              # the bridge rewrites the file: an empty read is mid-write
            text = open(duty_file).read()
            if text:
                return int(text)
            time.sleep(0.002)
        raise AssertionError('duty_cycle stays empty')

    wave = lambda t: 12 * DEG * math.sin(2 * math.pi * 1.0 * t)   # noqa: E731
    probe.spin(0.8, phi=wave)
    assert open(enable).read() == '1' and duty() != 1500000
    probe.spin(0.4, phi=5 * DEG)                                                # hold: the wing settles
    assert probe.wing[-1].phi == pytest.approx(5 * DEG, abs=1 * DEG)
    assert read_state(info)['phi_deg'] == pytest.approx(5.0, abs=1.0)
    request_fault(info, 'freeze 0')
    assert probe.until(lambda: 'frozen' in (probe.diag_value('hw_bridge: encoder', 'fault') or ''), 5.0, phi=wave)
    probe.clear_enc()
    probe.spin(0.4, phi=wave)
    assert probe.enc and all(m.fault for m in probe.enc) and duty() == 1500000
    request_fault(info, 'clear')
    probe.spin(0.2)
    assert probe.call('reset_estop', Trigger.Request()).success
    assert probe.until(lambda: duty() != 1500000, 3.0, phi=wave)
    # SIGINT while active: safe pulse, held, then disabled, exit 0
    assert nodes.stop(bridge) == 0
    time.sleep(0.2)
    log = read_state(info)['pulse_log']
    assert log[-1][1] is None and log[-2][1] == NEUTRAL            # safe pulse, then released
    assert log[-1][0] - log[-2][0] >= 0.5 - 0.05                   # held for safe_hold_s
    assert not os.path.exists(duty_file)                                # and the channel unexported


def test_error_transition_drives_safe_releases_and_closes(rig, nodes):
    """The encoder device goes away while active: deactivate fails with ERROR, on_error holds the servo
    safe for safe_hold_s, switches the pulses off and closes the devices; the node ends unconfigured."""
    start, probe = rig
    info, bridge = start('sysfs', params=['-p', 'autostart:=true', '-p', 'require_zero:=false',
                                          '-p', 'safe_hold_s:=0.8'])
    assert probe.until(lambda: probe.state() == 'active' and len(probe.enc) > 10, 8.0)
    duty_file = os.path.join(info['sysfs_root'], 'class/pwm/pwmchip0/pwm0/duty_cycle')
    commanded = pulse_of(10 * DEG)

    def at_commanded(pulse):
        return pulse is not None and abs(pulse - commanded) < 1.0

    assert probe.until(lambda: at_commanded(read_state(info).get('pulse_us')), 3.0, phi=10 * DEG)
    request_fault(info, 'disconnect 60')                     # the counter's count file disappears
    assert probe.until(lambda: probe.diag_value('hw_bridge: encoder', 'fault') not in (None, ''), 4.0,
                       phi=10 * DEG)
    assert probe.until(lambda: read_state(info).get('pulse_us') == NEUTRAL, 2.0)   # output still on, at safe
    t_request = read_state(info)['t']                        # emulator time (s) at or before the request
    t0 = time.monotonic()
    assert not probe.transition(Transition.TRANSITION_DEACTIVATE)
    took = time.monotonic() - t0
    assert probe.state() == 'unconfigured'                   # on_error returned SUCCESS
    assert took >= 0.8 - 0.05                                # on_error held the safe pulse before releasing
    time.sleep(0.1)
    log = read_state(info)['pulse_log']
    assert any(at_commanded(p) for t, p in log if t < t_request)           # it followed the command
    after = [(t, p) for t, p in log if t > t_request]
    assert after and after[-1][1] is None and log[-2][1] == NEUTRAL         # safe, then released
    assert all(p in (NEUTRAL, None) for t, p in after)
    assert after[-1][0] >= t_request + 0.8 - 0.05            # released only after safe_hold_s at safe
    assert not os.path.exists(duty_file)                     # devices closed: the PWM channel unexported
    probe.spin(0.5, phi=10 * DEG)                            # commands no longer reach the servo
    assert read_state(info)['pulse_us'] is None
    assert nodes.stop(bridge) == 0
    text = bridge.log.read_text()
    assert 'deactivate failed, encoder device: counter read failed' in text
    assert 'error processing (from active): servo safe, released, devices closed' in text


def test_invalid_configuration_refuses_to_start(nodes):
    bad = nodes.start('bad_neutral', 'wdm_hw_bridge', 'hw_bridge',
                      ['--ros-args', '-p', 'servo_min_us:=1600.0', '-p', 'servo_neutral_us:=1500.0'])
    assert nodes.wait_exit(bad, timeout=30, watch_others=False) == 2
    assert 'servo_neutral_us' in bad.tail()
    bad = nodes.start('bad_backend', 'wdm_hw_bridge', 'hw_bridge', ['--ros-args', '-p', 'backend:=can'])
    assert nodes.wait_exit(bad, timeout=30, watch_others=False) == 2 and "'backend'" in bad.tail()


def test_configure_fails_cleanly_without_the_device(tmp_path, ros, nodes):
    bridge = nodes.start('bridge', 'wdm_hw_bridge', 'hw_bridge', ['--ros-args', '-p', f'serial_port:={tmp_path}/none'],
                         ready=InGraph('hw_bridge'))
    probe = Probe(ros)
    try:
        assert probe.state() == 'unconfigured'
        assert not probe.transition(Transition.TRANSITION_CONFIGURE)
        assert probe.state() == 'unconfigured'
    finally:
        probe.close()
        assert nodes.stop(bridge) == 0
    assert 'serial_port' in bridge.log.read_text()


def test_run_emulated_script_and_ctl(tmp_path, ros, nodes):
    """The shell path experiment.sh uses: run_emulated.sh --detach, hw_bridge_ctl, run_emulated.sh stop."""
    script = os.path.join(get_package_share_directory('wdm_hw_bridge'), 'scripts', 'run_emulated.sh')
    root = str(tmp_path / 'emu')

    def one_shot(name, cmd, timeout):
        """Run ``cmd`` (a command, or hw_bridge_ctl's arguments) in ``nodes`` to its end: (exit code,
        its output: stdout and stderr)."""
        proc = nodes.start_cmd(name, cmd, expect_exit=True) if cmd[0] == 'bash' else \
            nodes.start(name, 'wdm_hw_bridge', 'hw_bridge_ctl', cmd, expect_exit=True)
        return nodes.wait_exit(proc, timeout), proc.log.read_text()

    code, out = one_shot('run_emulated', ['bash', script, 'serial', '--root', root, '--detach'], 60)
    try:
        assert code == 0, out
        assert 'run_emulated: ready mode=serial' in out
        code, state = one_shot('ctl_state', ['state'], 30)
        assert state.strip() == 'active'
        info = {'state': os.path.join(root, 'state.json')}
        assert read_state(info)['pulse_us'] == NEUTRAL                      # active, no commands: neutral
        code, estop = one_shot('ctl_estop', ['estop'], 30)
        assert code == 0 and 'e-stop latched' in estop
    finally:
        stopped, out = one_shot('run_emulated_stop', ['bash', script, 'stop', root], 60)
    assert stopped == 0, out
    time.sleep(0.2)
    log = read_state(info)['pulse_log']
    assert log[-1][1] is None and log[-2][1] == NEUTRAL                    # released through neutral
