"""Two computers: the bridge and the emulated rig in one network namespace, the controller and the
recorder in another, joined by a veth pair (10.99.0.1/24 <-> 10.99.0.2/24, only these two ends).

Discovery across the link is opted in with ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET (multicast) and
unicast ROS_STATIC_PEERS (for networks without multicast; checked here with multicast switched off
on the veth).  The closed loop runs across the link; the encoder-to-command latency (sample taken at
the bridge -> command received back on the bridge's side) is printed; the link is then taken down
for 1 s: the servo goes safe within the bridge's watchdog time, the controller holds its safe command,
and every control step recorded before the cut is in the recorder's file; after the link returns the
controller leaves its safe hold and the bridge receives active commands again, after the resume protocol:
the estimator restarts (hold_reason 7), the ramp (resume_phase 2), then control; the estimates stay frozen
from the cut to the end of the ramp (the backlog the link delivers on its return feeds nothing).

Needs root (ip netns); skipped with the reason otherwise.  Each side's processes are started and stopped
by a supervisor of its own (wdm_ros.supervisor, the ``nodes`` fixture's environment and log directory with
the side's discovery settings), through ``ip netns exec``.
"""

import contextlib
import json
import math
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import pytest

from wdm_ros.supervisor import Supervisor, find_executable

ADDR = ('10.99.0.1', '10.99.0.2')          # bridge side, controller side
TAG = f'{os.getpid() % 100000}'
NS = (f'wdm{TAG}a', f'wdm{TAG}b')
VETH = (f'vwdm{TAG}a', f'vwdm{TAG}b')
PROBE = str(Path(__file__).with_name('netns_probe.py'))
COMMAND_TIMEOUT_S = 0.1                    # hw_bridge's command_timeout_s (rig default)
SLEW_DEG_S = 400.0                         # hw_bridge's phi_slew_limit_deg_s (default)
PERIOD = 1.0 / 61.03

try:
    CONTROLLER = find_executable('wdm_controller', 'adaptive_controller')
    from wdm_experiments import catalog
    CONFIGS = catalog.experiment_files('delta_adaptive')
    from ament_index_python.packages import get_package_share_directory
    RUN_EMULATED = os.path.join(get_package_share_directory('wdm_hw_bridge'), 'scripts', 'run_emulated.sh')
except Exception:   # noqa: BLE001 - the controller package is someone else's
    CONTROLLER = None


def sh(*cmd):
    return subprocess.run(list(cmd), capture_output=True, text=True, timeout=20)


@pytest.fixture
def two_hosts():
    """The two namespaces and the veth pair; yields a function to run a command on side 0 or 1."""
    if os.geteuid() != 0:
        pytest.skip('network namespaces need root (ip netns add)')
    made = []
    try:
        for ns in NS:
            r = sh('ip', 'netns', 'add', ns)
            if r.returncode:
                pytest.skip(f'cannot create a network namespace: {r.stderr.strip()}')
            made.append(ns)
        r = sh('ip', 'link', 'add', VETH[0], 'type', 'veth', 'peer', 'name', VETH[1])
        if r.returncode:
            pytest.skip(f'cannot create a veth pair: {r.stderr.strip()}')
        for ns, dev, addr in zip(NS, VETH, ADDR):
            for cmd in (('ip', 'link', 'set', dev, 'netns', ns),
                        ('ip', '-n', ns, 'addr', 'add', f'{addr}/24', 'dev', dev),
                        ('ip', '-n', ns, 'link', 'set', 'lo', 'up'),
                        ('ip', '-n', ns, 'link', 'set', dev, 'up')):
                r = sh(*cmd)
                assert r.returncode == 0, f'{" ".join(cmd)}: {r.stderr}'
        yield made
    finally:
        for ns in made:
            sh('ip', 'netns', 'del', ns)        # removes the veth pair with it


def side_env(nodes, side, static_peers=True):
    """``nodes``' environment (the test's domain) with SUBNET discovery and the other side as static peer."""
    env = dict(nodes.env, ROS_AUTOMATIC_DISCOVERY_RANGE='SUBNET')
    env.pop('ROS_STATIC_PEERS', None)
    if static_peers:
        env['ROS_STATIC_PEERS'] = ADDR[1 - side]
    return env


@contextlib.contextmanager
def computers(nodes, static_peers=True):
    """A supervisor per side (0 bridge, 1 controller), logs in ``<nodes.log_dir>/side<k>/``; everything
    they started is stopped on exit (the controller's side first)."""
    with Supervisor(nodes.log_dir / 'side0', side_env(nodes, 0, static_peers)) as bridge_side, \
            Supervisor(nodes.log_dir / 'side1', side_env(nodes, 1, static_peers)) as controller_side:
        yield bridge_side, controller_side


def on(sides, side, name, cmd, expect_exit=False):
    """Start ``cmd`` in namespace ``side`` (0 bridge, 1 controller) by that side's supervisor."""
    return sides[side].start_cmd(name, ['ip', 'netns', 'exec', NS[side], *map(str, cmd)], expect_exit=expect_exit)


def read_lines(path):
    out = []
    with open(path) as fh:
        for line in fh:
            if line.endswith('\n'):
                out.append(json.loads(line))
    return out


@pytest.mark.parametrize('mode', [
    pytest.param('multicast', marks=pytest.mark.skipif(not os.environ.get('WDM_SLOW_TESTS'),
                                                      reason='optional (8 s): run with WDM_SLOW_TESTS=1')),
    'unicast'])
def test_discovery_across_the_link(two_hosts, tmp_path, nodes, mode):
    """SUBNET discovery with multicast; with multicast off on the veth, ROS_STATIC_PEERS alone."""
    peers = mode == 'unicast'
    if peers:
        for ns, dev in zip(NS, VETH):
            assert sh('ip', '-n', ns, 'link', 'set', dev, 'multicast', 'off').returncode == 0
    out = tmp_path / 'hello.jsonl'
    with computers(nodes, peers) as sides:
        talk = on(sides, 0, 'talk', [sys.executable, PROBE, '--talk'])
        listen = on(sides, 1, 'listen', [sys.executable, PROBE, '--listen', out])
        t_end = time.monotonic() + 30.0          # ready = a message across the link (the listener's file)
        while time.monotonic() < t_end and not (out.exists() and read_lines(out)):
            assert talk.alive() and listen.alive(), talk.tail() + listen.tail()
            time.sleep(0.1)
        assert out.exists() and read_lines(out), f'nothing received across the link ({mode})'


def recorder_rows(bag, name):
    """The bag's rows of one stream as wdm_bags export writes them (controller_state, wing_cmd), as dicts."""
    from wdm_bags.export import read_tables
    head, rows = read_tables(bag)[name]
    return [{k: int(v) if k == 'stamp_ns' else float(v) for k, v in zip(head, row)} for row in rows]


@pytest.mark.faults
@pytest.mark.skipif(CONTROLLER is None, reason='wdm_controller not installed')
@pytest.mark.skipif(not os.environ.get('WDM_SLOW_TESTS'), reason='slow (45-85 s on 2 loaded cores): '
                    'run with WDM_SLOW_TESTS=1')
def test_closed_loop_across_two_hosts_and_a_1s_link_cut(two_hosts, tmp_path, nodes):
    hw = tmp_path / 'hw'
    rec_dir = tmp_path / 'rec'
    probe_out = tmp_path / 'probe.jsonl'
    with computers(nodes) as sides:
        ran = on(sides, 0, 'run_emulated', [
            'bash', RUN_EMULATED, 'sysfs', '--root', hw, '--test-model', 'delta_wing', '--detach',
            '--emulator-arg=--theta0-deg', '--emulator-arg=15', '--emulator-arg=--priority', '--emulator-arg=high',
            '--',
            # the encoder checks relaxed: the Python emulator stalls for > 1 s at times on this shared machine,
            # and the latched stale/jump fault would end the loop (not under test)
            '-p', 'max_pitch_rate_deg_s:=100000.0', '-p', 'encoder_stale_s:=2.0', '-p', 'link_timeout_s:=2.0'],
            expect_exit=True)
        assert sides[0].wait_exit(ran, timeout=90) == 0, ran.log.read_text()
        procs = []
        try:
            procs.append((0, on(sides, 0, 'probe', [sys.executable, PROBE, probe_out])))
            procs.append((1, on(sides, 1, 'recorder', [find_executable('wdm_bags', 'record'), '-o', rec_dir / 'bag',
                                                       '--all'])))
            procs.append((1, on(sides, 1, 'controller', [CONTROLLER, '--ros-args', '--params-file', CONFIGS[1],
                                                         '--params-file', CONFIGS[2], '-p', 'trigger:=timer',
                                                         '-p', 'use_sim_time:=false'])))
            info = json.loads((hw / 'emulator.json').read_text())
            pwm = os.path.join(info['sysfs_root'], 'class', 'pwm', 'pwmchip0', 'pwm0')
            safe_ns = '1500000'

            def duty():
                try:
                    return open(os.path.join(pwm, 'duty_cycle')).read().strip()
                except OSError:
                    return ''

            def active_cmds(after_ns=0):
                if not probe_out.exists():
                    return []
                return [m for m in read_lines(probe_out) if m['kind'] == 'cmd' and m['xi'] is not None
                        and m['stamp'] > after_ns]

            t_end = time.monotonic() + 45.0
            while time.monotonic() < t_end and len(active_cmds()) < 61:
                time.sleep(0.1)
            assert len(active_cmds()) >= 61, 'the controller never commanded across the link; see ' + str(tmp_path)
            time.sleep(3.0)                                   # ~3 s of closed loop for the latency figures
            while abs(int(duty() or safe_ns) - int(safe_ns)) < 20000:   # cut while the servo is away from safe
                time.sleep(0.005)
            phi_before = (int(duty()) - int(safe_ns)) / 1000.0 / 636.62      # rad
            cut_ns = time.time_ns()
            t_cut = time.monotonic()
            assert sh('ip', '-n', NS[0], 'link', 'set', VETH[0], 'down').returncode == 0
            t_safe = None
            while time.monotonic() - t_cut < 1.0:
                if t_safe is None and duty() == safe_ns:
                    t_safe = time.monotonic() - t_cut
                time.sleep(0.001)
            up_ns = time.time_ns()
            assert sh('ip', '-n', NS[0], 'link', 'set', VETH[0], 'up').returncode == 0
            t_up = time.monotonic()
            t_end = t_up + 20.0
            while time.monotonic() < t_end and len(active_cmds(up_ns)) < 160:   # past the 1.5 s resume ramp
                time.sleep(0.1)
            resumed = active_cmds(up_ns)
            t_resumed = (resumed[0]['rx'] - up_ns) * 1e-9 if resumed else None
        finally:
            for side, p in reversed(procs):
                sides[side].stop(p)
            stopped = sides[0].start_cmd('run_emulated_stop', ['bash', RUN_EMULATED, 'stop', str(hw)],
                                         expect_exit=True)
            sides[0].wait_exit(stopped, timeout=30)

    # latency across the link, before the cut: sample taken (bridge) -> command received (bridge side)
    msgs = read_lines(probe_out)
    age = {m['stamp']: m['sample_age'] for m in msgs if m['kind'] == 'state' and m['xi'] is not None}
    lat = sorted((m['rx'] - m['stamp']) * 1e-9 + age[m['stamp']] for m in msgs
                 if m['kind'] == 'cmd' and m['stamp'] in age and m['stamp'] < cut_ns)
    link = sorted((m['rx'] - m['stamp']) * 1e-9 for m in msgs if m['kind'] == 'cmd' and m['stamp'] < cut_ns)
    print(f'\nencoder-to-command across the link: median {1e3 * statistics.median(lat):.2f} ms, '
          f'p99 {1e3 * lat[int(0.99 * (len(lat) - 1))]:.2f} ms, max {1e3 * lat[-1]:.2f} ms over {len(lat)} steps; '
          f'command one-way (step -> bridge side): median {1e3 * statistics.median(link):.2f} ms')
    last_rx = max(m['rx'] for m in msgs if m['kind'] == 'cmd' and m['rx'] < up_ns)
    print(f'last command received on the bridge side {(last_rx - cut_ns) * 1e-6:.0f} ms after the cut')
    print(f'link cut at phi {math.degrees(phi_before):.1f} deg: servo safe after '
          f'{"never" if t_safe is None else f"{1e3 * t_safe:.0f} ms"}; active commands at the bridge again '
          f'{"never" if t_resumed is None else f"{t_resumed:.2f} s"} after the link returned')
    assert lat                                        # the figures are printed (a timing, not a pass mark)

    # the servo went safe within the watchdog time (plus the slew to safe and the bridge's poll)
    assert t_safe is not None, 'the servo did not go safe while the link was down'
    assert t_safe < COMMAND_TIMEOUT_S + abs(math.degrees(phi_before)) / SLEW_DEG_S + 0.3

    # the controller held safe while cut off: its commands during the cut are the safe command
    state = recorder_rows(rec_dir / 'bag', 'controller_state')
    cmds = recorder_rows(rec_dir / 'bag', 'wing_cmd')
    during = [r for r in state if cut_ns + 0.3e9 < r['stamp_ns'] < up_ns]
    assert during and all(math.isnan(r['xi']) for r in during), 'the controller did not hold safe during the cut'
    assert all(r['phi'] == 0.0 for r in cmds if cut_ns + 0.3e9 < r['stamp_ns'] < up_ns)

    # nothing recorded before the cut is lost: one row per control step, no gap, up to the cut, and
    # every command the bridge's side received before the cut is in the recorder's file
    before = [r['stamp_ns'] for r in state if r['stamp_ns'] < cut_ns]
    gaps = [(b - a) * 1e-9 for a, b in zip(before, before[1:])]
    assert len(before) > 61 and max(gaps) < 10 * PERIOD, f'largest gap before the cut {max(gaps):.3f} s'
    assert before[-1] > cut_ns - 0.2e9                 # recorded right up to the cut
    assert all(b > a for a, b in zip(before, before[1:]))
    recorded = {r['stamp_ns'] for r in cmds}
    seen = {m['stamp'] for m in msgs if m['kind'] == 'cmd' and before[0] <= m['stamp'] < cut_ns}
    assert seen and seen <= recorded, f'{len(seen - recorded)} commands before the cut missing in the bag'

    # after the link returns the controller leaves its safe hold and the bridge gets active commands
    assert resumed, 'no active command reached the bridge after the link returned'
    assert any(not math.isnan(r['xi']) for r in state if r['stamp_ns'] > up_ns)

    # the resume protocol (wdm_core/resume.py) ran on link return: the cut (1 s > brief_gap_s) was a fault,
    # so the estimator restarted on fresh samples (hold_reason 7, collecting good samples), then the ramp
    # (resume_phase 2), then control with adaptation (resume_phase 0); in that order
    after = [r for r in state if r['stamp_ns'] > cut_ns]
    seq = [(int(r['hold_reason']), int(r['resume_phase'])) for r in after]
    compact = [k for i, k in enumerate(seq) if i == 0 or k != seq[i - 1]]
    print(f'controller (hold_reason, resume_phase) from the cut on: {compact[:12]}')
    i_hold = next(i for i, k in enumerate(compact) if k[1] == 1)     # (the cut may fall in an earlier ramp)
    i_rec = next(i for i, k in enumerate(compact) if i > i_hold and k == (7, 1))
    i_ramp = next(i for i, k in enumerate(compact) if i > i_rec and k == (0, 2))
    assert any(k == (0, 0) for k in compact[i_ramp:]), compact        # then control with adaptation
    assert all(k[1] == 1 for k in compact[i_hold:i_ramp]), compact     # held until the estimator restarted
    t_run = next(r['stamp_ns'] for r in after
                 if r['stamp_ns'] > up_ns and (r['hold_reason'], r['resume_phase']) == (0, 0))
    # the estimates are frozen from the cut until the ramp has ended: not adapting from the hold's first step,
    # and constant from the rollback on, which happens at the first hold step more than brief_gap_s after the
    # hold began (wdm_core/resume.py; brief_gap_s from the controller's parameter files): the backlog the
    # link delivered on its return never fed adaptation
    from wdm_core.control import load_params_yaml, settings_from_params
    brief_gap_ns = settings_from_params({k: v for f in CONFIGS[1:3] for k, v in load_params_yaml(f).items()
                                         }).brief_gap_s * 1e9
    t_hold0 = next(r['stamp_ns'] for r in after if int(r['resume_phase']) == 1)
    est = recorder_rows(rec_dir / 'bag', 'estimates')
    held = [r for r in est if t_hold0 <= r['stamp_ns'] < t_run]
    assert held and all(r['adapting'] == 0.0 for r in held), 'adapting while cut off or resuming'
    frozen = [r for r in held if r['stamp_ns'] > t_hold0 + brief_gap_ns]
    names = [k for k in frozen[0] if k.startswith('beta')]
    assert all([r[k] for k in names] == [frozen[0][k] for k in names] for r in frozen), \
        'the estimates moved while the link was cut or before the resume ended'
    # and no control step used an old sample: every step's sample was fresh (the backlog's were stale)
    steps = [r for r in state if r['stamp_ns'] > up_ns and not math.isnan(r['xi'])]
    assert steps and max(r['sample_age'] for r in steps) <= 3.0 * PERIOD + 1e-6
    print(f'estimates frozen over {(t_run - cut_ns) * 1e-9:.2f} s from the cut to the end of the resume '
          f'({len(frozen)} estimate messages); first step in control with adaptation {(t_run - up_ns) * 1e-9:.2f} s '
          f'after the link returned')
