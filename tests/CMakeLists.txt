include(GoogleTest)
# Pure-algorithm tests: one executable per *_test.cpp under tests/common/<area>/.
vgrasp_add_tests(GLOB ${CMAKE_CURRENT_SOURCE_DIR}/common/*/*_test.cpp DEPS vgrasp::common LABELS unit)

if(NOT VGRASP_COMMON_ONLY)
  vgrasp_add_tests(GLOB ${CMAKE_CURRENT_SOURCE_DIR}/proto/*_test.cpp DEPS vgrasp::proto LABELS unit)
  vgrasp_add_tests(GLOB ${CMAKE_CURRENT_SOURCE_DIR}/io/*_test.cpp DEPS vgrasp::io LABELS unit)
endif()
