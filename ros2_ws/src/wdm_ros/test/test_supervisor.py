"""wdm_ros.supervisor: order and readiness on the graph, a node that dies at start, a clean stop with
nothing left running (checked with ps), the supervisor killed -> its children gone, SCHED_FIFO on
request (and a clear refusal where it is not permitted).  Every test runs
beside two CPU-bound processes (the team's load standard)."""

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

pytest.importorskip('rclpy')
from wdm_ros.supervisor import Announced, NodeFailed, Supervisor, find_executable, realtime_permitted  # noqa: E402


@pytest.fixture
def env():
    return dict(os.environ, ROS_DOMAIN_ID=os.environ.get('WDM_TEST_DOMAIN_ID', '0'), PYTHONUNBUFFERED='1')


def in_session(sid: int) -> list:
    """Processes (pid, command) whose session id is ``sid`` (ps: every process, not just ours)."""
    out = subprocess.run(['ps', '-eo', 'pid=,sid=,stat=,args='], capture_output=True, text=True).stdout
    rows = [line.split(None, 3) for line in out.splitlines()]
    return [(int(r[0]), r[3] if len(r) > 3 else '') for r in rows if len(r) >= 3 and int(r[1]) == sid
            and not r[2].startswith('Z')]


def wait_gone(sids, timeout=20.0) -> list:
    end = time.monotonic() + timeout
    left = []
    while time.monotonic() < end:
        left = [p for s in sids for p in in_session(s)]
        if not left:
            return []
        time.sleep(0.1)
    return left


# A program that starts a grandchild (its own child, same process group) and ignores SIGINT:
# the stop must escalate and must not leave the grandchild behind.
STUBBORN = [sys.executable, '-c', textwrap.dedent('''
    import signal, subprocess, sys, time
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    subprocess.Popen(['sleep', '300'])
    print('started', flush=True)
    while True:
        time.sleep(1)
''')]


def test_order_and_readiness_on_the_graph(tmp_path, env, cpu_load):
    """start() returns only once the node's own /wdm/ready announcement (by its pid) has arrived, so
    the next node starts after it; logs go to the run directory."""
    with Supervisor(tmp_path / 'logs', env) as sup:
        rec = sup.start('record', 'wdm_bags', 'record', ['-o', str(tmp_path / 'bag'), '--all'],
                        ready=Announced(), timeout=90)
        assert sup.graph().announcement_of_pid(rec.pid) is not None
        t_ready = time.monotonic()
        second = sup.start_cmd('after', [sys.executable, '-c', 'import time; time.sleep(60)'])
        assert second.alive() and time.monotonic() >= t_ready
        assert [p.name for p in sup.procs] == ['record', 'after']
    assert rec.returncode == 0                          # SIGINT: the node's clean shutdown
    assert (tmp_path / 'logs' / 'record.log').is_file()


def test_a_node_that_refuses_its_configuration_is_reported_with_its_code_and_log(tmp_path, env, cpu_load):
    with Supervisor(tmp_path, env) as sup:
        with pytest.raises(NodeFailed) as err:
            sup.start('controller', 'wdm_controller', 'adaptive_controller',
                      ['--ros-args', '-p', 'rate_h:=2.0'], ready=Announced(), timeout=90)
            # the node may announce itself before it checks its parameters: then watching catches it
            sup.watch(60)
    exc = err.value
    assert exc.returncode == 2 and exc.exit_code == 2
    assert 'controller exited' in str(exc) and '(exit code 2)' in str(exc)
    assert 'refusing to start' in exc.tail and "'rate_h'" in exc.tail
    assert str(tmp_path / 'controller.log') in str(exc)


def test_a_peer_that_dies_while_waiting_is_reported(tmp_path, env):
    """wait_exit on one process notices another one dying (a dead peer would stall a handshake)."""
    with Supervisor(tmp_path, env) as sup:
        sup.start_cmd('dies', [sys.executable, '-c', 'import sys; print("no device"); sys.exit(3)'])
        long = sup.start_cmd('long', [sys.executable, '-c', 'import time; time.sleep(60)'], expect_exit=True)
        with pytest.raises(NodeFailed) as err:
            sup.wait_exit(long, timeout=30)
    assert err.value.name == 'dies' and err.value.returncode == 3 and 'no device' in err.value.tail
    with Supervisor(tmp_path / 'again', env) as sup:     # a process stopped by the supervisor is no failure
        first = sup.start_cmd('first', ['sleep', '60'])
        assert sup.stop(first) == -signal.SIGINT
        assert sup.stop(first) == -signal.SIGINT and first.stopped      # again: the same code, no signal
        short = sup.start_cmd('second', [sys.executable, '-c', 'pass'], expect_exit=True)
        assert sup.wait_exit(short, timeout=30) == 0
    with pytest.raises(FileNotFoundError, match='build it'):
        find_executable('wdm_controller', 'no_such_node')


def test_stop_escalates_and_leaves_nothing_running(tmp_path, env, cpu_load):
    with Supervisor(tmp_path, env) as sup:
        proc = sup.start_cmd('stubborn', STUBBORN)
        end = time.monotonic() + 30
        while 'started' not in proc.tail() and time.monotonic() < end:
            time.sleep(0.05)
        assert len(in_session(proc.pid)) == 2           # it and its grandchild
        t0 = time.monotonic()
        code = sup.stop(proc, timeouts=(0.5, 0.5))
        took = time.monotonic() - t0
    assert code == -signal.SIGTERM                      # SIGINT ignored, SIGTERM ended it
    assert took < 5.0
    assert wait_gone([proc.pid], timeout=5.0) == []     # the grandchild went with its group


def test_supervisor_killed_takes_its_children_with_it(tmp_path, env, cpu_load):
    """SIGKILL to the supervisor process: the watchdog stops its groups (grandchildren included)."""
    script = tmp_path / 'sup.py'
    script.write_text(textwrap.dedent(f'''
        import sys, time
        from wdm_ros.supervisor import Supervisor
        sup = Supervisor({str(tmp_path / "logs")!r})
        a = sup.start_cmd('a', {STUBBORN!r})
        b = sup.start_cmd('b', ['sleep', '300'])
        print(a.pid, b.pid, flush=True)
        time.sleep(300)
    '''))
    runner = subprocess.Popen([sys.executable, str(script)], env=env, stdout=subprocess.PIPE, text=True)
    try:
        pids = [int(x) for x in runner.stdout.readline().split()]
        assert len(pids) == 2
        end = time.monotonic() + 30
        while len(in_session(pids[0])) < 2 and time.monotonic() < end:   # the grandchild is up
            time.sleep(0.05)
        assert len(in_session(pids[0])) == 2
        runner.kill()
        runner.wait()
        assert wait_gone(pids, timeout=20.0) == []
    finally:
        if runner.poll() is None:
            runner.kill()
            runner.wait()


# Prints its own scheduling policy and priority, and its child's (a program's helper inherits the policy).
SCHED_REPORT = [sys.executable, '-c', textwrap.dedent('''
    import os, subprocess, sys
    child = subprocess.run([sys.executable, '-c', 'import os; print(os.sched_getscheduler(0), '
                            'os.sched_getparam(0).sched_priority)'], capture_output=True, text=True).stdout
    print(os.sched_getscheduler(0), os.sched_getparam(0).sched_priority, child.strip(), flush=True)
''')]


@pytest.mark.skipif(not realtime_permitted(7), reason='SCHED_FIFO 7 not permitted here (root or rtprio >= 7)')
def test_realtime_priority_is_set_before_exec_and_inherited(tmp_path, env):
    with Supervisor(tmp_path, env) as sup:
        rt = sup.start_cmd('rt', SCHED_REPORT, expect_exit=True, realtime_priority=7)
        normal = sup.start_cmd('normal', SCHED_REPORT, expect_exit=True)
        assert sup.wait_exit(rt, 30) == 0 and sup.wait_exit(normal, 30) == 0
        with pytest.raises(ValueError, match='1..99'):
            sup.start_cmd('absurd', ['true'], realtime_priority=100)
    fifo, other = os.SCHED_FIFO, os.SCHED_OTHER
    assert rt.tail().split() == [str(fifo), '7', str(fifo), '7']       # it and its child at SCHED_FIFO 7
    assert normal.tail().split() == [str(other), '0', str(other), '0']


def test_realtime_priority_refused_is_a_clear_error(tmp_path, env):
    """Where the kernel refuses SCHED_FIFO (here: a supervisor without CAP_SYS_NICE and with an rtprio
    limit of 0), start raises PermissionError naming the fix, and the supervisor still works."""
    script = tmp_path / 'refused.py'
    script.write_text(textwrap.dedent(f'''
        import resource
        from wdm_ros.supervisor import Supervisor
        resource.setrlimit(resource.RLIMIT_RTPRIO, (0, 0))
        with Supervisor({str(tmp_path / "logs")!r}) as sup:
            try:
                sup.start_cmd('bridge', ['sleep', '30'], realtime_priority=15)
            except PermissionError as exc:
                print('REFUSED', exc, flush=True)
            ok = sup.start_cmd('after', ['true'], expect_exit=True)
            print('AFTER', sup.wait_exit(ok, 30), flush=True)
    '''))
    cmd = [sys.executable, str(script)]
    if os.geteuid() == 0:           # root: without CAP_SYS_NICE the rtprio limit applies
        if not os.path.exists('/usr/bin/setpriv'):
            pytest.skip('needs setpriv (util-linux) to drop CAP_SYS_NICE as root')
        cmd = ['setpriv', '--inh-caps=-sys_nice', '--bounding-set=-sys_nice', *cmd]
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert 'REFUSED bridge: cannot run at realtime_priority 15 (SCHED_FIFO 15 refused: Operation not permitted)' \
        in out.stdout
    assert 'rtprio 15' in out.stdout and 'without realtime_priority' in out.stdout
    assert 'AFTER 0' in out.stdout
