"""A small process supervisor for the rig's node graphs (no ``launch`` package in the pip ROS).

What it does, and how:

* **Start by package and executable**, as ``ros2 run`` does: ``<prefix>/lib/<pkg>/<exe>`` from
  AMENT_PREFIX_PATH (:func:`find_executable`), so the node is the supervisor's direct child.
* **Own process group per node** (``setsid``): a stop signal reaches the node and anything it
  started, and a Ctrl-C in the terminal reaches only the supervisor, which then stops the nodes
  in order.  **Nothing orphaned when the supervisor itself dies**, even by SIGKILL: a watchdog
  process in a session of its own (wdm_ros.watchdog) holds a pipe from the supervisor and, when
  it closes, sends SIGTERM and then SIGKILL to every process group still registered; and each
  child asks the kernel for SIGTERM when its parent dies (``prctl(PR_SET_PDEATHSIG)``; the nodes
  shut down cleanly on it).  Start children from the thread that owns the supervisor (the kernel
  ties that signal to the creating thread).
* **Real-time priority on request**: ``realtime_priority=N`` (1..99) runs the child at SCHED_FIFO N,
  set in the child before it execs (so whatever it starts inherits it), as a rig computer runs its
  real-time processes ahead of other work; where the kernel refuses (no root / CAP_SYS_NICE and an
  rtprio limit below N) the start raises PermissionError naming the fix.  :func:`realtime_permitted`
  says beforehand whether it would be granted.
* **Readiness on the ROS graph, not on log lines**: :class:`Announced` waits for the node's own
  announcement on /wdm/ready (wdm_ros.readiness; matched by the child's pid, so a node of the same
  name elsewhere in the domain cannot stand in for it), optionally with minimum matched-publisher
  counts per topic; :class:`InGraph` waits for a node name in the ROS graph; :class:`FileExists`
  for a device emulator's ready file; :meth:`Supervisor.run` for a one-shot command (exit 0 = done).
* **Stop cleanly**: SIGINT to the group, then SIGTERM, then SIGKILL, each after a timeout; the
  leader is waited for without reaping it first (``waitid(WNOWAIT)``), so the group id cannot be
  reused before the stragglers of the group are killed.
* **Logs**: each node's stdout and stderr go to ``<log_dir>/<name>.log``.
* **Failures**: a node that exits while it is waited on (or that another wait watches) raises
  :class:`NodeFailed` with its exit code and the tail of its log; one the supervisor has stopped
  does not (a test stops a node and starts the next).

Pure Python: the ROS side (graph queries, /wdm/ready) is :class:`wdm_ros.graph.GraphWatcher`,
created on first need.
"""

from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Dict, Iterable, List, Mapping, Optional, Sequence

POLL_S = 0.05              # s between checks while waiting (a poll period, not a settle time)
STOP_TIMEOUTS_S = (10.0, 5.0)   # s after SIGINT, then after SIGTERM, before the next signal

_PR_SET_PDEATHSIG = 1
try:
    _LIBC = ctypes.CDLL(None, use_errno=True)
except OSError:    # not Linux: no parent-death signal (the stop paths still apply)
    _LIBC = None


class NodeFailed(RuntimeError):
    """A supervised process exited (or did not get ready) when it should not have.

    ``returncode``: its exit code (None = still running, e.g. not ready in time), ``tail``: the
    end of its log.  ``str()`` is a sentence for the user, with the log's path and tail.
    """

    def __init__(self, name: str, what: str, returncode: Optional[int], log: Path, tail: str) -> None:
        self.name, self.what, self.returncode, self.log, self.tail = name, what, returncode, log, tail
        code = '' if returncode is None else f' (exit code {returncode})'
        super().__init__(f'{name} {what}{code}; log {log}:\n{tail}')

    @property
    def exit_code(self) -> int:
        """The code a runner should exit with: the node's own (2 = invalid configuration), else 1."""
        return self.returncode if self.returncode not in (None, 0) and self.returncode > 0 else 1


def find_executable(package: str, executable: str, env: Optional[Mapping[str, str]] = None) -> Path:
    """``<prefix>/lib/<package>/<executable>`` on AMENT_PREFIX_PATH (where ``ros2 run`` looks).

    Raises FileNotFoundError with the fix when it is not installed.
    """
    prefixes = (env if env is not None else os.environ).get('AMENT_PREFIX_PATH', '')
    for prefix in prefixes.split(os.pathsep):
        path = Path(prefix) / 'lib' / package / executable
        if prefix and path.is_file() and os.access(path, os.X_OK):
            return path
    raise FileNotFoundError(f'no executable {executable!r} of package {package!r} on AMENT_PREFIX_PATH '
                            f'(build it: bash scripts/setup.sh, then source scripts/env.sh)')


def realtime_permitted(priority: int = 20) -> bool:
    """True if this process may start children at SCHED_FIFO ``priority`` (root, or an rtprio limit
    of at least ``priority``; a container without CAP_SYS_NICE can still refuse: the start says so)."""
    import resource
    if not hasattr(os, 'sched_setscheduler'):
        return False
    return os.geteuid() == 0 or resource.getrlimit(resource.RLIMIT_RTPRIO)[0] >= priority


def _preexec(parent_pid: Optional[int], realtime_priority: Optional[int]) -> Optional[Callable[[], None]]:
    """The child's set-up before exec: the parent-death signal (unless ``parent_pid`` is None: detached),
    then SCHED_FIFO ``realtime_priority`` (a refusal is written to the child's log, fd 2, and raised)."""
    if parent_pid is None and realtime_priority is None:
        return None

    def preexec() -> None:
        if parent_pid is not None:
            if _LIBC is not None:
                _LIBC.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
            if os.getppid() != parent_pid:      # the parent died before prctl took effect
                os._exit(1)
        if realtime_priority is not None:
            try:
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(realtime_priority))
            except OSError as exc:
                os.write(2, f'SCHED_FIFO {realtime_priority} refused: {exc.strerror}\n'.encode())
                raise
    return preexec


@dataclass
class Proc:
    """A process started by the supervisor (``name`` also names its log file)."""

    name: str
    cmd: List[str]
    log: Path
    popen: subprocess.Popen
    expect_exit: bool = False     # a one-shot or a node that ends the run by itself (plant_sim)
    returncode: Optional[int] = None
    on_reap: Optional[Callable[[], None]] = None
    stopped: bool = False         # stopped (and reaped) by the supervisor: its exit is no failure

    @property
    def pid(self) -> int:
        return self.popen.pid

    def poll(self) -> Optional[int]:
        """Exit code once it has exited (the zombie is kept until :meth:`reap`), else None."""
        if self.returncode is not None:
            return self.returncode
        try:
            info = os.waitid(os.P_PID, self.pid, os.WEXITED | os.WNOHANG | os.WNOWAIT)
        except ChildProcessError:       # already reaped
            self.returncode = self.popen.wait()
            return self.returncode
        if info is None:
            return None
        code = info.si_status if info.si_code == os.CLD_EXITED else -info.si_status
        self.returncode = code
        return code

    def alive(self) -> bool:
        return self.poll() is None

    def reap(self) -> None:
        """Kill what is left of its process group, then collect the exit status (once: after that its
        pid, the group id, may belong to another process)."""
        if self.stopped:
            return
        if self.on_reap is not None:
            self.on_reap()
            self.on_reap = None
        try:
            os.killpg(self.pid, signal.SIGKILL)     # the leader is a zombie: the group id is still ours
        except (ProcessLookupError, PermissionError):
            pass
        self.popen.wait()
        self.stopped = True

    def tail(self, lines: int = 15) -> str:
        """The last ``lines`` lines of its log."""
        try:
            text = self.log.read_text(errors='replace')
        except OSError:
            return '(no log)'
        return '\n'.join(text.rstrip('\n').splitlines()[-lines:])


# ------------------------------------------------------------------------------------ readiness
class Readiness:
    """A condition on a started process; ``check`` returns '' when it holds, else what is missing."""

    def check(self, sup: Supervisor, proc: Proc) -> str:
        raise NotImplementedError


@dataclass
class Announced(Readiness):
    """The process's own /wdm/ready announcement has arrived (same pid), and, for each topic in
    ``matched``, its subscription has matched at least that many publishers."""

    matched: Mapping[str, int] = field(default_factory=dict)

    def check(self, sup: Supervisor, proc: Proc) -> str:
        ann = sup.graph().announcement_of_pid(proc.pid)
        if ann is None:
            return f'no announcement on /wdm/ready from pid {proc.pid} yet'
        short = [f'{t}: {ann.get(t, 0)} of {n}' for t, n in self.matched.items() if ann.get(t, 0) < n]
        return ('matched publishers ' + ', '.join(short)) if short else ''


@dataclass
class InGraph(Readiness):
    """A node of this name is in the ROS graph (for nodes that do not announce, e.g. hw_bridge)."""

    node_name: str

    def check(self, sup: Supervisor, proc: Proc) -> str:
        return '' if self.node_name in sup.graph().node_names() else f'node {self.node_name} not in the graph yet'


@dataclass
class FileExists(Readiness):
    """A file exists (a device emulator's ready file: not a ROS node)."""

    path: Path

    def check(self, sup: Supervisor, proc: Proc) -> str:
        return '' if Path(self.path).exists() else f'{self.path} not written yet'


# ----------------------------------------------------------------------------------- supervisor
class Supervisor:
    """Starts, watches and stops the processes of one graph; a context manager (stops all on exit).

    ``log_dir``: where ``<name>.log`` files go; ``env``: the children's environment (default: this
    one); ``domain_id``: the ROS domain of the graph queries (default ROS_DOMAIN_ID of ``env``).
    """

    def __init__(self, log_dir: Path, env: Optional[Mapping[str, str]] = None,
                 domain_id: Optional[int] = None) -> None:
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.env = dict(os.environ if env is None else env)
        self.domain_id = domain_id if domain_id is not None else int(self.env.get('ROS_DOMAIN_ID', '0') or 0)
        self.procs: List[Proc] = []
        self._graph = None
        self._watchdog: Optional[subprocess.Popen] = None

    def _tell_watchdog(self, line: str) -> None:
        """Register (+PGID) or unregister (-PGID) a process group with the watchdog (wdm_ros.watchdog)."""
        if self._watchdog is None:
            if line[0] == '-':
                return
            import sys
            self._watchdog = subprocess.Popen([sys.executable, '-m', 'wdm_ros.watchdog'], stdin=subprocess.PIPE,
                                              env=self.env, start_new_session=True, text=True)
        try:
            self._watchdog.stdin.write(line + '\n')
            self._watchdog.stdin.flush()
        except (BrokenPipeError, ValueError):
            pass

    # ---- starting
    def start(self, name: str, package: str, executable: str, args: Sequence[str] = (),
              ready: Optional[Readiness] = None, timeout: float = 60.0, expect_exit: bool = False,
              detached: bool = False, realtime_priority: Optional[int] = None, pass_fds: Sequence[int] = ()) -> Proc:
        """Start ``package``'s ``executable`` with ``args``; wait for ``ready`` (if given).

        ``expect_exit``: it ends by itself (a one-shot, the lockstep plant): its exit with code 0 is
        not a failure.  ``detached``: it outlives the supervisor (no parent-death signal; for
        ``run_emulated --detach``).  ``realtime_priority``: run it at SCHED_FIFO 1..99 (set before
        exec; PermissionError with the fix if the kernel refuses, ValueError outside 1..99).
        ``pass_fds``: file descriptors it inherits (a pipe, as the bridge passes its guard one)."""
        return self.start_cmd(name, [str(find_executable(package, executable, self.env)), *map(str, args)],
                              ready, timeout, expect_exit, detached, realtime_priority, pass_fds)

    def start_cmd(self, name: str, cmd: Sequence[str], ready: Optional[Readiness] = None,
                  timeout: float = 60.0, expect_exit: bool = False, detached: bool = False,
                  realtime_priority: Optional[int] = None, pass_fds: Sequence[int] = ()) -> Proc:
        """Start a command (any program); wait for ``ready`` (if given).  Options as :meth:`start`."""
        if any(p.name == name for p in self.procs):
            raise ValueError(f'a process named {name!r} was already started')
        if realtime_priority is not None and not 1 <= realtime_priority <= 99:
            raise ValueError(f'{name}: realtime_priority {realtime_priority} is not a SCHED_FIFO priority '
                             f'(1..99; None = normal scheduling)')
        log = self.log_dir / f'{name}.log'
        with open(log, 'wb') as out:
            try:
                popen = subprocess.Popen(list(cmd), stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                         env=self.env, start_new_session=True, pass_fds=tuple(pass_fds),
                                         preexec_fn=_preexec(None if detached else os.getpid(), realtime_priority))
            except subprocess.SubprocessError:
                if realtime_priority is None:
                    raise
                why = log.read_text(errors='replace').strip() or 'SCHED_FIFO refused'
                raise PermissionError(
                    f'{name}: cannot run at realtime_priority {realtime_priority} ({why}): SCHED_FIFO needs root '
                    f'(CAP_SYS_NICE) or an rtprio limit of at least {realtime_priority} (a line '
                    f'"<user> - rtprio {realtime_priority}" in /etc/security/limits.conf, then log in again); '
                    f'or start it without realtime_priority') from None
        proc = Proc(name, list(cmd), log, popen, expect_exit)
        if not detached:
            self._tell_watchdog(f'+{popen.pid}')
            proc.on_reap = lambda pid=popen.pid: self._tell_watchdog(f'-{pid}')
        self.procs.append(proc)
        if ready is not None:
            self.wait_ready(proc, ready, timeout)
        return proc

    def run(self, name: str, package: str, executable: str, args: Sequence[str] = (),
            timeout: float = 60.0) -> Proc:
        """A one-shot command (``hw_bridge_ctl up``): start it and wait for its exit; NodeFailed unless 0."""
        proc = self.start(name, package, executable, args, expect_exit=True)
        code = self.wait_exit(proc, timeout)
        if code != 0:
            raise NodeFailed(name, 'failed', code, proc.log, proc.tail())
        return proc

    # ---- waiting
    def graph(self):
        """The ROS graph view (wdm_ros.graph.GraphWatcher), created on first use."""
        if self._graph is None:
            from wdm_ros.graph import GraphWatcher
            self._graph = GraphWatcher(self.domain_id)
        return self._graph

    def _check_others(self, skip: Iterable[Proc] = ()) -> None:
        skip = set(id(p) for p in skip)
        for p in self.procs:
            if id(p) in skip or p.stopped:
                continue
            code = p.poll()
            if code is not None and not (p.expect_exit and code == 0):
                raise NodeFailed(p.name, 'exited before the run ended', code, p.log, p.tail())

    def wait_ready(self, proc: Proc, ready: Readiness, timeout: float = 60.0) -> None:
        """Until ``ready`` holds for ``proc``; NodeFailed if it (or another node) exits, or on timeout."""
        end = time.monotonic() + timeout
        while True:
            code = proc.poll()
            if code is not None:
                if proc.expect_exit and code == 0:      # done already (a short one-shot)
                    return
                raise NodeFailed(proc.name, 'exited during start-up', code, proc.log, proc.tail())
            self._check_others([proc])
            missing = ready.check(self, proc)
            if not missing:
                return
            if time.monotonic() > end:
                raise NodeFailed(proc.name, f'was not ready within {timeout:.0f} s ({missing})', None,
                                 proc.log, proc.tail())
            time.sleep(POLL_S)

    def wait_exit(self, proc: Proc, timeout: Optional[float] = None, watch_others: bool = True) -> Optional[int]:
        """Until ``proc`` exits (its code; None on timeout).  With ``watch_others``, another node that
        exits meanwhile (and was not expected to) raises NodeFailed: a dead peer would otherwise leave
        a handshake waiting for it forever."""
        end = None if timeout is None else time.monotonic() + timeout
        while True:
            code = proc.poll()
            if code is not None:
                return code
            if watch_others:
                self._check_others([proc])
            if end is not None and time.monotonic() > end:
                return None
            time.sleep(POLL_S)

    def watch(self, duration: float) -> None:
        """Let the graph run for ``duration`` s; NodeFailed as soon as a node exits."""
        end = time.monotonic() + duration
        while time.monotonic() < end:
            self._check_others()
            time.sleep(POLL_S)

    # ---- stopping
    def stop(self, proc: Proc, timeouts: Sequence[float] = STOP_TIMEOUTS_S) -> int:
        """SIGINT to its process group, then SIGTERM, then SIGKILL (after ``timeouts`` s); its exit code."""
        return self.stop_together([proc], timeouts)[proc.name]

    def stop_together(self, procs: Sequence[Proc], timeouts: Sequence[float] = STOP_TIMEOUTS_S) -> Dict[str, int]:
        """Stop several processes at once (no order among them, e.g. two recorders): each signal goes to
        every group still running, then the timeout runs for all of them; exit codes by name."""
        for sig, wait_s in zip((signal.SIGINT, signal.SIGTERM), timeouts):
            running = [p for p in procs if p.poll() is None]
            if not running:
                break
            for p in running:
                try:
                    os.killpg(p.pid, sig)
                except ProcessLookupError:
                    pass
            end = time.monotonic() + wait_s
            while any(p.poll() is None for p in running) and time.monotonic() < end:
                time.sleep(POLL_S / 5)
        for p in procs:
            if p.poll() is None:
                try:
                    os.killpg(p.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
        codes = {}
        for p in procs:
            while p.poll() is None:
                time.sleep(POLL_S / 5)
            p.reap()
            codes[p.name] = p.returncode
        return codes

    def stop_all(self, timeouts: Sequence[float] = STOP_TIMEOUTS_S) -> Dict[str, int]:
        """Stop every process, the last started first; exit codes by name."""
        codes = {}
        for proc in reversed(self.procs):
            codes[proc.name] = self.stop(proc, timeouts)
        return codes

    def close(self) -> None:
        """Stop everything and end the graph view."""
        try:
            self.stop_all()
        finally:
            if self._graph is not None:
                self._graph.close()
                self._graph = None
            if self._watchdog is not None:      # EOF: it exits (nothing registered is left)
                self._watchdog.stdin.close()
                self._watchdog.wait()
                self._watchdog = None

    def __enter__(self) -> Supervisor:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def exit_on_signals() -> None:
    """SIGTERM (and SIGHUP) raise KeyboardInterrupt in the main thread, as SIGINT does, so that a
    runner's ``with Supervisor(...)`` stops its nodes in order when the runner is told to stop."""
    def handler(signum, frame):
        raise KeyboardInterrupt(f'signal {signum}')
    signal.signal(signal.SIGTERM, handler)
    signal.signal(signal.SIGHUP, handler)
