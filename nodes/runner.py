"""How every gaitstab node process starts and stops: one place for rclpy's life cycle.

``run_node(factory, name)`` initialises rclpy, builds the node (a :class:`StartupError` — bad parameters,
missing model — ends the process with its message and exit code 2), spins until SIGINT/SIGTERM or an
external shutdown (a clean exit 0, also when the signal comes while the node is being built), and always
destroys the node and shuts rclpy down.
"""

from __future__ import annotations

import signal
import sys
from typing import Callable

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node


class StartupError(RuntimeError):
    """The node cannot start (its message is printed for the user, exit code 2)."""


def run_node(factory: Callable[[], Node], name: str, on_exit: Callable[[Node], None] | None = None,
             args: list[str] | None = None) -> int:
    signal.signal(signal.SIGINT, signal.default_int_handler)  # from here on rclpy's own SIGINT handling
    node = executor = None
    try:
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
    except (KeyboardInterrupt, ExternalShutdownException):  # SIGINT at any point: a clean exit
        pass
    finally:
        if node is not None:
            if on_exit is not None:
                on_exit(node)
            node.destroy_node()
        if executor is not None:
            executor.shutdown()
        rclpy.try_shutdown()
    return 0
