#pragma once
// sim://HOST:PORT — robot_sim's head camera as a FrameSource: a protocol client (Hello
// role ROLE_VISION_SERVER) on its own thread receives CameraInfo (the source's own
// calibration) and SimCameraFrame messages; next() hands them over in order. Frames are
// validated (size, byte count) before use; invalid ones are counted, logged once per
// kind and dropped. The client reconnects when the simulator restarts. At most 4 frames
// wait (older ones are dropped, counted: the pipeline fell behind a real-time simulator;
// in lockstep the simulator never sends a frame before the last one was answered).

#include <memory>
#include <string>

#include "vgrasp/vision_server/frame_source.hpp"

namespace vgrasp::vision_server {

/// Connects and waits up to options.connect_timeout_s for the CameraInfo; throws
/// std::runtime_error naming the endpoint when none arrives.
std::unique_ptr<FrameSource> open_sim_source(const std::string& spec, const SourceOptions& options);

}  // namespace vgrasp::vision_server
