#pragma once
// Writing a modelled scene: hierarchical JSON (scene → views, objects →
// primitives, with frames and units explicit) and glTF 2.0 (Debian's
// tinygltf), which any glTF viewer or Blender opens. The glTF has one node
// per object with a child mesh per primitive; positions in metres in the
// scene frame (glTF's +Y-up convention is not imposed: the scene frame is
// that of view 0's calibration world, named in the JSON).
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "vgrasp/stereo/modelling.hpp"
#include "vgrasp/stereo/scene_render.hpp"

namespace vgrasp::io {

/// format "vgrasp.scene/1": units, scene frame, views with their poses and
/// registrations, objects with points, primitives (pose X_scene_object as
/// translation + quaternion wxyz, dimensions, residuals) and errors, part
/// mating and known-size checks.
nlohmann::json scene_to_json(const stereo::Scene& scene, const stereo::StereoRig& rig);

nlohmann::json pose_to_json(const Pose& X);

/// Writes JSON (pretty, 2 spaces). Throws std::runtime_error when it cannot.
void save_json(const std::string& path, const nlohmann::json& j);

/// Writes the meshes as glTF 2.0: ".glb" binary, otherwise ".gltf" with the
/// buffer embedded. Throws std::runtime_error when it cannot.
void save_gltf(const std::string& path, const std::string& scene_name,
               const std::vector<stereo::TriangleMesh>& meshes);

}  // namespace vgrasp::io
