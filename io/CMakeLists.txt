# vgrasp::io — shared file formats (calibration YAML, robot description, configs,
# JSON lines) and the one logging wrapper. Sources picked up from src/.
file(GLOB_RECURSE VGRASP_IO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
vgrasp_add_library(NAME io
  SOURCES ${VGRASP_IO_SOURCES}
  PUBLIC_DEPS vgrasp::vision vgrasp::control vgrasp::stereo spdlog::spdlog fmt::fmt yaml-cpp nlohmann_json::nlohmann_json TinyGLTF::TinyGLTF opencv_core opencv_imgcodecs)
