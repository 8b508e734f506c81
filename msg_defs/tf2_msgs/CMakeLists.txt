cmake_minimum_required(VERSION 3.20)
project(tf2_msgs)

# tf2_msgs/msg/TFMessage only (the type of /tf and /tf_static), from the same definition as ROS 2 Jazzy's
# tf2_msgs, so the generated type (and its RIHS01 type hash) is Jazzy's. Built like msg_defs/gaitstab_msgs
# against the ROS 2 Jazzy PyPI wheels in a Python venv: CMAKE_PREFIX_PATH and AMENT_PREFIX_PATH must point
# at the venv prefix (the Makefile sets them).
find_package(Python3 REQUIRED COMPONENTS Interpreter Development NumPy)
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(std_msgs REQUIRED)
find_package(builtin_interfaces REQUIRED)

include(${CMAKE_CURRENT_LIST_DIR}/../wheel_fixups.cmake)
gaitstab_point_wheel_targets_at_this_python(geometry_msgs std_msgs builtin_interfaces)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TFMessage.msg"
  DEPENDENCIES geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
