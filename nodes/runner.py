"""How every gaitstab node process starts and stops: one place for rclpy's life cycle.

``run_node(factory, name)`` initialises rclpy, builds the node (a :class:`StartupError` — bad parameters,
missing model — ends the process with its message and exit code 2), spins until SIGINT/SIGTERM or an
external shutdown (a clean exit 0, also when the signal comes while rclpy starts or the node is being built),
and always destroys the node and shuts rclpy down. ``run_nodes(components)`` is the same for several nodes in one
process on one executor (composed mode, ``gaitstab_nodes.container``): each :class:`Component` is built in turn,
and a StartupError of a required one ends the process the same way.

Signals: from its first line to its clean-up, SIGINT and SIGTERM both raise ``KeyboardInterrupt`` in the
main thread (rclpy's own handlers, installed by ``rclpy.init``, shut the context down and then call these);
during the clean-up further ones are ignored (the launcher's SIGKILL bounds a clean-up that hangs), and the
previous handlers are back when ``run_node`` / ``run_nodes`` returns. The module-level imports of a node run before
``run_node``: under ``gaitstab launch`` they are covered by ``gaitstab_ros/launch/child.py`` (a stop then is
exit code 0 too, and the node gets SIGTERM when the launcher dies, even by ``kill -9``).
"""

from __future__ import annotations

import gc
import signal
import sys
from contextlib import ExitStack
from dataclasses import dataclass
from typing import Callable, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from gaitstab_ros.launch.dds import apply_discovery_profile

_STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class StartupError(RuntimeError):
    """The node cannot start (its message is printed for the user, exit code 2)."""


@dataclass(frozen=True)
class Component:
    """One node to run: its name (for messages), ``factory()`` that builds it, what to do with it at exit (before
    it is destroyed), and whether the process must end when it cannot start (``required``). Each node module has
    one, ``COMPONENT``, whose factory also takes ``cli_args`` (the node's own ROS arguments, composed mode:
    ``gaitstab_nodes.container``)."""

    name: str
    factory: Callable[..., Node]
    on_exit: Callable[[Node], None] | None = None
    required: bool = True


def run_node(factory: Callable[[], Node], name: str, on_exit: Callable[[Node], None] | None = None,
             args: list[str] | None = None) -> int:
    return run_nodes([Component(name, factory, on_exit)], args=args)


def run_nodes(components: Sequence[Component], args: list[str] | None = None) -> int:
    """Build ``components`` in order in one rclpy context and spin them on one SingleThreadedExecutor (in that
    order: when several callbacks are ready at once, the first node's go first). A required component's
    :class:`StartupError` ends the process (exit code 2, after the nodes built so far are destroyed); one that is
    not required is left out, the others run. ``args``: rclpy.init's (default ``sys.argv``)."""
    cleaning_up = False

    def on_stop_signal(_signum, _frame):
        if not cleaning_up:
            raise KeyboardInterrupt

    # from here on a stop is a KeyboardInterrupt (rclpy.init chains its own handlers to these)
    previous = {sig: signal.signal(sig, on_stop_signal) for sig in _STOP_SIGNALS}
    built: list[tuple[Node, Component]] = []
    executor = None
    try:
        apply_discovery_profile()  # before rclpy.init: Fast DDS reads it with its first participant
        rclpy.init(args=sys.argv if args is None else args)
        # the executor exists before a node says it is ready, so a SIGINT from then on ends spin()
        executor = SingleThreadedExecutor()
        for component in components:
            try:
                node = component.factory()
            except StartupError as exc:
                print(f"[{component.name}] cannot start: {exc}", file=sys.stderr, flush=True)
                if component.required:
                    return 2
                print(f"[{component.name}] is not required: the others run without it", file=sys.stderr, flush=True)
                gc.collect()  # the half-built node (its callbacks refer to it) goes now, not at a later collection
                continue
            except Exception:
                # SIGINT/SIGTERM while the node was being built: rclpy's handler shut the context down, so
                # creating the node (or one of its entities) failed; that is a requested stop, not a crash
                if not rclpy.ok():
                    return 0
                raise
            built.append((node, component))
            executor.add_node(node)
        if not built:
            return 2
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):  # SIGINT/SIGTERM at any point: a clean exit
        pass
    finally:
        cleaning_up = True
        try:
            with ExitStack() as stack:  # every node's clean-up runs, even if one of them raises
                stack.callback(rclpy.try_shutdown)
                if executor is not None:
                    stack.callback(executor.shutdown)
                for node, component in built:  # unwound last first
                    stack.callback(node.destroy_node)
                    if component.on_exit is not None:
                        stack.callback(component.on_exit, node)
        finally:
            for sig, handler in previous.items():  # None: one set outside Python, not restorable
                signal.signal(sig, signal.SIG_DFL if handler is None else handler)
    return 0
