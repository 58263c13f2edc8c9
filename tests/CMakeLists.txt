include(GoogleTest)
# Pure-algorithm tests: one executable per *_test.cpp under tests/common/<area>/.
vgrasp_add_tests(GLOB ${CMAKE_CURRENT_SOURCE_DIR}/common/*/*_test.cpp DEPS vgrasp::common LABELS unit)
