#pragma once
// Shared authentication tokens are read from a file (never given on the command
// line, where `ps` would show them). The token is the file's first line without
// surrounding whitespace; at least 16 characters.

#include <string>

namespace vgrasp::io {

/// Throws std::runtime_error naming the file when it is missing, empty, too short,
/// or readable by group or others (chmod 600 it).
std::string load_token_file(const std::string& path);

}  // namespace vgrasp::io
