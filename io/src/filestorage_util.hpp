#pragma once
// Shared checks for the OpenCV FileStorage YAML loaders (internal to vgrasp::io):
// every error is a std::runtime_error "NAME: FIELD: what was expected".
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/core/persistence.hpp>

namespace vgrasp::io::detail {

[[noreturn]] void fail(const std::string& name, const std::string& what);

/// Opens `source` for reading: a file path, or (in_memory) the YAML text itself,
/// with `name` used in messages. Rejects a non-map root.
void open_read(cv::FileStorage& fs, const std::string& source, const std::string& name, bool in_memory);

/// Opens `path` for writing; fails naming the file when it cannot.
void open_write(cv::FileStorage& fs, const std::string& path);

int read_int(const cv::FileStorage& fs, const std::string& name, const char* key);

/// An opencv-matrix as CV_64F, shape-checked before OpenCV allocates it.
cv::Mat read_mat(const cv::FileStorage& fs, const std::string& name, const char* key);

/// A number, or `fallback` when the key is absent.
double read_real_or(const cv::FileStorage& fs, const std::string& name, const char* key, double fallback);

}  // namespace vgrasp::io::detail
