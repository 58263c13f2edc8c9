# The vision server process: library (used by tests and benchmarks in-process) + main.
vgrasp_add_library(NAME vision_server_lib
  SOURCES src/frame_source.cpp src/sim_source.cpp src/synthetic_scene.cpp src/vision_server.cpp src/modelling_service.cpp src/model_answer.cpp src/image_streamer.cpp
  PUBLIC_DEPS vgrasp::net vgrasp::io vgrasp::common opencv_videoio opencv_imgcodecs opencv_highgui)
vgrasp_add_executable(NAME vision_server SOURCES src/main.cpp DEPS vgrasp::vision_server_lib CLI11::CLI11)
