#pragma once
// The modelling tool's inputs resolved for the pipeline: the images of each
// view of an operator script, read from files next to the script or decoded
// from bytes carried in a network request. A missing or unreadable image is
// not an exception: the view's ViewImages says why, so the objects of other
// views are still modelled.
#include <map>
#include <string>
#include <vector>

#include "vgrasp/stereo/modelling.hpp"

namespace vgrasp::io {

/// Reads views[k].image[i] relative to `base_dir` (grey, 8 bit).
std::vector<stereo::ViewImages> load_view_images(const stereo::OperatorScript& script, const std::string& base_dir);

/// The same from encoded image bytes (PNG, JPEG, ...) keyed by the names the
/// script uses; names not in `files` are missing.
std::vector<stereo::ViewImages> decode_view_images(const stereo::OperatorScript& script,
                                                   const std::map<std::string, std::string>& files);

}  // namespace vgrasp::io
