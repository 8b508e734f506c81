"""Message fields -> core types, one module per message family (issue 17: one message path).

Each function takes any object with the message's fields — an rclpy message in a node, a rosbags message in
an offline tool — so a node and its offline twin cannot decode an input differently. Nothing here imports
rclpy or rosbags. ``laser``: sensor_msgs/LaserScan; ``camera``: CameraInfo, depth Image, RGB Image,
gaitstab_msgs/BodyKeypoints; ``tf``: tf2_msgs/TFMessage. The other direction (core types -> rclpy messages)
is ``gaitstab_nodes.convert``.
"""
