# libFuzzer targets (clang only): scripts/fuzz builds and runs them.
foreach(target codec calibration model config client_config session model_request)
  add_executable(${target}_fuzz ${target}_fuzz.cpp)
  target_compile_options(${target}_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(${target}_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
endforeach()
target_link_libraries(codec_fuzz PRIVATE vgrasp::proto)
target_link_libraries(calibration_fuzz PRIVATE vgrasp::io)
target_link_libraries(model_fuzz PRIVATE vgrasp::io vgrasp::stereo_experiments)
target_link_libraries(config_fuzz PRIVATE vgrasp::io)
# The control client's config loader, compiled on its own (control_client_lib needs net).
target_sources(client_config_fuzz PRIVATE ${PROJECT_SOURCE_DIR}/control_client/src/client_config.cpp)
target_include_directories(client_config_fuzz PRIVATE ${PROJECT_SOURCE_DIR}/control_client/include)
target_link_libraries(client_config_fuzz PRIVATE vgrasp::common yaml-cpp fmt::fmt)
# The protocol's state machine without sockets (net_protocol has no coroutines).
target_link_libraries(session_fuzz PRIVATE vgrasp::net_protocol)
# The modelling service's request answering, compiled on its own (the service needs net).
target_sources(model_request_fuzz PRIVATE ${PROJECT_SOURCE_DIR}/vision_server/src/model_answer.cpp)
target_include_directories(model_request_fuzz PRIVATE ${PROJECT_SOURCE_DIR}/vision_server/include)
target_link_libraries(model_request_fuzz PRIVATE vgrasp::io vgrasp::proto vgrasp::stereo_experiments)
