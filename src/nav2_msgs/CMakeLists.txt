# Fallback nav2_msgs: only the two navigation actions stipp sends (and the message one of them
# needs), with exactly the definitions of Nav2's Jazzy release:
#   repository  https://github.com/ros-navigation/navigation2
#   branch      jazzy, commit f4108e5b1c2bce804a1aa0c7be6673a8eb4a1501
#   files       nav2_msgs/action/NavigateThroughPoses.action (last changed in acea1ef2),
#               nav2_msgs/action/FollowWaypoints.action, nav2_msgs/msg/MissedWaypoint.msg
# The files are copied byte for byte (tests/contract/test_nav2_msgs.py checks their type
# hashes stay Jazzy's). Kilted changed the NavigateThroughPoses goal to nav_msgs/Goals, so the
# copy is pinned to Jazzy. tools/setup.sh builds this package only where no nav2_msgs is
# installed; where Nav2 is installed, its nav2_msgs is used and this one is skipped.
cmake_minimum_required(VERSION 3.8)
project(nav2_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(std_msgs REQUIRED)
find_package(action_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/MissedWaypoint.msg"
  "action/NavigateThroughPoses.action"
  "action/FollowWaypoints.action"
  DEPENDENCIES builtin_interfaces geometry_msgs std_msgs action_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
