#pragma once
// Writing a modelled scene: hierarchical JSON (scene → views, objects →
// primitives, with frames and units explicit) and glTF 2.0 (Debian's
// tinygltf), which any glTF viewer or Blender opens. The glTF has one root
// node that turns the scene frame (view 0's calibration world, named in the
// JSON) into glTF's convention, +Y up, metres, seen as view 0's left camera saw
// it (its image's up is +Y, the camera on +Z); under it one node per object with
// a child mesh per primitive, positions in metres in the scene frame.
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

/// The rotation R_gltf_scene that shows the scene as the rig's left camera sees it
/// in glTF's axes: x right, y up (the image's up), z towards the camera.
Mat3 viewer_rotation(const stereo::StereoRig& rig);

/// Writes the meshes as glTF 2.0: ".glb" binary, otherwise ".gltf" with the
/// buffer embedded, under a root node rotated by R_gltf_scene. Throws
/// std::runtime_error when it cannot.
void save_gltf(const std::string& path, const std::string& scene_name,
               const std::vector<stereo::TriangleMesh>& meshes, const Mat3& R_gltf_scene = Mat3::Identity());
/// The same as binary glTF (.glb) in memory.
std::string glb_bytes(const std::string& scene_name, const std::vector<stereo::TriangleMesh>& meshes,
                      const Mat3& R_gltf_scene = Mat3::Identity());

}  // namespace vgrasp::io
