# The calibrate tool: chessboard images -> OpenCV YAML calibration.
vgrasp_add_executable(NAME calibrate SOURCES main.cpp DEPS vgrasp::io vgrasp::vision CLI11::CLI11 opencv_imgcodecs)
