// libFuzzer target: the calibration YAML loader on arbitrary file contents.
// It must either return a valid calibration or throw std::runtime_error.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <stdexcept>
#include <string>

#include "vgrasp/io/calibration_yaml.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string path = "/tmp/vgrasp_calibration_fuzz_" + std::to_string(::getpid()) + ".yaml";
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) return 0;
  std::fwrite(data, 1, size, f);
  std::fclose(f);
  try {
    const auto c = vgrasp::io::load_camera_calibration(path);
    if (!c.intrinsics.validate().empty()) __builtin_trap();  // loader must never return an invalid calibration
  } catch (const std::runtime_error&) {
  }
  return 0;
}
