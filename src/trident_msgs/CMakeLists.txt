cmake_minimum_required(VERSION 3.8)
project(trident_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/GaitPulse.msg"
  "msg/PulseStatus.msg"
  "msg/MotorState.msg"
  "msg/MarkerSet.msg"
  "msg/JumpMetrics.msg"
  "msg/Obstacle.msg"
  "msg/GaitState.msg"
  "msg/SteerPlan.msg"
  "msg/BackendState.msg"
  "msg/TelemetryBatch.msg"
  "srv/SetGait.srv"
  "action/Steer.action"
  DEPENDENCIES builtin_interfaces std_msgs geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
