#pragma once
// The robot description file (config/robot/suralp.yaml): every kinematic number of the
// robot, loaded at start into vgrasp::control::RobotDescription and validated.
// Format: see the header comment of config/robot/suralp.yaml (metres, seconds, degrees in
// keys ending _deg; poses as {xyz_m, rpy_deg} with R = Rz(yaw) Ry(pitch) Rx(roll)).
// Every key is required and unknown keys are rejected (typos do not pass silently).
// Errors: std::runtime_error("FILE: KEY: what was expected, what was found"), e.g.
// "suralp.yaml: chains.right_arm.joints[3].min_deg: expected a number, got 'abc'"; the
// description's own checks (RobotDescription::validate) are reported the same way.

#include <string>

#include "vgrasp/control/robot_description.hpp"

namespace vgrasp::io {

/// Loads and validates the file; throws std::runtime_error naming the file and the key.
control::RobotDescription load_robot_description(const std::string& path);

/// The same from YAML text; `source` names it in error messages.
control::RobotDescription parse_robot_description(const std::string& yaml_text, const std::string& source);

/// Writes a description in the same format (for tools; overwrites). Throws when it cannot.
void save_robot_description(const std::string& path, const control::RobotDescription& robot);

}  // namespace vgrasp::io
