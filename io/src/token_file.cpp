#include "vgrasp/io/token_file.hpp"

#include <sys/stat.h>

#include <fstream>
#include <stdexcept>

namespace vgrasp::io {

std::string load_token_file(const std::string& path) {
  struct stat st{};
  if (::stat(path.c_str(), &st) != 0) throw std::runtime_error(path + ": token file not found");
  if (st.st_mode & (S_IRWXG | S_IRWXO))
    throw std::runtime_error(path + ": token file is accessible by group or others; run chmod 600 " + path);
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  const auto first = line.find_first_not_of(" \t\r\n");
  const auto last = line.find_last_not_of(" \t\r\n");
  const std::string token = first == std::string::npos ? std::string() : line.substr(first, last - first + 1);
  if (token.size() < 16)
    throw std::runtime_error(path + ": expected a token of at least 16 characters on the first line, got " +
                             std::to_string(token.size()));
  return token;
}

}  // namespace vgrasp::io
