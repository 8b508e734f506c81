"""The node process life cycle (nodes/runner.py): stops asked for at any point exit cleanly, crashes do not hide."""

import signal

import pytest
import rclpy
from rclpy.node import Node

from nodes.runner import StartupError, run_node


@pytest.fixture(autouse=True)
def _restore_sigint():
    handler = signal.getsignal(signal.SIGINT)
    yield
    signal.signal(signal.SIGINT, handler)


def test_a_stop_while_the_node_is_built_exits_zero():
    def factory():
        rclpy.shutdown()  # what rclpy's SIGINT handler does when the signal comes during start-up
        return Node("test_runner_node")  # fails: the context is no longer valid

    assert run_node(factory, "test_runner_node", args=[]) == 0
    assert not rclpy.ok()


def test_a_startup_error_exits_two_with_its_message(capsys):
    def factory():
        raise StartupError("no model file")

    assert run_node(factory, "test_runner_node", args=[]) == 2
    assert "no model file" in capsys.readouterr().err


def test_a_crash_while_building_is_not_taken_for_a_stop():
    def factory():
        raise ValueError("a bug")

    with pytest.raises(ValueError, match="a bug"):
        run_node(factory, "test_runner_node", args=[])
    assert not rclpy.ok()  # rclpy is shut down all the same
