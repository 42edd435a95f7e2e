cmake_minimum_required(VERSION 3.8)
project(stipp_msgs)

find_package(ament_cmake REQUIRED)
find_package(ament_cmake_python REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(builtin_interfaces REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Sample.msg"
  "msg/SampleArray.msg"
  "msg/FieldGrid.msg"
  "msg/GPHyperparameters.msg"
  "msg/PlannerStatus.msg"
  "msg/SurveyConfig.msg"
  "srv/QueryPosterior.srv"
  DEPENDENCIES std_msgs builtin_interfaces
)

# stipp_contract: the Python contract planner, mapper and simulator share (errors, topic names,
# QoS, conversions, the sample type, the segment check), installed beside the messages so that
# the robot side (stipp_planner) never depends on the simulator (stipp_field_sim).
ament_python_install_package(stipp_contract)
# The Fast DDS profile every node applies to stay on loopback (stipp_contract.ros_io).
install(FILES config/fastdds_loopback.xml DESTINATION share/${PROJECT_NAME}/config)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
