# Stereo benchmarks: Eq. (3) batch triangulation vs cv::triangulatePoints.
vgrasp_add_bench(SOURCE triangulation_bench.cpp MAIN own DEPS vgrasp::common vgrasp::stereo_experiments)
