# Benchmarks: Google Benchmark executables or small harnesses printing ratios.
# Each area keeps its own folder with its own CMakeLists.txt.
foreach(area geometry vision control stereo)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()
if(NOT VGRASP_COMMON_ONLY AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/net/CMakeLists.txt)
  add_subdirectory(net)
endif()
if(NOT VGRASP_COMMON_ONLY AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/sim/CMakeLists.txt)
  add_subdirectory(sim)
endif()
