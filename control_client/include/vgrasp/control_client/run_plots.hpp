#pragma once
// End-of-run plots as PNG, drawn with OpenCV (no plotting library):
//  - walking.png: CoM and ZMP references (x and y against time) and the foot placements of
//    a straight plan with as many swings as the run commanded, from the configured generator
//    (preview or fourier), as Fig. 3.10 of the thesis;
//  - gaze.png: image error (normalised x, y) and commanded neck velocities, as Figs. 5.1-5.2;
//  - pelvis_path.png: the pelvis path in W (top view) and the object estimate.
// Throws std::runtime_error when a file cannot be written.

#include <optional>
#include <string>
#include <vector>

#include "vgrasp/control/robot_description.hpp"
#include "vgrasp/control_client/behaviour.hpp"

namespace vgrasp::control_client {

/// Writes the three PNGs into `directory` (created if missing); returns their paths.
std::vector<std::string> write_run_plots(const std::string& directory, const BehaviourTrace& trace,
                                         const ClientConfig& config, const control::RobotDescription& robot,
                                         const std::optional<Pose>& X_WO);

}  // namespace vgrasp::control_client
