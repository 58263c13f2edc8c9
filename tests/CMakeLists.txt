include(GoogleTest)
# Pure-algorithm tests: one executable per *_test.cpp under tests/common/<area>/.
vgrasp_add_tests(GLOB ${CMAKE_CURRENT_SOURCE_DIR}/common/*/*_test.cpp DEPS vgrasp::common LABELS unit)

if(NOT VGRASP_COMMON_ONLY)
  vgrasp_add_tests(GLOB ${CMAKE_CURRENT_SOURCE_DIR}/proto/*_test.cpp DEPS vgrasp::proto LABELS unit)
  vgrasp_add_tests(GLOB ${CMAKE_CURRENT_SOURCE_DIR}/io/*_test.cpp DEPS vgrasp::io LABELS unit)
endif()

if(NOT VGRASP_COMMON_ONLY)
  # Loopback integration tests: real servers on ephemeral ports, real clients.
  vgrasp_add_tests(GLOB ${CMAKE_CURRENT_SOURCE_DIR}/net/*_test.cpp
    DEPS vgrasp::vision_server_lib vgrasp::control_client_lib vgrasp::inspect_lib LABELS integration TIMEOUT 120)
endif()
