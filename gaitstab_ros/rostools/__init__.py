"""ROS-side tools that are not nodes: the lockstep replay driver, the doctor's ROS checks, raw CDR <-> rclpy.

The one package under gaitstab_ros that imports rclpy (tests/unit/test_packaging.py); the CLI imports it lazily."""
