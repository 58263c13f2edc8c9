# libFuzzer targets (clang only): scripts/fuzz builds and runs them.
foreach(target codec calibration model)
  add_executable(${target}_fuzz ${target}_fuzz.cpp)
  target_compile_options(${target}_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(${target}_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
endforeach()
target_link_libraries(codec_fuzz PRIVATE vgrasp::proto)
target_link_libraries(calibration_fuzz PRIVATE vgrasp::io)
target_link_libraries(model_fuzz PRIVATE vgrasp::io)
