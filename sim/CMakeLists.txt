# The simulator: the world (pure: robot model, box, camera rendering, judge) and its
# network side, plus the robot_sim process.
vgrasp_add_library(NAME sim_world SOURCES src/world.cpp PUBLIC_DEPS vgrasp::common)
vgrasp_add_library(NAME sim_server SOURCES src/sim_server.cpp PUBLIC_DEPS vgrasp::sim_world vgrasp::net vgrasp::io)
vgrasp_add_executable(NAME robot_sim SOURCES src/main.cpp DEPS vgrasp::sim_server CLI11::CLI11 nlohmann_json::nlohmann_json)
# Trials: the same components in one process (world, detector, behaviour), fast mode.
vgrasp_add_library(NAME sim_trials_lib SOURCES src/trial.cpp PUBLIC_DEPS vgrasp::sim_world vgrasp::control_client_lib)
vgrasp_add_executable(NAME sim_trials SOURCES src/trials_main.cpp
  DEPS vgrasp::sim_trials_lib CLI11::CLI11 nlohmann_json::nlohmann_json opencv_imgcodecs opencv_imgproc)
