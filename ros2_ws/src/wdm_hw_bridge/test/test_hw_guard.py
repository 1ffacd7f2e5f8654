"""The sysfs servo guard (wdm_hw_bridge/guard.py): the PWM goes safe when the bridge is gone.

Real processes against the emulated sysfs tree: the installed hw_bridge, killed with SIGKILL
or stopped with SIGSTOP (a hung bridge), the guard it started, the emulator playing the kernel.
The PWM is observed in its files (what the kernel driver would get) and in the emulator's
pulse log.  Times are printed, not asserted tightly (bench/guard_bench.py measures them).
Processes are started and stopped by the ``nodes`` fixture (wdm_ros.supervisor).
"""

import os
import shutil
import signal
import sys
import tempfile
import time
from pathlib import Path

import pytest
import rclpy
from hw_harness import read_state, start_emulator

from wdm_hw_bridge import guard

sys.path.insert(0, str(Path(__file__).resolve().parents[4] / 'bench'))
import guard_bench as gb  # noqa: E402

pytestmark = pytest.mark.faults
SAFE_NS = str(int(gb.SAFE_US * 1000))


def guard_pids(root):
    """PIDs of guard processes working on the tree under ``root``."""
    pids = []
    for entry in os.listdir('/proc'):
        if entry.isdigit():
            try:
                with open(f'/proc/{entry}/cmdline', 'rb') as fh:
                    cmd = fh.read().split(b'\0')
            except OSError:
                continue
            if b'wdm_hw_bridge.guard' in cmd and any(root.encode() in c for c in cmd):
                pids.append(int(entry))
    return pids


@pytest.fixture
def sysfs_rig(nodes):
    """The sysfs emulator (in ``nodes``) on a tree in tmpfs; yields (its info, a wing-command publisher)."""
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=nodes.domain_id)
    tree = tempfile.mkdtemp(prefix='wdm_guard_test_', dir=gb.tree_parent())   # tmpfs, as sysfs is in memory
    emu, info = start_emulator(nodes, 'sysfs', tree)
    commander = gb.Commander(ctx)
    yield info, commander
    commander.close()
    rclpy.shutdown(context=ctx)
    for pid in guard_pids(tree):
        os.kill(pid, signal.SIGKILL)
    nodes.stop_all()                 # the bridge (if a test left it running), then the emulator
    shutil.rmtree(tree, ignore_errors=True)


def test_make_safe_leaves_an_output_that_is_off_off(tmp_path):
    (tmp_path / 'enable').write_text('0')
    (tmp_path / 'duty_cycle').write_text('1722000')
    assert guard.make_safe(str(tmp_path), 1500000, 0.0) == 'output already off; left off'
    assert (tmp_path / 'duty_cycle').read_text() == '1722000'
    (tmp_path / 'enable').write_text('1')
    assert guard.make_safe(str(tmp_path), 1500000, 0.0) == 'duty_cycle 1500000 ns, enable 0'
    assert (tmp_path / 'duty_cycle').read_text() == '1500000' and (tmp_path / 'enable').read_text() == '0'


def sig_ignored(pid):
    """The ignored-signals mask of ``pid`` (SigIgn in /proc/<pid>/status)."""
    with open(f'/proc/{pid}/status') as fh:
        for line in fh:
            if line.startswith('SigIgn:'):
                return int(line.split()[1], 16)
    return 0


def test_guard_ignores_interrupt_signals_and_acts_on_a_closed_pipe(tmp_path, nodes):
    (tmp_path / 'enable').write_text('1')
    (tmp_path / 'duty_cycle').write_text('1722000')
    read_fd, write_fd = os.pipe()
    try:               # the guard is a helper process of the bridge, not a node: started as a command
        proc = nodes.start_cmd('guard', [sys.executable, '-m', 'wdm_hw_bridge.guard', '--fd', str(read_fd), '--pwm',
                                         str(tmp_path), '--safe-duty-ns', '1500000', '--timeout-s', '30',
                                         '--hold-s', '0.1'], expect_exit=True, pass_fds=(read_fd,))
    finally:
        os.close(read_fd)
    try:
        os.write(write_fd, guard.HEARTBEAT)
        wanted = (1 << (signal.SIGINT - 1)) | (1 << (signal.SIGTERM - 1)) | (1 << (signal.SIGHUP - 1))
        t_end = time.monotonic() + 30.0                  # until the kernel says the three are ignored
        while not sig_ignored(proc.pid) & wanted == wanted and time.monotonic() < t_end:
            time.sleep(0.01)
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
            os.kill(proc.pid, sig)
        time.sleep(0.3)
        assert proc.poll() is None, 'the guard died of a signal the bridge handles'
        assert (tmp_path / 'duty_cycle').read_text() == '1722000'
    finally:
        os.close(write_fd)                               # what the kernel does when the bridge dies
    assert nodes.wait_exit(proc, timeout=10) == guard.EXIT_TRIPPED
    assert (tmp_path / 'duty_cycle').read_text() == '1500000' and (tmp_path / 'enable').read_text() == '0'
    assert 'bridge process gone (heartbeat pipe closed)' in proc.log.read_text()


def test_kill_9_of_the_bridge_drives_the_pwm_safe_then_off(sysfs_rig, nodes):
    info, commander = sysfs_rig
    times = []
    for k in range(2):                                  # bench/guard_bench.py: 10 kills
        # the second kill: SIGKILL to the bridge's whole process group (the guard has its own session)
        t_safe, t_off = gb.measure_kill(nodes, info, commander, f'bridge_{k}', group=k == 1)
        times.append((t_safe, t_off))
        assert t_safe is not None, f'kill {k}: duty_cycle never became the safe pulse'
        assert t_off is not None, f'kill {k}: the output was never switched off'
        assert t_off >= t_safe + 0.3 - 0.1            # safe_hold_s (0.3) at the safe pulse first (the
                                                      # observer itself may see the safe write late)
        assert '[hw_bridge_guard] bridge process gone (heartbeat pipe closed)' in \
            (nodes.log_dir / f'bridge_{k}.log').read_text()
    print('kill -9 -> safe pulse, output off (ms):', [(round(1e3 * a, 1), round(1e3 * b, 1)) for a, b in times])
    t_end = time.monotonic() + 3.0                      # the emulator writes state.json every few ms
    while read_state(info).get('pulse_us') is not None and time.monotonic() < t_end:
        time.sleep(0.01)
    log = read_state(info)['pulse_log']                 # what the emulated servo got: commanded, safe, off
    tail = [p for _, p in log][-3:]
    assert tail[-1] is None and tail[-2] == gb.SAFE_US
    assert not guard_pids(info['sysfs_root'])                # each guard exited after its work


def test_killed_guard_restarted_hung_bridge_guard_takes_over_and_orderly_stop(sysfs_rig, nodes):
    """A killed guard is restarted.  SIGSTOP (the bridge alive but not writing): after
    board_failsafe_timeout_s (1 s here) the guard drives safe and switches off; on SIGCONT the bridge
    sees it, latches a fault and holds the safe pulse.  SIGINT: the bridge releases, the guard quits."""
    info, commander = sysfs_rig
    root = info['sysfs_root']
    # ready when the PWM holds the commanded pulse (below): the bridge's output, seen at the device
    bridge = nodes.start('bridge', 'wdm_hw_bridge', 'hw_bridge', gb.bridge_args(info))
    log_path = bridge.log
    try:
        assert commander.until(lambda: gb.read_pwm(info, 'duty_cycle') == gb.commanded_ns()
                               and len(guard_pids(root)) == 1, 30.0)
        first = guard_pids(root)[0]
        os.kill(first, signal.SIGKILL)                  # the guard dies: the bridge starts a new one
        assert commander.until(lambda: guard_pids(root) not in ([], [first]), 5.0)
        assert gb.read_pwm(info, 'duty_cycle') == gb.commanded_ns()    # the bridge kept control

        os.kill(bridge.pid, signal.SIGSTOP)             # the bridge hangs
        t0 = time.monotonic()
        while gb.read_pwm(info, 'enable') != '0' and time.monotonic() - t0 < 5.0:
            time.sleep(0.001)
        took = time.monotonic() - t0
        assert gb.read_pwm(info, 'enable') == '0' and gb.read_pwm(info, 'duty_cycle') == SAFE_NS
        assert took >= 1.0 + 0.3 - 0.05                 # the no-heartbeat limit, then safe_hold_s at safe
        os.kill(bridge.pid, signal.SIGCONT)
        # the bridge, alive again, latched a fault: safe pulse on, commands refused
        assert commander.until(lambda: gb.read_pwm(info, 'enable') == '1', 10.0)
        commander.until(lambda: False, 1.0)             # commands keep coming: still refused
        assert gb.read_pwm(info, 'duty_cycle') == SAFE_NS
        text = log_path.read_text()
        assert 'no heartbeat from the bridge for 1 s' in text
        # the fault the bridge latches first on waking: the guard's trip, or (the emulated arm moved on
        # while the bridge was stopped) an implausible jump of the encoder; either holds it safe
        assert 'encoder fault, servo safe, encoder samples marked fault: ' in text
        assert ('device lost: servo guard took over' in text or 'implausible jump' in text), text[-2000:]
        assert len(guard_pids(root)) == 1               # a new guard watches the bridge again
    finally:
        os.kill(bridge.pid, signal.SIGCONT)
        assert nodes.stop(bridge) == 0                  # SIGINT: the bridge releases, the guard quits
    assert gb.read_pwm(info, 'enable') in ('0', '')      # off (or unexported: the bridge exported it)
    assert not guard_pids(root)
    assert log_path.read_text().count('[hw_bridge_guard]') == 1     # the orderly stop was not a trip
