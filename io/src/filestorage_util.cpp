#include "filestorage_util.hpp"

#include <filesystem>
#include <stdexcept>

namespace vgrasp::io::detail {

void fail(const std::string& name, const std::string& what) { throw std::runtime_error(name + ": " + what); }

void open_read(cv::FileStorage& fs, const std::string& source, const std::string& name, bool in_memory) {
  if (!in_memory && !std::filesystem::exists(source)) fail(name, "file not found");
  try {
    const int flags = cv::FileStorage::READ | (in_memory ? cv::FileStorage::MEMORY : 0);
    if (!fs.open(source, flags)) fail(name, "cannot be opened as OpenCV FileStorage YAML");
  } catch (const cv::Exception& e) {
    fail(name, "not valid OpenCV FileStorage YAML (" + e.msg + ")");
  } catch (const std::runtime_error&) {
    throw;  // ours, from fail()
  } catch (const std::exception& e) {
    // OpenCV 4.6's parser can also throw std::length_error on corrupted directives (fuzzer finding).
    fail(name, std::string("not valid OpenCV FileStorage YAML (") + e.what() + ")");
  }
  if (!fs.root().isMap()) fail(name, "expected a YAML mapping of calibration fields at the top level");
}

void open_write(cv::FileStorage& fs, const std::string& path) {
  try {
    fs.open(path, cv::FileStorage::WRITE);
  } catch (const cv::Exception& e) {
    fail(path, "cannot be written (" + e.msg + ")");
  }
  if (!fs.isOpened()) fail(path, "cannot be opened for writing");
}

int read_int(const cv::FileStorage& fs, const std::string& name, const char* key) {
  const cv::FileNode n = fs[key];
  if (n.empty()) fail(name, std::string(key) + ": missing (expected an integer)");
  if (!n.isInt()) fail(name, std::string(key) + ": expected an integer");
  return static_cast<int>(n);
}

cv::Mat read_mat(const cv::FileStorage& fs, const std::string& name, const char* key) {
  const cv::FileNode n = fs[key];
  if (n.empty()) fail(name, std::string(key) + ": missing (expected an opencv-matrix)");
  // Check the declared shape before OpenCV allocates rows x cols (found by the fuzzer:
  // a corrupted "cols" made it try to allocate tens of GiB).
  if (!n.isMap() || !n["rows"].isInt() || !n["cols"].isInt() || !n["data"].isSeq())
    fail(name, std::string(key) + ": expected an opencv-matrix with integer rows and cols and a data list");
  const int rows = static_cast<int>(n["rows"]), cols = static_cast<int>(n["cols"]);
  if (rows < 1 || cols < 1 || rows > 16 || cols > 16)
    fail(name, std::string(key) + ": expected 1..16 rows and cols, got " + std::to_string(rows) + "x" +
                   std::to_string(cols));
  if (n["data"].size() != static_cast<std::size_t>(rows * cols))
    fail(name, std::string(key) + ": data has " + std::to_string(n["data"].size()) +
                   " values, expected rows*cols = " + std::to_string(rows * cols));
  cv::Mat m;
  try {
    n >> m;
  } catch (const cv::Exception& e) {
    fail(name, std::string(key) + ": malformed opencv-matrix (" + e.msg + ")");
  }
  if (m.empty()) fail(name, std::string(key) + ": expected an opencv-matrix with rows, cols, dt and data");
  m.convertTo(m, CV_64F);
  return m;
}

double read_real_or(const cv::FileStorage& fs, const std::string& name, const char* key, double fallback) {
  const cv::FileNode n = fs[key];
  if (n.empty()) return fallback;
  if (!n.isReal() && !n.isInt()) fail(name, std::string(key) + ": expected a number");
  return static_cast<double>(n);
}

}  // namespace vgrasp::io::detail
