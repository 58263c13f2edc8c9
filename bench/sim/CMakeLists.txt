# Simulator benchmarks: the head-camera render that bounds the fast mode.
vgrasp_add_bench(SOURCE render_bench.cpp DEPS vgrasp::sim_world)
