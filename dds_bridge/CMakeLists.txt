# dds_bridge: the project's data as ROS 2 topics on DDS (Eclipse Cyclone DDS, C API).
# The ROS 2 types at the DDS level (idl/), compiled by Cyclone's idlc: final structs,
# no XTypes type information (rmw_cyclonedds matches by type name, XCDR1).
idlc_generate(TARGET vgrasp_dds_types FILES idl/ros2_msgs.idl idl/vgrasp_msgs.idl
  INCLUDES ${CMAKE_CURRENT_SOURCE_DIR}/idl DEFAULT_EXTENSIBILITY final NO_TYPE_INFO)
# Compiled once here (the INTERFACE sources of vgrasp_dds_types stay private to it).
add_library(vgrasp_dds_types_lib STATIC)
target_link_libraries(vgrasp_dds_types_lib PRIVATE vgrasp_dds_types PUBLIC CycloneDDS::ddsc)
target_include_directories(vgrasp_dds_types_lib PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
add_dependencies(vgrasp_dds_types_lib vgrasp_dds_types_generate)
set_target_properties(vgrasp_dds_types_lib PROPERTIES POSITION_INDEPENDENT_CODE ON LINKER_LANGUAGE C)

vgrasp_add_library(NAME dds_bridge_lib
  SOURCES src/dds.cpp src/ros_messages.cpp src/bridge.cpp
  PUBLIC_DEPS vgrasp_dds_types_lib vgrasp::net vgrasp::io vgrasp::common)
vgrasp_add_executable(NAME dds_bridge SOURCES src/main.cpp DEPS vgrasp::dds_bridge_lib CLI11::CLI11)
vgrasp_add_executable(NAME dds_tool SOURCES src/dds_tool.cpp DEPS vgrasp::dds_bridge_lib CLI11::CLI11 nlohmann_json::nlohmann_json)
