#pragma once
// A ModelRequest answered, without threads or sockets: the operator script and the
// files it names through the same pipeline as `model run`. A ModelResult (objects may
// have failed one by one, each with its reason), or an Error envelope carrying the
// request id: INVALID_ARGUMENT (validation, unreadable script or calibration),
// NOT_AVAILABLE (no calibration here or in the request), RESOURCE_EXHAUSTED (over a
// limit of io::ImageLimits, named). Kept apart from the service so that the request
// fuzzer reaches it without the networking.
#include <optional>

#include "vgrasp/io/model_inputs.hpp"
#include "vgrasp/stereo/stereo_rig.hpp"
#include "vgrasp/v1/vgrasp.pb.h"

namespace vgrasp::vision_server {

/// Error `code` answering request `id`, its message prefixed "ModelRequest: ".
v1::Envelope model_error(std::uint64_t id, v1::ErrorCode code, const std::string& msg);

v1::Envelope answer_model_request(const v1::ModelRequest& request, const std::optional<stereo::StereoRig>& default_rig,
                                  const io::ImageLimits& limits = {});

}  // namespace vgrasp::vision_server
