<?xml version="1.0" encoding="utf-8"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>geographic_msgs</name>
  <version>1.0.5</version>
  <description>
    Fallback subset of geographic_msgs (ros-geographic-info/geographic_info, branch ros2):
    GeoPath, GeoPoseStamped, GeoPose and GeoPoint, unchanged. Built by tools/setup.sh only where
    no geographic_msgs is installed.
  </description>
  <maintainer email="stipp@example.org">stipp developers</maintainer>
  <license>BSD</license>
  <url type="repository">https://github.com/ros-geographic-info/geographic_info.git</url>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <exec_depend>rosidl_default_runtime</exec_depend>

  <depend>geometry_msgs</depend>
  <depend>std_msgs</depend>

  <member_of_group>rosidl_interface_packages</member_of_group>
  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
