# The evaluation harness: the simulator's world, the vision server's detector and the
# control client's behaviour in one process, wired by calls instead of sockets, over seeded
# placements (fast mode). It depends on both the simulator and the control client, so it
# lives beside them rather than inside sim/.
vgrasp_add_library(NAME sim_trials_lib SOURCES src/trial.cpp PUBLIC_DEPS vgrasp::sim_world vgrasp::control_client_lib)
vgrasp_add_executable(NAME sim_trials SOURCES src/main.cpp
  DEPS vgrasp::sim_trials_lib CLI11::CLI11 nlohmann_json::nlohmann_json)
