# vgrasp::common — pure math and image algorithms: no sockets, no files, no logging.
# Sources are picked up per area (geometry/, vision/, control/, stereo/, ...).
file(GLOB_RECURSE VGRASP_COMMON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
vgrasp_add_library(NAME common
  SOURCES ${VGRASP_COMMON_SOURCES}
  PUBLIC_DEPS Eigen3::Eigen opencv_core opencv_imgproc opencv_calib3d)
