# vgrasp common — pure math and image algorithms: no sockets, no files, no logging.
# One library per area (sources picked up from src/<area>/), dependencies only
# towards geometry; vgrasp::common links them all.
function(vgrasp_common_area area)
  file(GLOB_RECURSE sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/${area}/*.cpp)
  vgrasp_add_library(NAME ${area} SOURCES ${sources} PUBLIC_DEPS ${ARGN})
endfunction()

vgrasp_common_area(geometry Eigen3::Eigen)
vgrasp_common_area(vision vgrasp::geometry opencv_core opencv_imgproc opencv_calib3d)
vgrasp_common_area(control vgrasp::geometry)
vgrasp_common_area(stereo vgrasp::geometry vgrasp::vision)

add_library(vgrasp_common INTERFACE)
add_library(vgrasp::common ALIAS vgrasp_common)
target_link_libraries(vgrasp_common INTERFACE vgrasp::geometry vgrasp::vision vgrasp::control vgrasp::stereo)
