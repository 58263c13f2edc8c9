#include "vgrasp/io/log.hpp"

#include <stdexcept>
#include <vector>

#include <spdlog/sinks/basic_file_sink.h>
#include <spdlog/sinks/stdout_color_sinks.h>

namespace vgrasp::log {

void setup_logging(std::string_view process_name, std::string_view level, const std::string& file_path) {
  const auto lvl = spdlog::level::from_str(std::string(level));
  if (lvl == spdlog::level::off && level != "off") {
    throw std::invalid_argument("log level: expected trace, debug, info, warn, error or off, got '" +
                                std::string(level) + "'");
  }
  std::vector<spdlog::sink_ptr> sinks;
  sinks.push_back(std::make_shared<spdlog::sinks::stderr_color_sink_mt>());
  if (!file_path.empty()) sinks.push_back(std::make_shared<spdlog::sinks::basic_file_sink_mt>(file_path, true));
  auto logger = std::make_shared<spdlog::logger>(std::string(process_name), sinks.begin(), sinks.end());
  logger->set_level(lvl);
  logger->set_pattern("[%H:%M:%S.%e] [%n] [%^%l%$] %v");
  logger->flush_on(spdlog::level::info);  // info lines are rare (connects, state changes)
  spdlog::set_default_logger(logger);
}

std::uint64_t CountedWarnings::warn(const std::string& kind, std::string_view detail) {
  std::uint64_t n;
  {
    std::lock_guard lock(mutex_);
    n = ++counts_[kind];
  }
  if (n == 1 || (every_ > 0 && n % every_ == 0)) {
    spdlog::warn("{} (#{} of this kind): {}", kind, n, detail);
  }
  return n;
}

std::uint64_t CountedWarnings::count(const std::string& kind) const {
  std::lock_guard lock(mutex_);
  auto it = counts_.find(kind);
  return it == counts_.end() ? 0 : it->second;
}

std::uint64_t CountedWarnings::total() const {
  std::lock_guard lock(mutex_);
  std::uint64_t t = 0;
  for (const auto& [k, v] : counts_) t += v;
  return t;
}

}  // namespace vgrasp::log
