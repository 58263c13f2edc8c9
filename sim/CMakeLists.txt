# The simulator: the world (pure: robot model, box, camera rendering, judge) and its
# network side, plus the robot_sim process. The trials harness, which also runs the
# control client's behaviour, is in trials/.
vgrasp_add_library(NAME sim_world SOURCES src/world.cpp src/camera_calibration.cpp PUBLIC_DEPS vgrasp::common)
vgrasp_add_library(NAME sim_server SOURCES src/sim_server.cpp PUBLIC_DEPS vgrasp::sim_world vgrasp::net vgrasp::io)
vgrasp_add_executable(NAME robot_sim SOURCES src/main.cpp DEPS vgrasp::sim_server CLI11::CLI11 nlohmann_json::nlohmann_json)
