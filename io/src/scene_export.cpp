#include "vgrasp/io/scene_export.hpp"

#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>

#include <Eigen/Geometry>
#include <tiny_gltf.h>

#include "vgrasp/stereo/camera_matrix.hpp"

namespace vgrasp::io {
namespace {

using nlohmann::json;
using namespace vgrasp::stereo;

json vec(const Vec3& v) { return json::array({v.x(), v.y(), v.z()}); }
json vec2(const Vec2& v) { return json::array({v.x(), v.y()}); }

json named_values(const std::vector<std::pair<std::string, double>>& v) {
  json j = json::object();
  for (const auto& [k, x] : v) j[k] = x;
  return j;
}

json primitive_json(const Primitive& p) {
  json j;
  j["name"] = p.name;
  j["kind"] = primitive_kind(p);
  j["X_scene_object"] = pose_to_json(p.X_WO());
  j["dimensions_m"] = named_values(p.dimensions_m);
  j["residuals"] = named_values(p.residuals);
  if (const auto* c = std::get_if<Cuboid>(&p.geometry)) {
    json corners = json::array();
    for (const Vec3& v : c->corners_W) corners.push_back(vec(v));
    j["corners_m"] = corners;
  } else if (const auto* y = std::get_if<Pyramid>(&p.geometry)) {
    json base = json::array();
    for (const Vec3& v : y->base_W) base.push_back(vec(v));
    j["base_m"] = base;
    j["apex_m"] = vec(y->apex_W);
  }
  return j;
}

}  // namespace

json pose_to_json(const Pose& X) {
  const Eigen::Quaterniond q(X.linear());
  return {{"translation_m", vec(X.translation())}, {"rotation_wxyz", json::array({q.w(), q.x(), q.y(), q.z()})}};
}

json scene_to_json(const Scene& s, const StereoRig& rig) {
  json j;
  j["format"] = "vgrasp.scene/1";
  j["name"] = s.name;
  j["units"] = {{"length", "m"}, {"angle", "rad"}, {"image", "px"}};
  j["frame"] = {{"name", "scene"},
                {"definition", "the calibration world '" + rig.world_frame + "' of view '" +
                                   (s.views.empty() ? std::string() : s.views[0].name) + "'"}};
  j["calibration_rms_px"] = rig.rms_px >= 0 ? json(rig.rms_px) : json(nullptr);
  json views = json::array();
  for (const ViewResult& v : s.views) {
    json jv{{"name", v.name}, {"ok", v.ok}};
    if (v.ok) jv["X_scene_view"] = pose_to_json(v.X_scene_view);
    if (!v.error.empty()) jv["error"] = v.error;
    if (v.registration) {
      const RegistrationResult& r = *v.registration;
      jv["registration"] = {{"method", r.method == RegistrationMethod::kCayley ? "cayley" : "svd"},
                            {"to_view", v.registered_to},
                            {"fell_back_to_svd", r.fell_back},
                            {"note", r.reason},
                            {"common_points", v.common_points},
                            {"residual_rms_m", r.rms_m},
                            {"residual_max_m", r.max_m},
                            {"residuals_m", r.residuals_m}};
    }
    if (v.adjustment)
      jv["joint_adjustment"] = {{"points", v.adjustment->points},
                                {"residual_rms_m", v.adjustment->rms_m},
                                {"residual_max_m", v.adjustment->max_m},
                                {"residuals_m", v.adjustment->residuals_m}};
    views.push_back(jv);
  }
  j["views"] = views;
  json objects = json::array();
  for (const ObjectResult& o : s.objects) {
    json jo{{"name", o.name}, {"type", to_string(o.type)}, {"view", o.view}, {"seen_in_views", o.seen_in_views},
            {"ok", o.ok}};
    if (!o.label.empty()) jo["label"] = o.label;
    if (!o.error.empty()) jo["error"] = o.error;
    json pts = json::array();
    for (const MeasuredPoint& m : o.points)
      pts.push_back({{"name", m.name},
                     {"p_scene_m", vec(m.p_W)},
                     {"uv_left_px", vec2(m.uv_px[0])},
                     {"uv_right_px", vec2(m.uv_px[1])},
                     {"line_rms_px", json::array({m.line_rms_px[0], m.line_rms_px[1]})},
                     {"reprojection_rms_px", m.reprojection_rms_px}});
    jo["points"] = pts;
    json prims = json::array();
    for (const Primitive& p : o.primitives) prims.push_back(primitive_json(p));
    jo["primitives"] = prims;
    if (o.sphere_radius_paper_corrected_m) jo["sphere_radius_paper_corrected_m"] = *o.sphere_radius_paper_corrected_m;
    objects.push_back(jo);
  }
  j["objects"] = objects;
  json mating = json::array();
  for (const MatingCheck& m : s.mating) {
    json jm{{"name", m.name}, {"ok", m.ok}};
    if (!m.error.empty()) jm["error"] = m.error;
    if (m.ok) {
      const MatingResult& r = m.result;
      jm["normal_angle_rad"] = r.normal_angle_rad;
      jm["edge_angle_rad"] = r.edge_angle_rad;
      jm["distance_m"] = r.distance_m;
      jm["conditions"] = {{"planes_parallel", r.planes_parallel}, {"1", r.condition_1}, {"2", r.condition_2},
                          {"3", r.condition_3}};
      jm["can_insert"] = r.can_insert;
      jm["corrections"] = {{"tilt_axis", vec(r.tilt_axis_W)}, {"tilt_rad", r.tilt_rad}, {"twist_rad", r.twist_rad},
                           {"lift_m", r.lift_m}, {"shift_m", r.shift_m}};
    }
    mating.push_back(jm);
  }
  j["mating"] = mating;
  json sizes = json::array();
  for (const SizeCheckResult& c : s.size_checks) {
    json jc{{"object", c.known.object}, {"dimension", c.known.dimension}, {"known_m", c.known.value_m}, {"ok", c.ok}};
    if (c.ok) {
      jc["measured_m"] = c.measured_m;
      jc["error_m"] = c.error_m;
      jc["relative_error"] = c.relative_error;
    } else {
      jc["error"] = c.error;
    }
    sizes.push_back(jc);
  }
  j["size_checks"] = sizes;
  j["errors"] = s.errors;
  j["objects_ok"] = s.objects_ok();
  return j;
}

void save_json(const std::string& path, const json& j) {
  std::ofstream f(path);
  if (!f) throw std::runtime_error(path + ": cannot be written");
  f << j.dump(2) << "\n";
  if (!f) throw std::runtime_error(path + ": write failed");
}

Mat3 viewer_rotation(const stereo::StereoRig& rig) {
  // glTF's camera looks along -z with +y up; the optical frame looks along +z with y down.
  const Mat3 flip = Vec3(1.0, -1.0, -1.0).asDiagonal();
  return flip * stereo::decompose(rig.left.P).R_CW;
}

namespace {

tinygltf::Model gltf_model(const std::string& scene_name, const std::vector<TriangleMesh>& meshes, const Mat3& R_gltf_scene) {
  tinygltf::Model model;
  model.asset.version = "2.0";
  model.asset.generator = "vgrasp model";
  tinygltf::Buffer buffer;
  tinygltf::Scene scene;
  scene.name = scene_name;
  {
    tinygltf::Node root;
    root.name = scene_name + " (Y up)";
    const Eigen::Quaterniond q(R_gltf_scene);
    if (!q.isApprox(Eigen::Quaterniond::Identity())) root.rotation = {q.x(), q.y(), q.z(), q.w()};
    model.nodes.push_back(root);
    scene.nodes.push_back(0);
  }
  std::map<std::string, int> object_node;  // "box" → node index (parent of its primitives)
  auto append = [&](const void* data, size_t bytes) {
    const size_t offset = buffer.data.size();
    buffer.data.resize(offset + bytes);
    std::memcpy(buffer.data.data() + offset, data, bytes);
    while (buffer.data.size() % 4) buffer.data.push_back(0);
    return offset;
  };
  for (const TriangleMesh& m : meshes) {
    if (m.triangles.empty()) continue;
    // Flat shading: three vertices of its own per triangle, with the face normal.
    std::vector<float> pos, nrm;
    float lo[3] = {1e30f, 1e30f, 1e30f}, hi[3] = {-1e30f, -1e30f, -1e30f};
    for (const auto& t : m.triangles) {
      const Vec3 a = m.vertices_W[t[0]], b = m.vertices_W[t[1]], c = m.vertices_W[t[2]];
      Vec3 n = (b - a).cross(c - a);
      n = n.norm() > 0 ? n.normalized() : Vec3::UnitZ();
      for (const Vec3* v : {&a, &b, &c})
        for (int k = 0; k < 3; ++k) {
          const float x = static_cast<float>((*v)[k]);
          pos.push_back(x);
          nrm.push_back(static_cast<float>(n[k]));
          lo[k] = std::min(lo[k], x);
          hi[k] = std::max(hi[k], x);
        }
    }
    const int count = static_cast<int>(pos.size() / 3);
    int views[2], accessors[2];
    const std::vector<float>* data[2] = {&pos, &nrm};
    for (int k = 0; k < 2; ++k) {
      tinygltf::BufferView bv;
      bv.buffer = 0;
      bv.byteOffset = append(data[k]->data(), data[k]->size() * sizeof(float));
      bv.byteLength = data[k]->size() * sizeof(float);
      bv.target = TINYGLTF_TARGET_ARRAY_BUFFER;
      views[k] = static_cast<int>(model.bufferViews.size());
      model.bufferViews.push_back(bv);
      tinygltf::Accessor acc;
      acc.bufferView = views[k];
      acc.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
      acc.count = static_cast<size_t>(count);
      acc.type = TINYGLTF_TYPE_VEC3;
      if (k == 0) {
        acc.minValues = {lo[0], lo[1], lo[2]};
        acc.maxValues = {hi[0], hi[1], hi[2]};
      }
      accessors[k] = static_cast<int>(model.accessors.size());
      model.accessors.push_back(acc);
    }
    tinygltf::Material mat;
    mat.name = m.name;
    mat.pbrMetallicRoughness.baseColorFactor = {m.rgb[0], m.rgb[1], m.rgb[2], 1.0};
    mat.pbrMetallicRoughness.metallicFactor = 0.0;
    mat.pbrMetallicRoughness.roughnessFactor = 0.8;
    mat.doubleSided = true;
    const int material = static_cast<int>(model.materials.size());
    model.materials.push_back(mat);
    tinygltf::Primitive prim;
    prim.attributes["POSITION"] = accessors[0];
    prim.attributes["NORMAL"] = accessors[1];
    prim.material = material;
    prim.mode = TINYGLTF_MODE_TRIANGLES;
    tinygltf::Mesh mesh;
    mesh.name = m.name;
    mesh.primitives.push_back(prim);
    const int mesh_index = static_cast<int>(model.meshes.size());
    model.meshes.push_back(mesh);
    tinygltf::Node node;
    node.name = m.name;
    node.mesh = mesh_index;
    const int node_index = static_cast<int>(model.nodes.size());
    model.nodes.push_back(node);
    // Hierarchy: "desk/leg 2" goes under the node "desk".
    const std::string object = m.name.substr(0, m.name.find('/'));
    auto it = object_node.find(object);
    if (it == object_node.end()) {
      tinygltf::Node parent;
      parent.name = object;
      it = object_node.emplace(object, static_cast<int>(model.nodes.size())).first;
      model.nodes.push_back(parent);
      model.nodes[0].children.push_back(it->second);
    }
    model.nodes[static_cast<size_t>(it->second)].children.push_back(node_index);
  }
  // glTF requires byteLength ≥ 1: a scene without a mesh has no buffer at all.
  if (!buffer.data.empty()) model.buffers.push_back(buffer);
  model.scenes.push_back(scene);
  model.defaultScene = 0;
  return model;
}

}  // namespace

void save_gltf(const std::string& path, const std::string& scene_name, const std::vector<TriangleMesh>& meshes,
               const Mat3& R_gltf_scene) {
  tinygltf::Model model = gltf_model(scene_name, meshes, R_gltf_scene);
  const bool binary = path.size() > 4 && path.substr(path.size() - 4) == ".glb";
  tinygltf::TinyGLTF writer;
  if (!writer.WriteGltfSceneToFile(&model, path, true, true, true, binary))
    throw std::runtime_error(path + ": cannot write glTF");
}

std::string glb_bytes(const std::string& scene_name, const std::vector<TriangleMesh>& meshes, const Mat3& R_gltf_scene) {
  tinygltf::Model model = gltf_model(scene_name, meshes, R_gltf_scene);
  std::ostringstream out;
  tinygltf::TinyGLTF writer;
  if (!writer.WriteGltfSceneToStream(&model, out, false, true))
    throw std::runtime_error("glTF of scene '" + scene_name + "': cannot be written");
  return out.str();
}

}  // namespace vgrasp::io
