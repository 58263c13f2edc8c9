#pragma once
// The one wrapper around spdlog: every process calls setup_logging() once, and
// code logs through vgrasp::log::info/warn/... . Eigen matrices print via fmt.

#include <atomic>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <string_view>

#include <Eigen/Core>
#include <fmt/format.h>
#include <fmt/ostream.h>
#include <spdlog/spdlog.h>

namespace vgrasp::log {

/// Configures the default logger: "[time] [process] [level] message" to stderr,
/// and to `file_path` too when not empty. `level`: trace, debug, info, warn, error, off.
/// Throws std::invalid_argument naming the level when it is not one of those.
void setup_logging(std::string_view process_name, std::string_view level, const std::string& file_path = {});

using spdlog::critical;
using spdlog::debug;
using spdlog::error;
using spdlog::info;
using spdlog::trace;
using spdlog::warn;

/// Counts events by kind and logs the first of each kind (then every `every`-th),
/// so a flood of bad messages costs a counter, not a log line each.
class CountedWarnings {
 public:
  explicit CountedWarnings(std::uint64_t every = 1000) : every_(every) {}
  /// Returns the new count for `kind`.
  std::uint64_t warn(const std::string& kind, std::string_view detail);
  std::uint64_t count(const std::string& kind) const;
  std::uint64_t total() const;

 private:
  std::uint64_t every_;
  mutable std::mutex mutex_;
  std::map<std::string, std::uint64_t> counts_;
};

}  // namespace vgrasp::log

template <typename Derived>
struct fmt::formatter<Derived, char, std::enable_if_t<std::is_base_of_v<Eigen::DenseBase<Derived>, Derived>>>
    : fmt::ostream_formatter {};
