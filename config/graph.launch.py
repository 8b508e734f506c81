"""The gaitstab graph for ``ros2 launch``, where a ROS 2 Jazzy install (with launch_ros) is sourced and the venv
prefix is on AMENT_PREFIX_PATH (docs/ros2.md)::

    ros2 launch config/graph.launch.py [use_sim_time:=true] [with_detector:=true]

The same nodes, parameter files, remaps and respawn policy as ``config/graph.yaml`` (what ``gaitstab launch``
starts); ``with_detector:=true`` adds the pose_detector of ``config/graph_with_detector.yaml``.
tests/unit/test_ros_surface.py compares this file with both. What launch cannot express: the graph files'
respawn back-off (``respawn_max_delay``: here every respawn waits ``respawn_delay``); a required node that
has used up its respawns shuts the launch down, but ``ros2 launch`` still exits 0 (``gaitstab launch``: 1).
"""

import os

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, Shutdown
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

CONFIG = os.path.dirname(os.path.abspath(__file__))  # the params files lie beside this file
RESPAWN_DELAY = 0.5  # [s] graph.yaml: respawn_delay
MAX_RESPAWNS = 10  # graph.yaml: max_respawns


def _shutdown_when_spent(name):
    """``on_exit`` of a required node: shut the launch down on the exit after its last respawn."""
    exits = 0

    def on_exit(event, context):
        nonlocal exits
        exits += 1
        if exits > MAX_RESPAWNS:
            return [Shutdown(reason=f"required node {name} exited {exits} times")]
        return None

    return on_exit


def _node(name, params_file, required, condition=None, remappings=()):
    """One node of the graph: executable ``lib/gaitstab_nodes/<name>``, its params file, use_sim_time last."""
    return Node(
        package="gaitstab_nodes", executable=name, name=name, output="screen",
        parameters=[os.path.join(CONFIG, params_file), {"use_sim_time": LaunchConfiguration("use_sim_time")}],
        remappings=list(remappings),
        respawn=True, respawn_delay=RESPAWN_DELAY, respawn_max_retries=MAX_RESPAWNS,
        on_exit=_shutdown_when_spent(name) if required else None,
        condition=condition,
    )


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument("use_sim_time", default_value="false",
                              description="use /clock (a replay publishes it), as graph.yaml's use_sim_time"),
        DeclareLaunchArgument("with_detector", default_value="false",
                              description="also start the MediaPipe pose_detector (graph_with_detector.yaml)"),
        _node("leg_tracker", "leg_tracker.yaml", required=True),
        _node("com_estimator", "com_estimator.yaml", required=True),
        _node("stability_predictor", "stability_predictor.yaml", required=True),
        _node("pose_detector", "pose_detector.yaml", required=False,
              condition=IfCondition(LaunchConfiguration("with_detector"))),
    ])
