"""The first code of every node process the launcher starts: ``python child.py LAUNCHER_PID NODE_COMMAND...``.

``NODE_COMMAND`` is what :meth:`Graph.command <gaitstab_ros.launch.graph.Graph.command>` gives after the
interpreter (``-m MODULE ARGS...`` or ``SCRIPT ARGS...``). The :class:`~gaitstab_ros.launch.Supervisor` runs
this file by path, so it works with any interpreter and imports nothing but the standard library. Before
the node's own code (and its rclpy / numpy / torch imports) runs, it

1. asks the kernel for SIGTERM when the launcher goes (``prctl(PR_SET_PDEATHSIG, SIGTERM)``; "the launcher"
   is the supervisor's monitor thread, which forked this process and lives as long as the graph). This holds
   for a ``kill -9`` of the launcher too. If the launcher died before the call, ``getppid()`` is no longer
   ``LAUNCHER_PID`` and the process exits at once (code 1, with a line saying so);
2. installs the start-up stop handler: SIGINT or SIGTERM end the process with exit code 0 and no traceback
   (in the middle of an import at once, elsewhere by ``SystemExit(0)``; a second signal at once). The
   launcher forks with both signals blocked, so one sent before this point is only pending; it is unblocked
   here and acted on. ``gaitstab_nodes.runner.run_node`` installs the node's own handling when it starts;
3. runs the node exactly as ``python -m MODULE`` / ``python SCRIPT`` would (``sys.argv``, ``sys.path[0]``
   and ``__main__`` as Python sets them), in this same process: the pid the launcher knows is the node's.

A node started by hand does not come through here and behaves as before.
"""

import os
import runpy
import signal
import sys

PR_SET_PDEATHSIG = 1  # <linux/prctl.h>
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
_stopping = False


def _importing(frame) -> bool:
    """Whether the interrupted code is inside an import (the import machinery is on its stack)."""
    while frame is not None:
        if frame.f_code.co_filename.startswith("<frozen importlib"):
            return True
        frame = frame.f_back
    return False


def _exit_now() -> None:
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError, AttributeError):  # a closed or broken pipe: nothing to keep
            pass
    os._exit(0)


def _on_stop_signal(_signum, frame):
    """Start-up stop, exit code 0 without a traceback. Inside an import the process ends at once: an exception
    raised there can come out as another one (C code importing a module, such as numpy's extension importing
    datetime, turns it into an ImportError). Elsewhere SystemExit unwinds (finally blocks run); a repeated
    signal ends the process at once."""
    global _stopping
    if _stopping or _importing(frame):
        _exit_now()
    _stopping = True
    raise SystemExit(0)


def set_parent_death_signal(launcher_pid: int) -> None:
    """SIGTERM to this process when its parent goes; exit now if the parent has already gone."""
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        if libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0) != 0:
            raise OSError(ctypes.get_errno(), os.strerror(ctypes.get_errno()))
    except (ImportError, OSError, AttributeError) as exc:  # not Linux: nodes outlive a killed launcher
        print(f"cannot set the parent-death signal ({exc}); this node will outlive a killed launcher",
              file=sys.stderr, flush=True)
    if os.getppid() != launcher_pid:  # the launcher died before prctl (no signal will come), or a wrong pid
        try:
            print(f"not starting: the parent is pid {os.getppid()}, not the launcher (pid {launcher_pid}): "
                  "the launcher has died, or the interpreter was not exec'd by it", file=sys.stderr, flush=True)
        except OSError:  # its pipe went with it
            pass
        os._exit(1)


def main(argv: list) -> None:
    if len(argv) < 3 or not argv[1].isdigit() or (argv[2] == "-m" and len(argv) < 4):
        sys.exit("usage: child.py LAUNCHER_PID (-m MODULE | SCRIPT) [ARGS...]")
    set_parent_death_signal(int(argv[1]))
    for sig in STOP_SIGNALS:
        signal.signal(sig, _on_stop_signal)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)  # a signal that came meanwhile acts here
    # Python put this file's folder first on sys.path (unless safe_path is on: then it adds nothing for -m or a
    # script either); the node gets what `python -m MODULE` (the working directory) or `python SCRIPT` would
    ours = sys.path[0] == os.path.dirname(os.path.abspath(__file__)) if sys.path else False
    if argv[2] == "-m":
        module = argv[3]
        sys.argv = ["-m", *argv[4:]]  # run_module puts the module's file in argv[0], as -m does
        if ours:
            sys.path[0] = os.getcwd()
        runpy.run_module(module, run_name="__main__", alter_sys=True)
    else:
        script = argv[2]
        sys.argv = [script, *argv[3:]]
        if ours:
            sys.path[0] = os.path.dirname(os.path.abspath(script))
        runpy.run_path(script, run_name="__main__")


if __name__ == "__main__":
    main(sys.argv)
