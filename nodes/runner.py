"""How every gaitstab node process starts and stops: one place for rclpy's life cycle.

``run_node(factory, name)`` initialises rclpy, builds the node (a :class:`StartupError` — bad parameters,
missing model — ends the process with its message and exit code 2), spins until SIGINT/SIGTERM or an
external shutdown (a clean exit 0, also when the signal comes while rclpy starts or the node is being built),
and always destroys the node and shuts rclpy down.

Signals: from its first line to its clean-up, SIGINT and SIGTERM both raise ``KeyboardInterrupt`` in the
main thread (rclpy's own handlers, installed by ``rclpy.init``, shut the context down and then call these);
during the clean-up further ones are ignored (the launcher's SIGKILL bounds a clean-up that hangs), and the
previous handlers are back when ``run_node`` returns. The module-level imports of a node run before
``run_node``: under ``gaitstab launch`` they are covered by ``gaitstab_ros/launch/child.py`` (a stop then is
exit code 0 too, and the node gets SIGTERM when the launcher dies, even by ``kill -9``).
"""

from __future__ import annotations

import signal
import sys
from typing import Callable

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from gaitstab_ros.launch.dds import apply_discovery_profile

_STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class StartupError(RuntimeError):
    """The node cannot start (its message is printed for the user, exit code 2)."""


def run_node(factory: Callable[[], Node], name: str, on_exit: Callable[[Node], None] | None = None,
             args: list[str] | None = None) -> int:
    cleaning_up = False

    def on_stop_signal(_signum, _frame):
        if not cleaning_up:
            raise KeyboardInterrupt

    # from here on a stop is a KeyboardInterrupt (rclpy.init chains its own handlers to these)
    previous = {sig: signal.signal(sig, on_stop_signal) for sig in _STOP_SIGNALS}
    node = executor = None
    try:
        apply_discovery_profile()  # before rclpy.init: Fast DDS reads it with its first participant
        rclpy.init(args=sys.argv if args is None else args)
        # the executor exists before the node says it is ready, so a SIGINT from then on ends spin()
        executor = SingleThreadedExecutor()
        try:
            node = factory()
        except StartupError as exc:
            print(f"[{name}] cannot start: {exc}", file=sys.stderr, flush=True)
            return 2
        except Exception:
            # SIGINT/SIGTERM while the node was being built: rclpy's handler shut the context down, so
            # creating the node (or one of its entities) failed; that is a requested stop, not a crash
            if not rclpy.ok():
                return 0
            raise
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):  # SIGINT/SIGTERM at any point: a clean exit
        pass
    finally:
        cleaning_up = True
        try:
            if node is not None:
                if on_exit is not None:
                    on_exit(node)
                node.destroy_node()
            if executor is not None:
                executor.shutdown()
            rclpy.try_shutdown()
        finally:
            for sig, handler in previous.items():  # None: one set outside Python, not restorable
                signal.signal(sig, signal.SIG_DFL if handler is None else handler)
    return 0
