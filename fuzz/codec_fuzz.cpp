// libFuzzer target: the framing codec and every message handler's validation.
// Feeds arbitrary bytes through FrameDecoder in varying chunk sizes; each frame
// that parses is validated the way the server and the control client do.
#include <cstddef>
#include <cstdint>

#include "vgrasp/proto/codec.hpp"
#include "vgrasp/proto/convert.hpp"
#include "vgrasp/proto/robot_convert.hpp"

using namespace vgrasp;

namespace {
// The simulator's robot: a command that passes validation is applied and the robot
// stepped, as robot_sim does (the model must then stay finite and inside its limits).
control::KinematicRobot& robot() {
  static control::KinematicRobot r(control::suralp_description());
  return r;
}

void apply(const v1::RobotCommand& c) {
  auto& r = robot();
  proto::apply(c, r);
  r.step(0.05);
  v1::RobotState out;
  proto::to_proto(r.read(), out);
  if (!proto::validate(out).empty()) __builtin_trap();  // the model left its valid range
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::size_t chunk = 1 + data[0] % 64;  // first byte picks the read size
  proto::FrameDecoder decoder(1 << 16);
  v1::Envelope e;
  for (std::size_t off = 1; off < size; off += chunk) {
    decoder.feed(data + off, std::min(chunk, size - off));
    while (decoder.next(e) == proto::FrameDecoder::Status::kFrame) {
      (void)proto::payload_name(e);
      switch (e.payload_case()) {
        case v1::Envelope::kMarkerObservation:
          if (proto::validate(e.marker_observation()).empty()) {
            (void)proto::from_proto(e.marker_observation().x_co());
            (void)proto::describe(e.marker_observation());
          }
          break;
        case v1::Envelope::kCameraInfo:
          if (proto::validate(e.camera_info()).empty()) (void)proto::from_proto(e.camera_info()).K();
          break;
        case v1::Envelope::kSetTarget:
          if (proto::validate(e.set_target()).empty() && e.set_target().has_hsv())
            (void)proto::from_proto(e.set_target().hsv()).wraps();
          break;
        case v1::Envelope::kRobotCommand:
          if (proto::validate(e.robot_command()).empty()) apply(e.robot_command());
          break;
        case v1::Envelope::kRobotState:
          if (proto::validate(e.robot_state()).empty()) (void)proto::from_proto(e.robot_state());
          break;
        case v1::Envelope::kSimCameraFrame:
          (void)proto::validate(e.sim_camera_frame());
          break;
        case v1::Envelope::kSimAdvance:
          (void)proto::validate(e.sim_advance());
          break;
        case v1::Envelope::kModelRequest:
          (void)proto::validate(e.model_request());  // the script itself: model_fuzz
          break;
        case v1::Envelope::kModelResult:
          (void)proto::validate(e.model_result());
          break;
        default:
          break;
      }
    }
  }
  (void)decoder.finish();
  return 0;
}
