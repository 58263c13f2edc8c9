# The modelling tool (issue 6): operator script + stereo images + calibration ->
# scene JSON, glTF, overlay images and a rendered view with the robot.
vgrasp_add_executable(NAME model SOURCES main.cpp interactive.cpp
  DEPS vgrasp::io vgrasp::stereo_experiments CLI11::CLI11 opencv_imgcodecs opencv_highgui)
