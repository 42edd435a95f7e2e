<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>stipp_planner</name>
  <version>0.1.0</version>
  <description>Spatiotemporal informative path planning (IIG-ST, Booth and Carpin): the spatiotemporal GP core, the IIG-ST tree planner and baselines, evaluation, bag I/O, and the mapper, planner, coverage, recorder, replay and evaluate nodes.</description>
  <maintainer email="stipp@example.org">stipp developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <!-- stipp_msgs: the messages and the shared contract (stipp_contract). -->
  <exec_depend>stipp_msgs</exec_depend>
  <exec_depend>nav2_msgs</exec_depend>
  <!-- No stipp_field_sim: the planner, mapper, coverage, recorder, replay and evaluate nodes do
       not import it (tests/nodes/test_without_simulator.py runs planner and mapper without it).
       The simulated commands (survey, experiments, fleet), land_mask 'ocean' / 'netcdf:' and
       launch/survey.launch.py (which starts field_sim) use it when they run: install
       stipp_field_sim (build the whole workspace) for them. -->
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-torch</exec_depend>
  <!-- matplotlib: the evaluate command's report PNG and GIF (nodes/evaluate_cli.py,
       evaluation/animation.py) and the experiments' plots import it, inside the functions that
       draw; the planner and mapper nodes do not. -->
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-zstandard</exec_depend>
  <exec_depend>python3-lz4</exec_depend>
  <!-- GPS vehicles (docs/gps.md): fixes, the lat/lon area and the WGS-84 plan. -->
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geographic_msgs</exec_depend>
  <exec_depend>python3-pyproj</exec_depend>
  <exec_depend>python3-shapely</exec_depend>
  <!-- pip-only on ROS installs: gpytorch, rosbags, mcap, mcap-ros2-support (see README) -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
