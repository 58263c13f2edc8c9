#include "filestorage_util.hpp"

#include <cctype>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>

namespace vgrasp::io::detail {

void fail(const std::string& name, const std::string& what) { throw std::runtime_error(name + ": " + what); }

namespace {

constexpr std::size_t kMaxYamlBytes = 16u << 20;

// OpenCV 4.6's YAML parser never returns on some malformed input (a fuzzer found
// "%YAML:1.\n s:1\nM%\n-", 18 bytes), and calibrations arrive from the network too.
// Before the parser sees a text it is held to the form OpenCV's own writer produces:
// the "%YAML:1.x" header, printable ASCII lines, and at the start of every
// unindented line a key ("name: …"), a comment or a document marker.
void check_yaml_text(const std::string& text, const std::string& name) {
  if (text.size() > kMaxYamlBytes)
    fail(name, "is " + std::to_string(text.size()) + " bytes; a calibration file is at most " +
                   std::to_string(kMaxYamlBytes) + " bytes");
  std::size_t pos = 0;
  for (int line_no = 1; pos < text.size() || line_no == 1; ++line_no) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string::npos) end = text.size();
    std::string line = text.substr(pos, end - pos);
    pos = end + 1;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const std::string where = "line " + std::to_string(line_no) + ": ";
    if (line_no == 1) {
      if (!(line.size() == 9 && line.compare(0, 8, "%YAML:1.") == 0 && std::isdigit(static_cast<unsigned char>(line[8]))))
        fail(name, where + "expected the OpenCV FileStorage YAML header '%YAML:1.0'");
      continue;
    }
    for (const char c : line)
      if (c < 0x20 || c > 0x7e) {
        char hex[8];
        std::snprintf(hex, sizeof hex, "0x%02x", static_cast<unsigned char>(c));
        fail(name, where + "unexpected byte " + hex + " (expected printable ASCII; tabs are not allowed in YAML)");
      }
    if (line.empty() || line[0] == ' ' || line[0] == '#' || line == "---" || line == "...") continue;
    std::size_t k = 0;
    const auto key_char = [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == ' '; };
    if (!(std::isalpha(static_cast<unsigned char>(line[0])) || line[0] == '_'))
      fail(name, where + "expected 'key: value' at the start of the line, found '" + line.substr(0, 20) + "'");
    while (k < line.size() && key_char(line[k])) ++k;
    if (k == line.size() || line[k] != ':' || (k + 1 < line.size() && line[k + 1] != ' '))
      fail(name, where + "expected 'key: value' at the start of the line, found '" + line.substr(0, 20) + "'");
  }
}

}  // namespace

void open_read(cv::FileStorage& fs, const std::string& source, const std::string& name, bool in_memory) {
  std::string text;
  if (in_memory) {
    text = source;
  } else {
    if (!std::filesystem::exists(source)) fail(name, "file not found");
    std::error_code ec;
    const auto size = std::filesystem::file_size(source, ec);
    if (ec) fail(name, "cannot be read (" + ec.message() + ")");
    if (size > kMaxYamlBytes)
      fail(name, "is " + std::to_string(size) + " bytes; a calibration file is at most " + std::to_string(kMaxYamlBytes) +
                     " bytes");
    std::ifstream f(source, std::ios::binary);
    if (!f) fail(name, "cannot be opened for reading");
    text.assign(std::istreambuf_iterator<char>(f), {});
  }
  check_yaml_text(text, name);
  try {
    if (!fs.open(text, cv::FileStorage::READ | cv::FileStorage::MEMORY)) fail(name, "cannot be opened as OpenCV FileStorage YAML");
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
