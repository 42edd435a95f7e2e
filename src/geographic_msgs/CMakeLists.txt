# Fallback build of geographic_msgs (ros-geographic-info/geographic_info, branch ros2, 1.0.5,
# commit 2a0ae99219645b8d29772b997ef31f8e17345d52): only the messages stipp publishes
# (GeoPath and what it contains), copied unchanged. tools/setup.sh builds it only where no
# geographic_msgs is installed; with a ROS install use the distribution's package instead.
cmake_minimum_required(VERSION 3.5)
project(geographic_msgs)

find_package(ament_cmake REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(rosidl_default_generators REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/GeoPath.msg"
  "msg/GeoPoint.msg"
  "msg/GeoPose.msg"
  "msg/GeoPoseStamped.msg"
  DEPENDENCIES geometry_msgs std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
