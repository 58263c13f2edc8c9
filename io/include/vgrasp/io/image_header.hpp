#pragma once
// The format and size of an encoded image read from its header alone, before any
// pixel is decoded, so that a server can refuse a decompression bomb (a few hundred
// kilobytes of PNG that decode to gigabytes) without allocating for it. PNG (IHDR)
// and baseline/progressive JPEG (the first SOF marker) are recognised; anything
// else is not an image this project accepts over the network.
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace vgrasp::io {

struct ImageHeader {
  std::string format;  ///< "png" or "jpeg"
  std::uint32_t width = 0, height = 0;
  std::uint64_t pixels() const { return static_cast<std::uint64_t>(width) * height; }
};

/// The header of a PNG or JPEG, or nullopt with `why` set (not PNG/JPEG, truncated,
/// zero size).
std::optional<ImageHeader> read_image_header(std::string_view bytes, std::string* why = nullptr);

}  // namespace vgrasp::io
