// libFuzzer target: the robot description loader (config/robot/*.yaml) on arbitrary
// YAML. It must return a description that passes its own validation or throw
// std::runtime_error naming the key. (The control client's configuration loader lives
// in control_client_lib, whose networking does not build with clang 14's coroutines;
// its key checks are unit-tested in client_config_test.)
#include <cstdint>
#include <stdexcept>
#include <string>

#include "vgrasp/io/robot_description_yaml.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const auto r = vgrasp::io::parse_robot_description(text, "fuzz");
    if (!r.validate().empty()) __builtin_trap();  // the loader returned an invalid description
  } catch (const std::runtime_error&) {
  }
  return 0;
}
