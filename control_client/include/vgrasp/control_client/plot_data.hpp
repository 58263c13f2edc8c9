#pragma once
// End-of-run plot data, for scripts/plot-run (matplotlib) to draw walking.png, gaze.png and
// pelvis_path.png. One JSON file, format "vgrasp.plot_data/1", SI units:
//  - walking: the CoM, the ZMP reference and the ZMP of the CoM (x, y against time) and the
//    foot placements of a straight plan with as many swings as the run commanded, from the
//    configured generator (preview or fourier) — the layout of the thesis's Fig. 3.10. This
//    is the client's generator on a straight plan, not the gait the robot walked (a robot
//    runs its own);
//  - gaze: per control tick with a neck command, the image error the gaze law used
//    (normalised image coordinates; null while searching) and the commanded neck velocities,
//    with a flag for the searching ticks — Figs. 5.1-5.2;
//  - pelvis: the pelvis path in W (every tick) and the object estimate X_WO;
//  - robot_walking (where the robot reports it): per tick the robot's CoM and ZMP
//    references, the ZMP it measured (null where not) and its IMU's tilt (null without one).
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "vgrasp/control/robot_description.hpp"
#include "vgrasp/control_client/behaviour.hpp"

namespace vgrasp::control_client {

nlohmann::json plot_data(const BehaviourTrace& trace, const ClientConfig& config, const control::RobotDescription& robot,
                         const std::optional<Pose>& X_WO);

/// Writes plot_data(...) to `directory`/plot_data.json (the folder created if missing) and
/// returns the file's path. Throws std::runtime_error naming the file when it cannot be written.
std::string write_plot_data(const std::string& directory, const BehaviourTrace& trace, const ClientConfig& config,
                            const control::RobotDescription& robot, const std::optional<Pose>& X_WO);

}  // namespace vgrasp::control_client
