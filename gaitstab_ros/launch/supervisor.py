"""Process supervision: one child process per node, prefixed logs, respawn with back-off, clean stop.

:class:`Supervisor` is the in-process API (the replay tool starts a graph with it); :func:`run_graph` is what
``gaitstab launch`` runs: it also forwards SIGINT/SIGTERM/SIGHUP and blocks until the graph stops.

Threads: one reader per child (re-emits its merged stdout/stderr as ``[node] line``) and one monitor that
owns the processes - it starts them, notices deaths, respawns, and performs the stop. A stop request (from
:meth:`~Supervisor.stop` or a signal handler) only sets a flag the monitor polls, so it is safe to make from a
signal handler. The launcher's own lines are prefixed ``[gaitstab-launch]``, which no node can be called
(``-`` is not allowed in ROS names).

Composed mode (``compose=True``): one child, the container of :meth:`Graph.container
<gaitstab_ros.launch.graph.Graph.container>` (``gaitstab_nodes.container``), runs every node of the graph in one
process; it is supervised, logged, respawned and stopped like a node (a respawn restarts every node).

Lifetime: every node runs as ``python child.py LAUNCHER_PID <its command>`` (:mod:`.child`, in this
folder), which sets the node's parent-death signal to SIGTERM before any of its code runs, so the nodes stop
when the launcher dies, even by ``kill -9``. The kernel sends that signal when the *thread* that forked the
node ends, which is why the monitor thread (alive until the graph has stopped) does every fork, the first
ones included. It forks with SIGINT and SIGTERM blocked (they stay blocked in that thread only; the main
thread still gets them), and the child unblocks them once its start-up handler is in place: a stop at any
moment of a node's start-up is a clean exit 0, never a traceback.
"""

from __future__ import annotations

import atexit
import os
import shlex
import signal
import subprocess
import threading
import time
import weakref
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from gaitstab_ros.launch.graph import Graph, NodeSpec

__all__ = ["LAUNCHER", "Backoff", "Supervisor", "describe_exit", "run_graph"]

LAUNCHER = "gaitstab-launch"
_POLL_S = 0.02
_RUNNING: weakref.WeakSet = weakref.WeakSet()  # started, not yet stopped: stopped at interpreter exit
CHILD = Path(__file__).with_name("child.py")  # every node's first code: parent-death signal, start-up stop
_BLOCKED_IN_CHILDREN = {signal.SIGINT, signal.SIGTERM}  # until the child's start-up handler is installed


@atexit.register
def _stop_all_at_exit() -> None:
    """An in-process user that forgot to stop its Supervisor must not leave the nodes running."""
    for sup in list(_RUNNING):
        sup.stop(timeout=2.0)


class Backoff:
    """Exponential back-off: ``first``, doubling on each :meth:`next`, capped at ``cap``."""

    def __init__(self, first: float, cap: float):
        self.first, self.cap = first, max(first, cap)
        self._current = first

    def next(self) -> float:
        """The delay to wait now; the following one doubles."""
        delay = self._current
        self._current = min(self._current * 2.0, self.cap)
        return delay

    def reset(self) -> None:
        self._current = self.first


def describe_exit(code: int) -> str:
    """``exited with code 3`` / ``was killed by SIGKILL`` (Popen's negative return codes are signals)."""
    if code < 0:
        try:
            return f"was killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"was killed by signal {-code}"
    return f"exited with code {code}"


@dataclass
class _Child:
    spec: NodeSpec
    backoff: Backoff
    proc: subprocess.Popen | None = None
    reader: threading.Thread | None = None
    started_at: float = 0.0
    in_a_row: int = 0  # respawns since the last run that lasted ``stable_after``
    restarts: int = 0
    respawn_at: float | None = None
    exits: list[int] = field(default_factory=list)


class Supervisor:
    """Starts and supervises every node of ``graph`` as its own process (and process group).

    ``env`` is the base environment of the children (default: this process's), to which
    ``PYTHONUNBUFFERED=1`` and each node's ``env`` are added. ``log`` receives every line, the children's
    prefixed ``[node] `` and the launcher's ``[gaitstab-launch] ``, from several threads but one at a time
    (default: print to stdout). A run that lasts ``stable_after`` seconds resets its node's back-off and
    respawn count. ``stop_timeout`` bounds a stop requested by a signal; :meth:`stop` takes its own.

    Exit code (:meth:`poll`, :meth:`stop`, :meth:`run_until_stopped`): 0 after a requested stop, 1 when a
    required node died for good, and when every node has exited by itself, 0 if all exited with code 0.

    ``compose``: run every node in one process (:meth:`Graph.container`; GraphError here if the graph cannot be
    composed); :meth:`pids` and :meth:`exit_codes` then name that process (``container``), :meth:`restarts` gives
    its restarts for every node of the graph.
    """

    def __init__(self, graph: Graph, *, env: Mapping[str, str] | None = None,
                 log: Callable[[str], None] | None = None, stable_after: float = 10.0,
                 stop_timeout: float = 5.0, python: str | None = None, compose: bool = False):
        self.graph = graph
        self.compose = compose
        self._env = dict(os.environ if env is None else env)
        self._log = log if log is not None else (lambda line: print(line, flush=True))
        self._stable_after = stable_after
        self._stop_timeout = stop_timeout
        self._python = python
        specs = [graph.container()] if compose else graph.nodes
        self._children = [_Child(s, Backoff(s.respawn_delay, s.respawn_max_delay)) for s in specs]
        self._lock = threading.Lock()  # guards _Child.proc for pids()
        self._log_lock = threading.Lock()
        self._monitor: threading.Thread | None = None
        self._started = threading.Event()  # the monitor has forked the first processes
        self._start_error: BaseException | None = None
        self._done = threading.Event()
        self._stop_requested = False  # plain attributes: set from signal handlers
        self._stop_reason = "stop requested"
        self._force = False
        self._failed: str | None = None
        self._exit_code: int | None = None

    # ----------------------------------------------------------------- public API
    def start(self) -> Supervisor:
        """Start the monitor thread and, from it, every node; returns ``self`` once all have been forked
        (the nodes are starting then, not necessarily ready). A stop requested meanwhile forks no more."""
        if self._monitor is not None:
            raise RuntimeError("Supervisor.start() called twice")
        where = f" from {self.graph.path}" if self.graph.path else ""
        count = f"{len(self.graph.nodes)} nodes in one process" if self.compose else f"{len(self._children)} nodes"
        self._emit(f"[{LAUNCHER}] launching graph '{self.graph.name}' ({count}){where}")
        self._monitor = threading.Thread(target=self._run_monitor, name="gaitstab-launch-monitor", daemon=True)
        _RUNNING.add(self)
        self._monitor.start()
        while not self._started.wait(0.2):  # short waits: signal handlers run in between
            pass
        if self._start_error is not None:  # a bug rather than a node that cannot start (that is logged)
            self._done.wait()
            raise self._start_error
        return self

    def pids(self) -> dict[str, int]:
        """Node name -> pid of each node whose process is currently running."""
        with self._lock:
            return {c.spec.name: c.proc.pid for c in self._children
                    if c.proc is not None and c.proc.returncode is None}

    def restarts(self) -> dict[str, int]:
        """Node name -> how many times it has been respawned (composed: the container's restarts, for each)."""
        if self.compose:
            return {n.name: self._children[0].restarts for n in self.graph.nodes}
        return {c.spec.name: c.restarts for c in self._children}

    def exit_codes(self) -> dict[str, list[int]]:
        """Node name -> exit codes of its finished runs, oldest first (negative: killed by that signal)."""
        return {c.spec.name: list(c.exits) for c in self._children}

    def poll(self) -> int | None:
        """The exit code once everything has stopped, else None."""
        return self._exit_code if self._done.is_set() else None

    def wait(self, timeout: float | None = None) -> int | None:
        """Block until everything has stopped (or ``timeout``); the exit code, or None if still running."""
        self._done.wait(timeout)
        return self.poll()

    def request_stop(self, force: bool = False, reason: str = "stop requested") -> None:
        """Ask the monitor to stop everything, without waiting; safe to call from a signal handler (it
        takes no lock and logs nothing). ``force`` (e.g. a second Ctrl-C) skips the grace periods."""
        if not self._stop_requested:
            self._stop_reason = reason
        self._force = self._force or force
        self._stop_requested = True

    @property
    def stop_requested(self) -> bool:
        return self._stop_requested

    def stop(self, timeout: float | None = None) -> int:
        """Stop every node: SIGINT, then SIGTERM after half of ``timeout``, then SIGKILL after 80 % of it;
        returns the exit code once all are gone (within ``timeout``, default ``stop_timeout``)."""
        if self._monitor is None:
            return 0
        if not self._done.is_set():
            if timeout is not None:
                self._stop_timeout = timeout
            self.request_stop()
        while not self._done.wait(0.1):
            if not self._monitor.is_alive():  # cannot happen short of a bug; do not hang on it
                break
        return 1 if self._exit_code is None else self._exit_code

    def run_until_stopped(self) -> int:
        """Block until a stop is requested or the graph ends by itself; returns the exit code."""
        if self._monitor is None:
            self.start()
        while not self._done.wait(0.2):  # short waits: signal handlers run in between
            pass
        return self.stop()

    def __enter__(self) -> Supervisor:
        return self if self._monitor is not None else self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    # ----------------------------------------------------------------- internals
    def _emit(self, line: str) -> None:
        with self._log_lock:
            try:
                self._log(line)
            except Exception:  # noqa: BLE001 - a broken log sink must not kill supervision
                pass

    def _note(self, msg: str) -> None:
        self._emit(f"[{LAUNCHER}] {msg}")

    def _spawn(self, child: _Child, first: bool = False) -> None:
        """Fork ``child``'s node; only from the monitor thread (its death is the nodes' parent death)."""
        spec = child.spec
        cmd = (self.graph.container_command(python=self._python) if self.compose
               else self.graph.command(spec, python=self._python))
        env = {**self._env, "PYTHONUNBUFFERED": "1", **spec.env}
        child.respawn_at = None
        try:
            proc = subprocess.Popen([cmd[0], str(CHILD), str(os.getpid()), *cmd[1:]], stdin=subprocess.DEVNULL,
                                    stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=env, process_group=0)
        except OSError as exc:
            self._note(f"cannot start node '{spec.name}': {exc}")
            child.started_at = time.monotonic()
            child.exits.append(127)
            self._on_exit(child, None, 127)
            return
        child.started_at = time.monotonic()
        reader = threading.Thread(target=self._read, args=(spec.name, proc.stdout),
                                  name=f"gaitstab-launch-{spec.name}", daemon=True)
        with self._lock:
            child.proc, child.reader = proc, reader
        reader.start()
        self._note(f"started node '{spec.name}' (pid {proc.pid})")
        if first:  # the node's own command (what runs it by hand); the launcher runs it through child.py
            self._note(f"command of '{spec.name}': {shlex.join(cmd)}")

    def _read(self, name: str, stream) -> None:
        with stream:
            for raw in iter(stream.readline, b""):
                self._emit(f"[{name}] {raw.decode('utf-8', 'replace').rstrip()}")

    def _reap(self, child: _Child) -> int | None:
        """The child's exit code if it has exited (joining its reader so its last lines come first)."""
        proc = child.proc
        if proc is None or proc.poll() is None:
            return None
        if child.reader is not None:
            child.reader.join(timeout=1.0)
        with self._lock:
            child.proc = None
        child.exits.append(proc.returncode)
        return proc.returncode

    def _on_exit(self, child: _Child, pid: int | None, code: int) -> None:
        """Decide what a death means: respawn, stop everything (required), or leave it stopped."""
        spec, now = child.spec, time.monotonic()
        uptime = now - child.started_at
        self._note(f"node '{spec.name}' (pid {pid}) {describe_exit(code)} after {uptime:.1f} s")
        if uptime >= self._stable_after:
            child.backoff.reset()
            child.in_a_row = 0
        if spec.respawn and child.in_a_row < spec.max_respawns:
            delay = child.backoff.next()
            child.in_a_row += 1
            child.restarts += 1
            child.respawn_at = now + delay
            self._note(f"respawning '{spec.name}' in {delay:.2f} s "
                       f"(restart {child.in_a_row} of {spec.max_respawns})")
            return
        why = f"gave up after {spec.max_respawns} respawns in a row" if spec.respawn else "not respawned"
        if spec.required:
            self._failed = spec.name
            self._note(f"required node '{spec.name}' {describe_exit(code)} ({why})")
        else:
            self._note(f"node '{spec.name}' is not required and {why}; leaving it stopped")

    def _run_monitor(self) -> None:
        code = 1
        try:
            if hasattr(signal, "pthread_sigmask"):  # this thread only; inherited by every fork from it
                signal.pthread_sigmask(signal.SIG_BLOCK, _BLOCKED_IN_CHILDREN)
            try:
                for child in self._children:
                    if self._stop_requested:  # e.g. Ctrl-C while the first nodes start
                        break
                    self._spawn(child, first=True)
            except BaseException as exc:  # noqa: BLE001 - handed to start(), after stopping what runs
                self._start_error = exc
                self.request_stop(reason=f"start failed: {exc!r}")
            finally:
                self._started.set()
            reason = self._supervise()
            self._shutdown(reason)
            if self._failed is not None:
                code = 1
            elif self._stop_requested:
                code = 0
            else:  # all nodes exited by themselves
                code = 0 if all(c.exits and c.exits[-1] == 0 for c in self._children) else 1
        finally:
            self._exit_code = code
            self._note(f"graph '{self.graph.name}' stopped, exit code {code}")
            _RUNNING.discard(self)
            self._done.set()

    def _supervise(self) -> str:
        while True:
            if self._stop_requested:
                return self._stop_reason
            if self._failed is not None:
                return f"required node '{self._failed}' died"
            now = time.monotonic()
            for child in self._children:
                pid = child.proc.pid if child.proc is not None else None
                code = self._reap(child)
                if code is not None:
                    self._on_exit(child, pid, code)
                    if self._failed is not None:
                        break
                elif child.proc is None and child.respawn_at is not None and now >= child.respawn_at:
                    self._spawn(child)
            if all(c.proc is None and c.respawn_at is None for c in self._children):
                return "all nodes have exited"
            time.sleep(_POLL_S)

    def _signal_live(self, sig: signal.Signals) -> list[_Child]:
        live = [c for c in self._children if c.proc is not None and c.proc.poll() is None]
        for child in live:
            try:
                os.killpg(child.proc.pid, sig)  # its own group: reaches its children too
            except (ProcessLookupError, PermissionError):
                pass
        return live

    def _shutdown(self, reason: str) -> None:
        """SIGINT to all, SIGTERM to the rest at 50 % of the timeout, SIGKILL at 80 %, reap until 100 %."""
        timeout = self._stop_timeout
        for child in self._children:
            child.respawn_at = None
        t0 = time.monotonic()
        phases = [(signal.SIGINT, 0.0), (signal.SIGTERM, 0.5 * timeout), (signal.SIGKILL, 0.8 * timeout)]
        if any(c.proc is not None for c in self._children):
            self._note(f"stopping all nodes ({reason})")
        for sig, at in phases:
            while time.monotonic() - t0 < at and not self._force and self._collect_stopped():
                time.sleep(_POLL_S)
            live = self._signal_live(sig)
            if not live:
                break
            if sig != signal.SIGINT:
                self._note(f"sent {sig.name} to {', '.join(repr(c.spec.name) for c in live)} "
                           f"(still running {time.monotonic() - t0:.1f} s after SIGINT)")
        while time.monotonic() - t0 < timeout and self._collect_stopped():
            time.sleep(_POLL_S)
        for child in self._children:
            if child.proc is not None:
                self._note(f"node '{child.spec.name}' (pid {child.proc.pid}) did not stop")

    def _collect_stopped(self) -> bool:
        """Reap children that have exited during a stop; True while some are still running."""
        running = False
        for child in self._children:
            pid = child.proc.pid if child.proc is not None else None
            code = self._reap(child)
            if code is not None:
                self._note(f"node '{child.spec.name}' (pid {pid}) {describe_exit(code)}")
            running = running or child.proc is not None
        return running


def run_graph(graph: Graph, *, env: Mapping[str, str] | None = None, log: Callable[[str], None] | None = None,
              stop_timeout: float = 5.0, handle_signals: bool = True, compose: bool = False) -> int:
    """Run ``graph`` until SIGINT/SIGTERM/SIGHUP or a required node's death; returns the exit code.
    A second signal kills what is left at once. Signal handlers are installed only in the main thread.
    ``compose``: every node in one process (:class:`Supervisor`)."""
    sup = Supervisor(graph, env=env, log=log, stop_timeout=stop_timeout, compose=compose)
    signals = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
    previous = {}

    def on_signal(signum, _frame):
        sup.request_stop(force=sup.stop_requested, reason=f"{signal.Signals(signum).name} received")

    if handle_signals and threading.current_thread() is threading.main_thread():
        previous = {s: signal.signal(s, on_signal) for s in signals}
    try:
        sup.start()
        return sup.run_until_stopped()
    finally:
        sup.stop()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
