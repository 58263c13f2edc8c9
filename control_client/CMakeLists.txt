# The control client process: library (tests use it in-process) + main.
vgrasp_add_library(NAME control_client_lib
  SOURCES src/vision_link.cpp
  PUBLIC_DEPS vgrasp::net vgrasp::io vgrasp::common)
vgrasp_add_executable(NAME control_client SOURCES src/main.cpp DEPS vgrasp::control_client_lib CLI11::CLI11)
