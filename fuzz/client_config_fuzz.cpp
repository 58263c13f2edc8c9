// libFuzzer target: the control client's configuration loader
// (config/control_client.yaml) on arbitrary YAML. It must return a configuration
// that passes its own validation, or throw std::runtime_error naming the key.
// Built from control_client/src/client_config.cpp alone: the rest of
// control_client_lib needs the networking, whose Asio coroutines do not build
// with clang 14.
#include <cstdint>
#include <stdexcept>
#include <string>

#include "vgrasp/control_client/client_config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  vgrasp::control_client::ClientConfig config;
  try {
    config = vgrasp::control_client::parse_client_config(text, "fuzz");
  } catch (const std::runtime_error&) {
    return 0;
  }
  try {
    config.validate("fuzz");
  } catch (const std::runtime_error&) {
    __builtin_trap();  // the loader returned a configuration that fails its own validation
  }
  return 0;
}
