# The inspection CLI: echo, hz, record, play, send-target, model.
vgrasp_add_library(NAME inspect_lib
  SOURCES src/recording.cpp src/player.cpp
  PUBLIC_DEPS vgrasp::net vgrasp::proto)
vgrasp_add_executable(NAME inspect SOURCES src/main.cpp DEPS vgrasp::inspect_lib vgrasp::io CLI11::CLI11)
