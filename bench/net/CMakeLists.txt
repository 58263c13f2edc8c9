vgrasp_add_executable(NAME stream_bench SOURCES stream_bench.cpp DEPS vgrasp::net)
