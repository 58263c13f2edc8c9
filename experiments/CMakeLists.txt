# Experiment drivers and data built on the library: applications of common/, not part of it.
#   stereo/  the paper's printed constants (H_L, H_R, the plate), the rendered example
#            data set (`model example`, tests, fuzz seeds) and the paper's experiments
#            (`model paper`).
vgrasp_add_library(NAME stereo_experiments
  SOURCES stereo/src/paper_constants.cpp stereo/src/example_scene.cpp stereo/src/paper_experiments.cpp
  PUBLIC_DEPS vgrasp::stereo)
target_include_directories(vgrasp_stereo_experiments PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/stereo/include)
