#pragma once
// The modelling tool's inputs resolved for the pipeline: the images of each
// view of an operator script, read from files next to the script or decoded
// from bytes carried in a network request. A missing or unreadable image is
// not an exception: the view's ViewImages says why, so the objects of other
// views are still modelled.
#include <cstdint>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "vgrasp/stereo/modelling.hpp"

namespace vgrasp::io {

/// Reads views[k].image[i] relative to `base_dir` (grey, 8 bit).
std::vector<stereo::ViewImages> load_view_images(const stereo::OperatorScript& script, const std::string& base_dir);

/// What a request from the network may ask of the decoder.
struct ImageLimits {
  std::size_t max_views = 16;
  std::size_t max_images = 32;                    ///< distinct image files per request
  std::uint64_t max_image_pixels = 5'000'000;     ///< per image
  std::uint64_t max_total_pixels = 64ull << 20;   ///< all images together (bytes, 8-bit grey)
};

/// A request over a limit of ImageLimits; the message names the limit and the file.
struct LimitExceeded : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// The same from encoded image bytes keyed by the names the script uses; names not in
/// `files` are missing. Only PNG and JPEG are taken. Before anything is decoded the
/// headers are checked against `limits` (views, distinct images, pixels per image and
/// in all); a request over one throws LimitExceeded. Each distinct file is decoded
/// once, however many views name it, and must decode to the size its header states.
std::vector<stereo::ViewImages> decode_view_images(const stereo::OperatorScript& script,
                                                   const std::map<std::string, std::string>& files,
                                                   const ImageLimits& limits = {});

}  // namespace vgrasp::io
