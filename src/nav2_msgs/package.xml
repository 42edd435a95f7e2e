<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>nav2_msgs</name>
  <version>1.3.13</version>
  <description>Fallback subset of Nav2's nav2_msgs (Jazzy): the NavigateThroughPoses and FollowWaypoints actions and the MissedWaypoint message, copied unchanged from ros-navigation/navigation2 branch jazzy (commit f4108e5b1c2bce804a1aa0c7be6673a8eb4a1501). Built by stipp's tools/setup.sh only where no nav2_msgs is installed.</description>
  <maintainer email="stipp@example.org">stipp developers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>builtin_interfaces</depend>
  <depend>geometry_msgs</depend>
  <depend>std_msgs</depend>
  <depend>action_msgs</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
