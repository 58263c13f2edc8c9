# The offline detector: images, videos or camera recordings -> one JSON line per frame,
# through the same MarkerPipeline the vision server runs.
vgrasp_add_executable(NAME detect SOURCES main.cpp
  DEPS vgrasp::io vgrasp::vision vgrasp::inspect_lib CLI11::CLI11 nlohmann_json::nlohmann_json
       opencv_imgcodecs opencv_videoio)
