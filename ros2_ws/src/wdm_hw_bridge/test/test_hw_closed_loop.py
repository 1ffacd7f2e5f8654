"""The whole loop in real time: emulated rig (serial board on a pty, the core's plant with the
delta wing) -> hw_bridge -> adaptive_controller (timer trigger, delta_adaptive) -> hw_bridge ->
emulated rig, for one maneuver of the paper (16.7 s).  The tracking error through the bridge is
compared with the headless lockstep batch run of the same experiment (wdm_core.batch).  The processes
are started and stopped by the ``nodes`` fixture (wdm_ros.supervisor).

Where SCHED_FIFO is permitted, the rig runs as in test_hw_fault_resume.py: the emulated hardware ahead of the
host (``--priority high``), the bridge and the controller at SCHED_FIFO 15 and 10 (the supervisor's
``realtime_priority``), as a rig computer shared with other work runs them; otherwise at normal priority,
where a loaded host can starve the 61 Hz loop (the run is then repeated once, see ``disturbed``)."""

import math
import time

import pytest
import rclpy
from hw_harness import read_state, start_emulator
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState
from rclpy.executors import SingleThreadedExecutor

from wdm_msgs.msg import ControllerState
from wdm_msgs.srv import SetZero
from wdm_ros import topics
from wdm_ros.supervisor import Announced, InGraph, find_executable, realtime_permitted

PERIOD = 16.7          # s, one maneuver
WINDOW = (4.0, PERIOD)  # s of controller time: after the initial hold's transient

try:
    CONTROLLER = find_executable('wdm_controller', 'adaptive_controller')
    from wdm_experiments import catalog

    from wdm_core import batch
    CONFIGS = catalog.experiment_files('delta_adaptive')
except Exception as exc:   # noqa: BLE001 - the controller package is someone else's
    CONTROLLER = None
    SKIP_REASON = f'wdm_controller not installed: {exc}'


def rms(values):
    return math.sqrt(sum(v * v for v in values) / len(values))


def batch_reference():
    """RMS tracking error (rad) of the lockstep batch run over WINDOW, and the theta_d spread (rad)."""
    res = batch.run(batch.merged_params(CONFIGS, 'plant_sim'), batch.merged_params(CONFIGS, 'adaptive_controller'),
                    duration=PERIOD)
    rows = [r for r in res.rows if WINDOW[0] <= r['t'] < WINDOW[1]]
    mean = sum(r['theta_d'] for r in rows) / len(rows)
    return rms([r['e'] for r in rows]), rms([r['theta_d'] - mean for r in rows])


STALE_S = 0.5    # the bridge's encoder_stale_s here (the Python emulator can stall on this shared machine)
REALTIME = realtime_permitted()


def run_loop(nodes, root):
    """Emulator + bridge + controller (in ``nodes``, named after ``root``'s last part) for one maneuver;
    return (ControllerState list, emulator state, the bridge's log)."""
    tag = root.name
    ctx = rclpy.Context()            # our own context: independent of other packages' tests
    rclpy.init(context=ctx, domain_id=nodes.domain_id)
    node = rclpy.create_node('hw_loop_probe', context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    states = []
    node.create_subscription(ControllerState, topics.CONTROLLER_STATE, states.append, topics.rig_qos())

    def call(srv_type, name, req):
        client = node.create_client(srv_type, f'/hw_bridge/{name}')
        assert client.wait_for_service(timeout_sec=15.0), name
        fut = client.call_async(req)
        ex.spin_until_future_complete(fut, timeout_sec=10.0)
        return fut.result()

    procs = []
    try:
        emu, info = start_emulator(nodes, 'serial', root, ['--plant', 'experiment', '--test-model', 'delta_wing',
                                                           '--theta0-deg', '15.0',
                                                           *(['--priority', 'high'] if REALTIME else [])],
                                   name=f'{tag}_emulator')
        procs.append(emu)
        procs.append(nodes.start(f'{tag}_bridge', 'wdm_hw_bridge', 'hw_bridge',
                                 ['--ros-args', '-p', f'serial_port:={info["serial_port"]}',
                                  '-p', f'encoder_stale_s:={STALE_S}', '-p', 'link_timeout_s:=1.0'],
                                 ready=InGraph('hw_bridge'), realtime_priority=15 if REALTIME else None))
        procs.append(nodes.start(f'{tag}_controller', 'wdm_controller', 'adaptive_controller',
                                 ['--ros-args', '--params-file', CONFIGS[1], '--params-file', CONFIGS[2],
                                  '-p', 'trigger:=timer', '-p', 'use_sim_time:=false'], ready=Announced(),
                                 realtime_priority=10 if REALTIME else None))
        req = ChangeState.Request()
        req.transition.id = Transition.TRANSITION_CONFIGURE
        assert call(ChangeState, 'change_state', req).success
        incl = float(open(info['inclinometer']).read())
        assert call(SetZero, 'set_zero', SetZero.Request(reference_angle=math.radians(incl))).success
        req.transition.id = Transition.TRANSITION_ACTIVATE
        assert call(ChangeState, 'change_state', req).success
        t_end = time.monotonic() + 15.0                  # its first control step on fresh samples
        while time.monotonic() < t_end and not any(not math.isnan(s.xi) for s in states):
            ex.spin_once(timeout_sec=0.01)
        t_end = time.monotonic() + PERIOD + 3.0
        while time.monotonic() < t_end:
            ex.spin_once(timeout_sec=0.01)
            if states and states[-1].maneuver_cycle >= 1:
                break
        emu_state = read_state(info)
    finally:
        for proc in reversed(procs):        # controller, bridge, then the emulator (the device last)
            nodes.stop(proc)
        ex.remove_node(node)
        node.destroy_node()
        rclpy.shutdown(context=ctx)
    return states, emu_state, (nodes.log_dir / f'{tag}_bridge.log').read_text()


def disturbed(states, emu_state, bridge_log):
    """Why a run says nothing about tracking (the shared machine starved a process), or ''."""
    if emu_state.get('loop_gap_max_s', 0.0) > 0.1:
        return f"the emulator stalled {emu_state['loop_gap_max_s']:.3f} s"
    steps = [i for i, s in enumerate(states) if not math.isnan(s.xi)]
    if steps and any(math.isnan(s.xi) for s in states[steps[0]:]):
        return 'the controller held its safe command (no fresh encoder sample for 3 periods)'
    if 'encoder fault' in bridge_log:
        return 'the bridge latched an encoder fault: ' + bridge_log.split('encoder fault')[1].split('\n')[0]
    return ''


@pytest.mark.skipif(CONTROLLER is None, reason='wdm_controller not installed')
def test_closed_loop_through_the_bridge_tracks_the_maneuver(tmp_path, nodes):
    (tmp_path / 'a').mkdir()
    states, emu_state, log = run_loop(nodes, tmp_path / 'a')
    why = disturbed(states, emu_state, log)
    if why:
        # real time on a shared 2-core machine: a starved process breaks the loop (the bridge's and the
        # controller's safety then act, as they should); such a run says nothing about tracking: once more
        print(f'first run disturbed ({why}): running again')
        (tmp_path / 'b').mkdir()
        states, emu_state, log = run_loop(nodes, tmp_path / 'b')
        why = disturbed(states, emu_state, log)
        print(f'second run: {why or "undisturbed"}')
    steps = [s for s in states if not math.isnan(s.xi)]      # control steps (not safe holds)
    assert steps, f'no control step ({why or "undisturbed"})'
    t0 = steps[0].header.stamp.sec + steps[0].header.stamp.nanosec * 1e-9
    window = [s for s in steps if WINDOW[0] <= s.header.stamp.sec + s.header.stamp.nanosec * 1e-9 - t0 < WINDOW[1]
              and s.maneuver_cycle == 0]
    assert len(window) > 0.75 * 61.03 * (WINDOW[1] - WINDOW[0]), f'{len(window)} steps ({why or "undisturbed"})'
    err = rms([s.e for s in window])
    ref_err, spread = batch_reference()
    print(f'through the bridge: rms e = {math.degrees(err):.3f} deg over {len(window)} steps; '
          f'batch (lockstep, no bridge): {math.degrees(ref_err):.3f} deg; '
          f'theta_d spread {math.degrees(spread):.2f} deg')
    assert spread > math.radians(5.0)                                          # a real maneuver
    assert err < 0.3 * spread, why                                             # it tracks it
    assert err < 1.5 * ref_err + math.radians(0.5), why                        # about as well as without hardware
    assert math.isfinite(emu_state['theta_deg'])
