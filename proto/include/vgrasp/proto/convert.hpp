#pragma once
// Conversions between wire messages and the algorithm types of vgrasp::common,
// and validation of everything that comes off the wire. Validation returns an
// empty string when the message is usable, otherwise the reason, naming the field.

#include <string>

#include "vgrasp/control/safety_filter.hpp"
#include "vgrasp/geometry/pose.hpp"
#include "vgrasp/v1/vgrasp.pb.h"
#include "vgrasp/vision/camera_model.hpp"
#include "vgrasp/vision/marker_types.hpp"

namespace vgrasp::proto {

void to_proto(const Pose& X, v1::Pose& out);
Pose from_proto(const v1::Pose& p);  ///< precondition: validate_pose(p) is empty

void to_proto(const vision::CameraIntrinsics& c, std::uint64_t revision, v1::CameraInfo& out);
vision::CameraIntrinsics from_proto(const v1::CameraInfo& info);

void to_proto(const vision::HsvRange& r, v1::HsvRange& out);
vision::HsvRange from_proto(const v1::HsvRange& r);

/// Fills corners, centre, pose, covariance, stage times and status of `out`;
/// sequence and time stamps are left to the caller.
void to_proto(const vision::MarkerDetection& d, double marker_side_m, v1::MarkerObservation& out);

/// Text form of a name for a payload case, e.g. "marker_observation".
std::string payload_name(const v1::Envelope& e);

std::string validate_pose(const v1::Pose& p);
std::string validate(const v1::CameraInfo& info);
std::string validate(const v1::HsvRange& r);
std::string validate(const v1::SetTarget& t);
/// ModelRequest: script 1 byte .. 1 MiB, ≤ 64 files with unique names of 1..200
/// characters, each ≤ 8 MiB. Names are keys, never paths the server opens.
std::string validate(const v1::ModelRequest& r);
/// ModelResult: every pose valid, every number finite.
std::string validate(const v1::ModelResult& r);
/// Finite numbers, unit quaternion, 4 labelled corners in order 1..4 forming a
/// convex quadrilateral, plausible distance (0.05..20 m), symmetric finite
/// covariance, timestamps present.
std::string validate(const v1::MarkerObservation& obs);
/// 1-σ position uncertainty (m) of a validated observation: sqrt of the trace of the
/// translation block of pose_covariance; 0 when no covariance was sent.
double position_sigma_m(const v1::MarkerObservation& obs);
/// The same for the rotation (rad): sqrt of the trace of the rotation-vector block.
double rotation_sigma_rad(const v1::MarkerObservation& obs);

/// Position and rotation σ of a validated FOUND observation as a consumer should use
/// them: the published covariance, but never below what the detector can reach for this
/// marker at this pose with this camera (vision::square_pose_covariance_floor; fx, fy of
/// the CameraInfo; no floor when fx <= 0). A forged or buggy "zero covariance" then
/// reads as the best the detector could do, not as certainty.
control::PoseSigma observation_sigma(const v1::MarkerObservation& obs, double fx_px, double fy_px);

/// One line in human-readable form (the demo prints these).
std::string describe(const v1::MarkerObservation& obs);

}  // namespace vgrasp::proto
