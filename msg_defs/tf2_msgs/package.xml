<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>tf2_msgs</name>
  <version>0.1.0</version>
  <description>The one message of ROS 2 Jazzy's tf2_msgs that gaitstab needs, tf2_msgs/msg/TFMessage (what /tf and
    /tf_static carry), built from the same definition so that its type hash is Jazzy's: there is no tf2_msgs
    wheel on PyPI. Installed into gaitstab's venv only (make setup); a system tf2_msgs is the same type.</description>
  <maintainer email="dev@gaitstab.invalid">gaitstab developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <depend>geometry_msgs</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
