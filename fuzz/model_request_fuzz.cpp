// libFuzzer target: a ModelRequest as the vision server receives it (the input is
// the serialised message; the corpus holds real requests with small PNG and JPEG
// images, so mutations land inside scripts, names and image bytes) answered by the
// same function the modelling service runs, with the server's limits. It must answer
// with a valid ModelResult or an Error carrying the request id; exceptions other than
// std::exception would take the server's worker down, and ASan's memory limit
// (libFuzzer's -rss_limit_mb) catches anything that decodes a bomb.
#include <cstdint>
#include <stdexcept>
#include <string>

#include "vgrasp/proto/convert.hpp"
#include "vgrasp/experiments/example_scene.hpp"
#include "vgrasp/vision_server/model_answer.hpp"

using namespace vgrasp;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const stereo::StereoRig rig = [] {
    stereo::ExampleOptions o;
    o.two_views = false;
    return stereo::make_example_scene(o).rig;
  }();
  v1::ModelRequest req;
  if (!req.ParseFromArray(data, static_cast<int>(size))) return 0;
  io::ImageLimits limits;
  limits.max_image_pixels = 200'000;  // scaled down with the inputs (4 KiB)
  limits.max_total_pixels = 1'000'000;
  v1::Envelope reply;
  try {
    reply = vision_server::answer_model_request(req, rig, limits);
  } catch (const std::exception&) {
    return 0;  // the service answers these with Error INTERNAL
  }
  if (reply.has_model_result()) {
    if (reply.model_result().request_id() != req.request_id()) __builtin_trap();
    if (!proto::validate(reply.model_result()).empty()) __builtin_trap();
  } else if (reply.has_error()) {
    if (reply.error().request_id() != req.request_id() || reply.error().message().empty()) __builtin_trap();
  } else {
    __builtin_trap();
  }
  return 0;
}
