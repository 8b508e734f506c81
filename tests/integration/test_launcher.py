"""The launcher end to end: ``gaitstab launch`` as a subprocess and the in-process ``Supervisor`` API, with
the rclpy fixture nodes in tests/fixtures on an isolated ROS_DOMAIN_ID (see tests/conftest.py).

No blind sleeps: every wait polls a condition (a log line, a pid, an exit) against a deadline.
"""

from __future__ import annotations

import os
import re
import signal
import sys
import time
import uuid
from dataclasses import replace
from pathlib import Path

import pytest
import yaml

from fixtures import processes  # tests/fixtures: the tests' child processes
from gaitstab_ros.launch import LAUNCHER, Backoff, Supervisor, describe_exit, load_graph

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures"
GAITSTAB = Path(sys.executable).with_name("gaitstab")
STARTED = re.compile(rf"^\[{LAUNCHER}\] started node '(\w+)' \(pid (\d+)\)")
WAIT_S = 30.0  # generous: node start-up on a loaded 2-core machine; a pass is much faster


# ----------------------------------------------------------------------------- helpers
class Lines(processes.Lines):
    """Log lines (of ``gaitstab launch``'s output, or as the Supervisor's ``log``) with their arrival times; waits
    ``WAIT_S`` unless told; the nodes the launcher says it started."""

    def wait_for(self, pattern: str, timeout: float = WAIT_S, after: int = 0) -> tuple[int, re.Match]:
        return super().wait_for(pattern, timeout, after)

    def started(self) -> dict[str, list[int]]:
        """Node name -> pids it was started with, in order."""
        out: dict[str, list[int]] = {}
        for line in self.lines():
            match = STARTED.match(line)
            if match:
                out.setdefault(match[1], []).append(int(match[2]))
        return out


def wait_until(predicate, timeout: float = WAIT_S, what: str = "condition", interval: float = 0.05):
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(interval)


def pid_alive(pid: int) -> bool:
    """Whether ``pid`` is a live process (a zombie counts as gone)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def kill_leftovers(pids) -> None:
    for pid in pids:
        if pid_alive(pid):
            try:
                os.killpg(pid, signal.SIGKILL)
            except OSError:
                pass


@pytest.fixture
def launch(ros_env, tmp_path):
    """Start ``gaitstab launch GRAPH`` as a subprocess on the test's ROS domain: (process, Lines); stopped at
    teardown if still running (fixtures.processes), with any node it leaves killed."""
    started: list[tuple[processes.NodeProcess, Lines]] = []

    def _launch(graph: Path, *extra: str):
        cmd = [str(GAITSTAB)] if GAITSTAB.exists() else [sys.executable, "-m", "gaitstab_ros.cli"]
        lines = Lines()
        proc = processes.node_process(ros_env, *cmd, "launch", graph, *extra, lines=lines,
                                      log=tmp_path / f"launch_{len(started)}.log")
        started.append((proc, lines))
        return proc, lines

    yield _launch
    for proc, lines in started:
        proc.stop()
        kill_leftovers(p for pids in lines.started().values() for p in pids)


@pytest.fixture
def supervise(ros_env):
    """Start a ``Supervisor`` for a graph in this process (stopped at teardown): (supervisor, Lines)."""
    sups: list[tuple[Supervisor, Lines]] = []

    def _supervise(graph, **kwargs):
        lines = Lines()
        sup = Supervisor(graph, env=ros_env, log=lines, **kwargs).start()
        sups.append((sup, lines))
        return sup, lines

    yield _supervise
    for sup, lines in sups:
        sup.stop(timeout=2.0)
        kill_leftovers(p for pids in lines.started().values() for p in pids)


def crash_graph(tmp_path: Path, **node) -> Path:
    """A one-node graph file running the crash fixture with ``node``'s keys."""
    spec = {"name": "crash", "executable": str(FIXTURES / "crash_node.py"), **node}
    path = tmp_path / "graph.yaml"
    path.write_text(yaml.safe_dump({"graph": {"name": "tmp"}, "nodes": [spec]}))
    return path


# ----------------------------------------------------------------------------- pure logic
def test_backoff_doubles_caps_and_resets():
    backoff = Backoff(0.5, 3.0)
    assert [backoff.next() for _ in range(5)] == [0.5, 1.0, 2.0, 3.0, 3.0]
    backoff.reset()
    assert backoff.next() == 0.5


def test_describe_exit():
    assert describe_exit(3) == "exited with code 3"
    assert describe_exit(-9) == "was killed by SIGKILL"


# ----------------------------------------------------------------------------- the CLI
@pytest.mark.dds
@pytest.mark.timeout(90)
def test_cli_starts_every_node_and_sigint_stops_all_within_5_s(launch):
    proc, lines = launch(FIXTURES / "graph_echo.yaml")
    # each node's own output, prefixed; it shows the namespace, params file and remaps took effect
    lines.wait_for(r"^\[echo\] .*\[fixture\.echo\]: ready: /chatter -> /chatter_echo \(prefix 'echo: '")
    lines.wait_for(r"^\[echo_b\] .*\[fixture\.echo_b\]: ready: /chatter_echo -> /chatter_echo2 \(prefix 'b: '")
    pids = lines.started()
    assert set(pids) == {"echo", "echo_b"} and all(pid_alive(p[0]) for p in pids.values())

    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    rc = proc.wait(timeout=15)
    elapsed = time.monotonic() - t0
    print(f"SIGINT -> launcher exit: {elapsed:.2f} s")
    assert rc == 0, lines.text()
    assert elapsed < 5.0
    assert not any(pid_alive(p) for ps in pids.values() for p in ps)
    lines.wait_for(rf"^\[{LAUNCHER}\] node 'echo' \(pid \d+\) exited with code 0")
    lines.wait_for(rf"^\[{LAUNCHER}\] graph 'echo_fixture' stopped, exit code 0")


@pytest.mark.dds
@pytest.mark.timeout(90)
def test_cli_sigterm_escalates_to_sigterm_and_sigkill_within_5_s(launch):
    proc, lines = launch(FIXTURES / "graph_stubborn.yaml")
    for name in ("polite", "deaf_int", "deaf_all"):
        lines.wait_for(rf"^\[{name}\] .*ready")
    pids = lines.started()

    t0 = time.monotonic()
    proc.send_signal(signal.SIGTERM)
    rc = proc.wait(timeout=15)
    elapsed = time.monotonic() - t0
    print(f"SIGTERM with stubborn nodes -> launcher exit: {elapsed:.2f} s")
    assert rc == 0, lines.text()
    assert elapsed < 5.0
    assert not any(pid_alive(p) for ps in pids.values() for p in ps)
    text = lines.text()
    assert "stopping all nodes (SIGTERM received)" in text
    assert re.search(r"sent SIGTERM to 'deaf_int', 'deaf_all'", text), text
    assert re.search(r"sent SIGKILL to 'deaf_all'\W", text), text
    assert "node 'deaf_all' (pid %d) was killed by SIGKILL" % pids["deaf_all"][0] in text


@pytest.mark.dds
@pytest.mark.timeout(90)
def test_cli_respawns_a_node_killed_with_sigkill(launch):
    proc, lines = launch(FIXTURES / "graph_echo.yaml")
    lines.wait_for(r"^\[echo\] .*ready")
    lines.wait_for(r"^\[echo_b\] .*ready")
    old = lines.started()["echo"][0]
    mark = len(lines)

    os.kill(old, signal.SIGKILL)
    lines.wait_for(rf"node 'echo' \(pid {old}\) was killed by SIGKILL", after=mark)
    lines.wait_for(r"respawning 'echo' in 0\.20 s \(restart 1 of 5\)", after=mark)
    i, match = lines.wait_for(r"started node 'echo' \(pid (\d+)\)", after=mark)
    new = int(match[1])
    assert new != old and pid_alive(new) and not pid_alive(old)
    lines.wait_for(r"^\[echo\] .*ready", after=i)  # the new process logs again
    assert proc.poll() is None and len(lines.started()["echo_b"]) == 1  # the rest untouched

    proc.send_signal(signal.SIGINT)
    assert proc.wait(timeout=15) == 0, lines.text()
    assert not pid_alive(new)


@pytest.mark.dds
@pytest.mark.timeout(90)
def test_cli_required_node_crash_stops_everything_and_exits_non_zero(launch):
    proc, lines = launch(FIXTURES / "graph_crash.yaml")
    lines.wait_for(r"^\[bystander\] .*ready")
    pids = lines.started()
    rc = proc.wait(timeout=WAIT_S)
    text = lines.text()
    assert rc == 1, text
    assert "[crash] crashing with exit code 3" in text
    assert re.search(rf"required node 'crash' exited with code 3 \(not respawned\)", text), text
    assert re.search(rf"node 'bystander' \(pid {pids['bystander'][0]}\) exited with code 0", text), text
    assert not any(pid_alive(p) for ps in pids.values() for p in ps)


# ----------------------------------------------------------------------------- the in-process API
@pytest.mark.dds
@pytest.mark.timeout(90)
def test_api_non_required_node_that_dies_is_left_dead(ros_env):
    lines = Lines()
    graph = load_graph(FIXTURES / "graph_echo.yaml")
    with Supervisor(graph, env=ros_env, log=lines) as sup:
        lines.wait_for(r"^\[echo\] .*ready")
        lines.wait_for(r"^\[echo_b\] .*ready")
        before = sup.pids()
        assert set(before) == {"echo", "echo_b"}
        os.kill(before["echo_b"], signal.SIGKILL)
        lines.wait_for(r"node 'echo_b' is not required and not respawned; leaving it stopped")
        assert sup.pids() == {"echo": before["echo"]} and sup.poll() is None
        assert sup.exit_codes()["echo_b"] == [-9] and sup.restarts() == {"echo": 0, "echo_b": 0}
    assert sup.poll() == 0 and sup.pids() == {} and sup.stop() == 0  # stopped by __exit__; stop() idempotent
    assert not pid_alive(before["echo"])


@pytest.mark.dds
@pytest.mark.timeout(90)
def test_api_forced_stop_skips_the_grace_periods(supervise):
    sup, lines = supervise(load_graph(FIXTURES / "graph_stubborn.yaml"))
    for name in ("polite", "deaf_int", "deaf_all"):
        lines.wait_for(rf"^\[{name}\] .*ready")
    t0 = time.monotonic()
    sup.request_stop(force=True)  # what a second Ctrl-C does
    assert sup.wait(timeout=5.0) == 0, lines.text()
    assert time.monotonic() - t0 < 1.5 and sup.pids() == {}
    assert "was killed by SIGKILL" in lines.text()


@pytest.mark.dds
@pytest.mark.timeout(90)
def test_api_backoff_doubles_up_to_the_cap_then_a_required_node_gives_up(supervise, tmp_path):
    path = crash_graph(tmp_path, args=["--crash-after", "0.1", "--exit-code", "4"], required=True,
                       respawn=True, respawn_delay=0.1, respawn_max_delay=0.3, max_respawns=3)
    sup, lines = supervise(load_graph(path))
    assert sup.wait(timeout=60) == 1, lines.text()
    text = lines.text()
    delays = re.findall(r"respawning 'crash' in ([\d.]+) s \(restart (\d) of 3\)", text)
    assert delays == [("0.10", "1"), ("0.20", "2"), ("0.30", "3")], text
    assert "required node 'crash' exited with code 4 (gave up after 3 respawns in a row)" in text
    assert len(lines.started()["crash"]) == 4 and sup.exit_codes()["crash"] == [4, 4, 4, 4]
    # each restart came no sooner than its back-off after the death
    deaths = lines.times(r"node 'crash' \(pid \d+\) exited with code 4")
    starts = lines.times(r"started node 'crash'")
    for k, delay in enumerate((0.1, 0.2, 0.3)):
        assert starts[k + 1] - deaths[k] >= delay - 0.01


@pytest.mark.dds
@pytest.mark.timeout(90)
def test_api_a_run_that_stays_up_resets_the_backoff(supervise, tmp_path):
    path = crash_graph(tmp_path, args=["--crash-after", "0.3"], respawn=True, respawn_delay=0.1,
                       respawn_max_delay=4.0, max_respawns=2)
    sup, lines = supervise(load_graph(path), stable_after=0.2)  # every run (>= 0.3 s) counts as stable
    # a third respawn although max_respawns is 2: a stable run resets the count as well as the delay
    wait_until(lambda: len(lines.times(r"respawning 'crash'")) >= 3, what="three respawns")
    delays = re.findall(r"respawning 'crash' in ([\d.]+) s \(restart (\d) of 2\)", lines.text())
    assert delays[:3] == [("0.10", "1")] * 3
    assert sup.stop() == 0 and sup.pids() == {}


@pytest.mark.dds
@pytest.mark.timeout(90)
def test_api_runs_a_module_node_with_its_env(supervise, tmp_path):
    (tmp_path / "p.yaml").write_text("/**:\n  ros__parameters: {prefix: 'mod: '}\n")
    path = tmp_path / "graph.yaml"
    path.write_text(yaml.safe_dump({"graph": {"name": "tmp"}, "nodes": [{
        "name": "echo_mod", "module": "echo_node", "params": "p.yaml", "env": {"PYTHONPATH": str(FIXTURES)}}]}))
    graph = load_graph(path)
    assert graph.command(graph.nodes[0])[1:3] == ["-m", "echo_node"]
    sup, lines = supervise(graph)
    lines.wait_for(r"^\[echo_mod\] .*\[echo_mod\]: ready: /in -> /out \(prefix 'mod: '")
    assert sup.stop() == 0


@pytest.mark.dds
@pytest.mark.timeout(120)
@pytest.mark.filterwarnings("ignore:module 'sre_:DeprecationWarning")  # lark, imported by rclpy
def test_echo_nodes_work_over_dds(supervise, ros_env):
    """A publisher and a subscriber in this process talk through the launched echo -> echo_b chain."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions
    from std_msgs.msg import String

    tag = uuid.uuid4().hex[:8]  # topics of this test only, should another run share the domain
    t_in, t_mid, t_out = f"/chatter_{tag}", f"/chatter_{tag}_echo", f"/chatter_{tag}_echo2"
    base = load_graph(FIXTURES / "graph_echo.yaml")
    graph = replace(base, nodes=(replace(base.node("echo"), remap={"in": t_in, "out": t_mid}),
                                 replace(base.node("echo_b"), remap={"in": t_mid, "out": t_out})))
    sup, lines = supervise(graph)

    context = Context()
    rclpy.init(context=context, domain_id=int(ros_env["ROS_DOMAIN_ID"]),
               signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = rclpy.create_node(f"probe_{tag}", context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        received: list[str] = []
        node.create_subscription(String, t_out, lambda msg: received.append(msg.data), 10)
        pub = node.create_publisher(String, t_in, 10)
        lines.wait_for(r"^\[echo\] .*ready")
        lines.wait_for(r"^\[echo_b\] .*ready")
        deadline, n = time.monotonic() + WAIT_S, 0
        while not received and time.monotonic() < deadline:  # publish until discovery has happened
            pub.publish(String(data=f"hello {n}"))
            n += 1
            t_next = time.monotonic() + 0.2
            while not received and time.monotonic() < t_next:
                executor.spin_once(timeout_sec=0.05)
        assert received, f"nothing came back on {t_out}; log:\n{lines.text()}"
        assert re.fullmatch(r"b: echo: hello \d+", received[0]), received
        executor.shutdown()
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
    assert sup.stop() == 0


# ----------------------------------------------------------------------------- lifetime (issue 16, item 5)
# Every node runs through gaitstab_ros/launch/child.py: SIGTERM when the launcher dies (parent-death signal),
# and a stop at any moment of its start-up is exit code 0 without a traceback.
CONFIG_GRAPH = Path(__file__).resolve().parents[2] / "config" / "graph.yaml"
REAL_NODES = ("leg_tracker", "com_estimator", "stability_predictor")
GONE_S = 5.0  # kill -9 of the launcher -> every node gone


def node_log_line(name: str) -> str:
    """A regex for the first rclpy log line of node ``name``: rclpy is up and the node has been built."""
    return rf"^\[{name}\] \[(INFO|WARN)\] \[[\d.]+\] \[{name}\]: "


def proc_maps(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/maps").read_text()
    except OSError:
        return ""


def blocked_signals(pid: int) -> int:
    """The process's blocked-signal mask (SigBlk in /proc/PID/status), 0 if it is gone."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return 0
    return int(re.search(r"^SigBlk:\s*([0-9a-f]+)", status, re.M)[1], 16)


def exit_line(name: str) -> str:
    return rf"^\[{LAUNCHER}\] node '{name}' \(pid \d+\) (exited with code -?\d+|was killed by \w+)"


def one_shot(graph):
    """``graph`` with every node neither respawned nor required, so one that stops is simply left stopped."""
    return replace(graph, nodes=tuple(replace(n, respawn=False, required=False) for n in graph.nodes))


def script_graph(tmp_path: Path, name: str, source: str) -> Path:
    """A one-node graph file running ``source`` as the script of node ``name``."""
    script = tmp_path / f"{name}.py"
    script.write_text(source)
    path = tmp_path / f"graph_{name}.yaml"
    path.write_text(yaml.safe_dump({"graph": {"name": "tmp"}, "nodes": [{"name": name, "executable": str(script)}]}))
    return path


# a module-level import that takes long (torch on a loaded machine): the node is stopped in the middle of it
SLOW_IMPORT = """\
import time
print("importing", flush=True)
deadline = time.monotonic() + 60
while time.monotonic() < deadline:
    time.sleep(0.01)
import rclpy
"""
# a node whose construction (declaring parameters, loading a model) takes long, under the project's runner
SLOW_BUILD = """\
import time
from gaitstab_nodes.runner import run_node

def factory():
    print("building", flush=True)
    time.sleep(60)

raise SystemExit(run_node(factory, "slow"))
"""


@pytest.mark.dds
@pytest.mark.timeout(150)
@pytest.mark.parametrize("graph, moment", [(FIXTURES / "graph_echo.yaml", "running"), (CONFIG_GRAPH, "starting"),
                                           (CONFIG_GRAPH, "running")], ids=["echo-running", "real-starting",
                                                                            "real-running"])
def test_cli_kill_9_of_the_launcher_takes_every_node_with_it(launch, graph, moment):
    proc, lines = launch(graph)
    names = [n.name for n in load_graph(graph).nodes]
    for name in names:
        lines.wait_for(rf"^\[{LAUNCHER}\] started node '{name}'")
        if moment == "running":  # up: rclpy initialised, node built (waited on one after the other)
            lines.wait_for(node_log_line(name) if graph == CONFIG_GRAPH else rf"^\[{name}\] .*ready", timeout=90)
    pids = [ps[0] for ps in lines.started().values()]
    assert len(pids) == len(names) and all(pid_alive(p) for p in pids), lines.text()

    proc.kill()  # kill -9: no handler runs, nothing is forwarded
    t0 = time.monotonic()
    assert proc.wait(timeout=10) == -signal.SIGKILL
    wait_until(lambda: not any(pid_alive(p) for p in pids), timeout=GONE_S,
               what=f"every node of {graph.name} gone after kill -9 of the launcher ({moment})")
    print(f"kill -9 of the launcher ({graph.name}, nodes {moment}) -> all {len(pids)} nodes gone in "
          f"{time.monotonic() - t0:.2f} s")


@pytest.mark.dds
@pytest.mark.timeout(120)
@pytest.mark.parametrize("graph, after", [(FIXTURES / "graph_echo.yaml", "first fork"),
                                          (CONFIG_GRAPH, "every fork")], ids=["echo-first-fork", "real-every-fork"])
def test_cli_sigint_while_the_nodes_start_is_a_clean_stop(launch, graph, after):
    proc, lines = launch(graph)
    names = [n.name for n in load_graph(graph).nodes]
    for name in names[: 1 if after == "first fork" else None]:
        lines.wait_for(rf"^\[{LAUNCHER}\] started node '{name}'")
    proc.send_signal(signal.SIGINT)
    rc = proc.wait(timeout=15)
    text = lines.text()
    assert rc == 0 and "Traceback" not in text, text
    lines.wait_for(rf"^\[{LAUNCHER}\] graph '\w+' stopped, exit code 0")
    started = lines.started()
    assert all(re.search(rf"node '{n}' \(pid {ps[0]}\) exited with code 0", text) for n, ps in started.items()), text
    assert not any(pid_alive(p) for ps in started.values() for p in ps)


@pytest.mark.dds
@pytest.mark.timeout(90)
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("phase", ["fork", "imports", "build"])
def test_a_node_stopped_during_its_start_exits_zero_without_traceback(supervise, tmp_path, phase, sig):
    """``fork``: right after the launcher forked it (the interpreter itself is starting); ``imports``: in the
    middle of a slow module-level import; ``build``: while run_node builds the node (parameters, model)."""
    source = {"fork": (FIXTURES / "echo_node.py").read_text(), "imports": SLOW_IMPORT, "build": SLOW_BUILD}[phase]
    sup, lines = supervise(load_graph(script_graph(tmp_path, "slow", source)))
    pid = sup.pids()["slow"]
    if phase != "fork":
        lines.wait_for(rf"^\[slow\] {'importing' if phase == 'imports' else 'building'}$")
    blocked = bool(blocked_signals(pid) & (1 << (sig - 1)))  # still before child.py's handler (fork only)
    t0 = time.monotonic()
    os.kill(pid, sig)
    lines.wait_for(exit_line("slow"))
    print(f"{sig.name} during {phase}{' (still blocked)' if blocked else ''}: the node exited in "
          f"{time.monotonic() - t0:.2f} s")
    text = lines.text()
    assert sup.exit_codes()["slow"] == [0], text
    assert "Traceback" not in text and "Error" not in text, text
    assert sup.wait(timeout=5) == 0  # the only node ended with 0 by itself: the graph is over, exit code 0


@pytest.mark.dds
@pytest.mark.timeout(150)
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_real_nodes_stopped_while_importing_exit_zero_without_traceback(supervise, sig):
    """Each node of config/graph.yaml gets the signal as soon as numpy is loaded in it: its module-level
    imports (numpy, rclpy, the messages, the core) are then running."""
    sup, lines = supervise(one_shot(load_graph(CONFIG_GRAPH)))
    pids = sup.pids()
    assert set(pids) == set(REAL_NODES)
    phases = {}
    pending = dict(pids)
    deadline = time.monotonic() + 60
    while pending and time.monotonic() < deadline:
        for name, pid in list(pending.items()):
            maps = proc_maps(pid)
            if not pid_alive(pid):  # fails the exit-code check below, with its log
                phases[name] = "exited before the signal"
            elif "numpy" in maps:
                phases[name] = "node built" if lines.times(node_log_line(name)) else \
                    "rclpy loaded" if "_rclpy_pybind11" in maps else "before rclpy"
                os.kill(pid, sig)
            else:
                continue
            del pending[name]
        time.sleep(0.005)
    assert not pending, f"numpy never loaded in {sorted(pending)}; log:\n{lines.text()}"
    for name in REAL_NODES:
        lines.wait_for(exit_line(name))
    print(f"{sig.name} while importing, at: {phases}")
    text = lines.text()
    assert sup.exit_codes() == {name: [0] for name in REAL_NODES}, text
    assert "Traceback" not in text, text
    assert sup.wait(timeout=5) == 0
