# A ROS 2 interface package (colcon build in a ROS 2 workspace): not part of the vgrasp build.
cmake_minimum_required(VERSION 3.8)
project(vgrasp_msgs)
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/MarkerCorner.msg"
  "msg/MarkerObservation.msg"
  "msg/WalkStep.msg"
  "msg/BehaviourState.msg"
  "msg/SetTarget.msg"
  "msg/BehaviourCommand.msg"
  "msg/CommandResult.msg"
  DEPENDENCIES std_msgs geometry_msgs)
ament_export_dependencies(rosidl_default_runtime)
ament_package()
