cmake_minimum_required(VERSION 3.20)
project(gaitstab_msgs)

# Built against the ROS 2 Jazzy PyPI wheels living in a Python venv: CMAKE_PREFIX_PATH and
# AMENT_PREFIX_PATH must point at the venv prefix (the Makefile / pyproject set them).
find_package(Python3 REQUIRED COMPONENTS Interpreter Development NumPy)
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(builtin_interfaces REQUIRED)

include(${CMAKE_CURRENT_LIST_DIR}/../wheel_fixups.cmake)
gaitstab_point_wheel_targets_at_this_python(std_msgs builtin_interfaces)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/LegState.msg"
  "msg/GaitState.msg"
  "msg/Keypoint.msg"
  "msg/BodyKeypoints.msg"
  "msg/CenterOfMass.msg"
  "msg/FallRisk.msg"
  DEPENDENCIES std_msgs builtin_interfaces
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
