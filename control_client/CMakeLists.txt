# The control client process: library (tests use it in-process) + main.
vgrasp_add_library(NAME control_client_lib
  SOURCES src/vision_link.cpp src/robot_interface.cpp src/sim_robot.cpp src/client_config.cpp src/behaviour.cpp src/behaviour_gaze.cpp src/behaviour_approach.cpp src/behaviour_reach.cpp src/plot_data.cpp src/observer_port.cpp
  PUBLIC_DEPS vgrasp::net vgrasp::io vgrasp::common opencv_imgproc opencv_imgcodecs)
vgrasp_add_executable(NAME control_client SOURCES src/main.cpp DEPS vgrasp::control_client_lib CLI11::CLI11)
