cmake_minimum_required(VERSION 3.8)
project(dps_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/VesselState.msg"
  "msg/ControlForce.msg"
  "msg/Reference.msg"
  "msg/ControllerStatus.msg"
  "msg/EnvironmentForce.msg"
  "msg/ThrusterCommand.msg"
  "msg/ThrusterState.msg"
  "msg/ThrustAllocation.msg"
  "msg/SensorMeasurement.msg"
  "msg/SelectorStatus.msg"
  "msg/ControllerHeartbeat.msg"
  "msg/ControllerState.msg"
  "srv/GetControllerState.srv"
  DEPENDENCIES std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
