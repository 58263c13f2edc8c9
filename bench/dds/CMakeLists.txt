vgrasp_add_executable(NAME dds_bench SOURCES dds_bench.cpp DEPS vgrasp::dds_bridge_lib)
target_compile_definitions(dds_bench PRIVATE VGRASP_DDS_BRIDGE_BIN="$<TARGET_FILE:dds_bridge>")
add_dependencies(dds_bench dds_bridge)
