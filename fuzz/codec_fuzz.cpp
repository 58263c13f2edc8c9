// libFuzzer target: the framing codec and every message handler's validation.
// Feeds arbitrary bytes through FrameDecoder in varying chunk sizes; each frame
// that parses is validated the way the server and the control client do.
#include <cstddef>
#include <cstdint>

#include "vgrasp/proto/codec.hpp"
#include "vgrasp/proto/convert.hpp"

using namespace vgrasp;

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
        default:
          break;
      }
    }
  }
  (void)decoder.finish();
  return 0;
}
