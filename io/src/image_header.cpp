#include "vgrasp/io/image_header.hpp"

namespace vgrasp::io {
namespace {

std::uint32_t be32(std::string_view b, std::size_t at) {
  return (std::uint32_t(std::uint8_t(b[at])) << 24) | (std::uint32_t(std::uint8_t(b[at + 1])) << 16) |
         (std::uint32_t(std::uint8_t(b[at + 2])) << 8) | std::uint32_t(std::uint8_t(b[at + 3]));
}
std::uint32_t be16(std::string_view b, std::size_t at) {
  return (std::uint32_t(std::uint8_t(b[at])) << 8) | std::uint32_t(std::uint8_t(b[at + 1]));
}

std::optional<ImageHeader> fail(std::string* why, const char* text) {
  if (why) *why = text;
  return std::nullopt;
}

}  // namespace

std::optional<ImageHeader> read_image_header(std::string_view b, std::string* why) {
  static constexpr std::string_view kPng("\x89PNG\r\n\x1a\n", 8);
  if (b.substr(0, 8) == kPng) {
    // Signature, then the IHDR chunk: length (4), "IHDR", width (4), height (4).
    if (b.size() < 24 || b.substr(12, 4) != "IHDR") return fail(why, "PNG without an IHDR chunk");
    ImageHeader h{"png", be32(b, 16), be32(b, 20)};
    if (h.width == 0 || h.height == 0) return fail(why, "PNG of zero size");
    return h;
  }
  if (b.size() >= 3 && std::uint8_t(b[0]) == 0xFF && std::uint8_t(b[1]) == 0xD8) {
    // Segments: 0xFF, marker, then (except standalone markers) a 2-byte length.
    std::size_t i = 2;
    while (i + 4 <= b.size()) {
      if (std::uint8_t(b[i]) != 0xFF) return fail(why, "JPEG with a damaged segment");
      const std::uint8_t m = std::uint8_t(b[i + 1]);
      if (m == 0xFF) {  // fill byte
        ++i;
        continue;
      }
      if (m == 0x01 || (m >= 0xD0 && m <= 0xD7)) {  // TEM, RSTn: no length
        i += 2;
        continue;
      }
      if (m == 0xD9 || m == 0xDA) return fail(why, "JPEG without a frame header before its scan");
      const std::uint32_t len = be16(b, i + 2);
      if (len < 2) return fail(why, "JPEG with a damaged segment length");
      const bool sof = m >= 0xC0 && m <= 0xCF && m != 0xC4 && m != 0xC8 && m != 0xCC;
      if (sof) {
        // Length (2), precision (1), height (2), width (2).
        if (i + 9 > b.size()) return fail(why, "JPEG frame header truncated");
        ImageHeader h{"jpeg", be16(b, i + 7), be16(b, i + 5)};
        if (h.width == 0 || h.height == 0) return fail(why, "JPEG of zero size (or a height given later: DNL)");
        return h;
      }
      i += 2 + len;
    }
    return fail(why, "JPEG truncated before its frame header");
  }
  return fail(why, "not a PNG or JPEG image");
}

}  // namespace vgrasp::io
