<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<!-- Installed as <prefix>/share/gaitstab_nodes/package.xml with the ament index marker and the executables
     lib/gaitstab_nodes/<node> (pyproject.toml [tool.setuptools.data-files]; docs/ros2.md). The nodes run on the
     ROS 2 Jazzy wheels of the Python environment they are installed in (requirements.lock), not on a sourced
     ROS 2 install: these dependencies say what they use, rosdep installs none of them. -->
<package format="3">
  <name>gaitstab_nodes</name>
  <version>0.1.0</version>
  <description>Fall-risk alarms for robotic-rollator users: leg tracker (laser), centre-of-mass estimator (RGB-D),
    optional MediaPipe pose detector and LSTM gait stability predictor, as ROS 2 Jazzy nodes.</description>
  <maintainer email="dev@gaitstab.invalid">gaitstab developers</maintainer>
  <license>BSD-3-Clause</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>gaitstab_msgs</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
