// The modelling tool's files: stereo calibration YAML (both routes), operator
// scripts (round trip, every error names the key) and the scene exports
// (JSON fields, glTF read back with tinygltf).
#include <filesystem>
#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <tiny_gltf.h>

#include "../support/temp_dir.hpp"
#include "vgrasp/io/operator_script_yaml.hpp"
#include "vgrasp/io/scene_export.hpp"
#include "vgrasp/io/stereo_calibration_yaml.hpp"
#include "vgrasp/stereo/camera_matrix.hpp"
#include "vgrasp/experiments/example_scene.hpp"

namespace vgrasp::io {
namespace {

using ::testing::HasSubstr;
using namespace vgrasp::stereo;

class ModelFiles : public vgrasp::testing::TempDirTest {
 protected:
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  std::string slurp(const std::string& p) const {
    std::ifstream f(p);
    return std::string(std::istreambuf_iterator<char>(f), {});
  }
  void expect_error(const std::string& text, const std::string& what) {
    try {
      parse_operator_script(text, "script.yaml");
      ADD_FAILURE() << "no error for: " << text;
    } catch (const std::runtime_error& e) {
      EXPECT_THAT(e.what(), HasSubstr(what));
    }
  }
};

TEST_F(ModelFiles, StereoCalibrationRoundTripsForBothRoutes) {
  for (ExampleRig r : {ExampleRig::kPaper, ExampleRig::kOpenCv}) {
    ExampleOptions o;
    o.rig = r;
    o.two_views = false;
    const StereoRig rig = make_example_scene(o).rig;
    save_stereo_calibration(path("c.yaml"), rig);
    const StereoRig back = load_stereo_calibration(path("c.yaml"));
    EXPECT_LT((back.left.P - rig.left.P).norm(), 1e-9 * rig.left.P.norm());
    EXPECT_LT((back.right.P - rig.right.P).norm(), 1e-9 * rig.right.P.norm());
    EXPECT_EQ(back.left.intrinsics.has_value(), rig.left.intrinsics.has_value());
    if (rig.right.intrinsics) {
      EXPECT_EQ(back.right.intrinsics->distortion, rig.right.intrinsics->distortion);
      EXPECT_DOUBLE_EQ(back.right.intrinsics->fx, rig.right.intrinsics->fx);
    }
    EXPECT_EQ(back.width, 640);
    // The same text from memory (the network route).
    const StereoRig mem = parse_stereo_calibration(slurp(path("c.yaml")), "request.calibration");
    EXPECT_LT((mem.right.P - rig.right.P).norm(), 1e-9 * rig.right.P.norm());
  }
}

TEST_F(ModelFiles, StereoCalibrationErrorsNameTheFileAndField) {
  ExampleOptions o;
  o.two_views = false;
  save_stereo_calibration(path("c.yaml"), make_example_scene(o).rig);
  std::string text = slurp(path("c.yaml"));
  auto without = [&](const std::string& key) {
    std::string t = text;
    // The key's line and its indented continuation lines.
    const auto a = t.find("\n" + key + ":") + 1;
    auto b = t.find('\n', a);
    while (b + 1 < t.size() && t[b + 1] == ' ') b = t.find('\n', b + 1);
    t.erase(a, b - a + 1);
    return t;
  };
  auto error_of = [](const std::string& t) -> std::string {
    try {
      parse_stereo_calibration(t, "rig.yaml");
    } catch (const std::runtime_error& e) {
      return e.what();
    }
    return "no error";
  };
  EXPECT_THAT(error_of(without("P_R")), HasSubstr("rig.yaml: P_R: missing"));
  EXPECT_THAT(error_of(without("image_width")), HasSubstr("rig.yaml: image_width: missing"));
  std::string singular = text;
  const auto p = singular.find("P_L");
  const auto d = singular.find("data", p);
  const auto e = singular.find(']', d);
  singular.replace(d, e - d + 1, "data: [ 0., 0., 0., 1., 0., 0., 0., 1., 0., 0., 0., 1. ]");
  EXPECT_THAT(error_of(singular), HasSubstr("P_L: left 3x3 block is singular"));
  EXPECT_THAT(error_of("%YAML:1.0\n---\nformat: \"something else\"\n"), HasSubstr("format: expected"));
  EXPECT_THAT(error_of(""), HasSubstr("empty"));
  try {
    load_stereo_calibration(path("missing.yaml"));
    ADD_FAILURE();
  } catch (const std::runtime_error& ex) {
    EXPECT_THAT(ex.what(), HasSubstr("missing.yaml: file not found"));
  }
}

TEST_F(ModelFiles, OperatorScriptRoundTrips) {
  ExampleScene ex = make_example_scene({});
  ex.script.objects[0].vertices[0].rects[1][1].op = EdgeOperator::kKirsch;
  ex.script.objects[0].vertices[0].rects[1][1].threshold = 42.5;
  ex.script.mating.push_back({"insert", "box", "ball", 0.001});
  const std::string yaml = operator_script_to_yaml(ex.script);
  const OperatorScript back = parse_operator_script(yaml, "round.yaml");
  EXPECT_EQ(operator_script_to_yaml(back), yaml);
  ASSERT_EQ(back.objects.size(), ex.script.objects.size());
  EXPECT_EQ(back.objects[0].vertices[0].rects[1][1].op, EdgeOperator::kKirsch);
  EXPECT_EQ(back.objects[0].vertices[0].rects[1][1].threshold, 42.5);
  EXPECT_EQ(back.objects[0].vertices[0].rects[1][0].rect, ex.script.objects[0].vertices[0].rects[1][0].rect);
  EXPECT_EQ(back.objects[2].type, PrimitiveType::kCylinder);
  EXPECT_EQ(back.views[1].image[1], "turned_right.png");
  EXPECT_EQ(back.known_sizes.size(), ex.script.known_sizes.size());
  EXPECT_EQ(back.mating[0].margin_m, 0.001);
}

TEST_F(ModelFiles, OperatorScriptErrorsNameTheKey) {
  const std::string head = "format: vgrasp.operator_script/1\ncalibration: c.yaml\nviews: [{name: v, left: l.png, right: r.png}]\n";
  expect_error("format: other\n", "format: expected \"vgrasp.operator_script/1\"");
  expect_error(head + "objects: [{name: b, type: blob}]\n", "objects[0].type: unknown type 'blob'");
  expect_error(head + "objects: [{name: b, type: sphere, ellipses: [{left: [1, 2, 3], right: [1, 2, 3, 4]}]}]\n",
               "objects[0].ellipses[0].left: expected [x, y, w, h]");
  expect_error(head + "objects: [{name: b, type: sphere, ellipses: [{left: [1, 2, 0, 4], right: [1, 2, 3, 4]}]}]\n",
               "with w, h > 0");
  expect_error(head + "objects: [{name: b, type: cuboid, vertices: []}]\n", "expected 4 vertices and 0 ellipses");
  expect_error(head + "objects: [{name: b, type: sphere, detector: canny, ellipses: [{left: [1, 2, 3, 4], right: [1, 2, 3, 4]}]}]\n",
               "objects[0].detector: unknown detector 'canny'");
  expect_error(head + "objects: [{name: b, type: sphere, view: w, ellipses: [{left: [1, 2, 3, 4], right: [1, 2, 3, 4]}]}]\n",
               "objects[0].view: no view named 'w'");
  expect_error(head + "objects: []\nextra: 1\n", "extra: unknown key");
  expect_error(head + "objects: [{name: p, type: points, vertices: [{left: [[1, 2, 3, 4]], right: [[1, 2, 3, 4], [1, 2, 3, 4]]}]}]\n",
               "objects[0].vertices[0].left: expected a list of 2 to 16 rectangles");
  expect_error("views: [", "not valid YAML");
}

TEST_F(ModelFiles, SceneJsonAndGltfDescribeTheModel) {
  const ExampleScene ex = make_example_scene({});
  const Scene s = build_scene(ex.script, ex.images, ex.rig);
  const nlohmann::json j = scene_to_json(s, ex.rig);
  EXPECT_EQ(j["format"], "vgrasp.scene/1");
  EXPECT_EQ(j["units"]["length"], "m");
  ASSERT_EQ(j["objects"].size(), 3u);
  const auto& box = j["objects"][0];
  EXPECT_EQ(box["name"], "box");
  EXPECT_EQ(box["seen_in_views"].size(), 2u);
  EXPECT_NEAR(box["primitives"][0]["dimensions_m"]["length"].get<double>(), ex.truth.box.size_m.x(), 0.6e-3);
  EXPECT_EQ(box["primitives"][0]["X_scene_object"]["rotation_wxyz"].size(), 4u);
  EXPECT_TRUE(j["views"][1]["ok"].get<bool>());
  EXPECT_EQ(j["views"][1]["registration"]["method"], "cayley");
  EXPECT_EQ(j["size_checks"].size(), ex.script.known_sizes.size());

  const auto meshes = scene_meshes(s);
  save_gltf(path("scene.gltf"), s.name, meshes);
  save_gltf(path("scene.glb"), s.name, meshes);
  for (const char* f : {"scene.gltf", "scene.glb"}) {
    tinygltf::TinyGLTF loader;
    tinygltf::Model model;
    std::string err, warn;
    const bool ok = std::string(f).ends_with(".glb") ? loader.LoadBinaryFromFile(&model, &err, &warn, path(f))
                                                     : loader.LoadASCIIFromFile(&model, &err, &warn, path(f));
    ASSERT_TRUE(ok) << err;
    EXPECT_EQ(model.meshes.size(), meshes.size());
    ASSERT_EQ(model.scenes.size(), 1u);
    ASSERT_EQ(model.scenes[0].nodes.size(), 1u);  // the Y-up root
    EXPECT_EQ(model.nodes[static_cast<std::size_t>(model.scenes[0].nodes[0])].children.size(), 3u);  // box, ball, can
    const auto& acc = model.accessors[model.meshes[0].primitives[0].attributes.at("POSITION")];
    EXPECT_EQ(acc.count, 3 * meshes[0].triangles.size());
    // The bounding box of the box mesh contains the box centre.
    const Vec3 c = ex.truth.box.X_WO.translation();
    for (int k = 0; k < 3; ++k) {
      EXPECT_LT(acc.minValues[k], c[k]);
      EXPECT_GT(acc.maxValues[k], c[k]);
    }
  }
}

// The glTF is in the viewers' convention: +Y is the image's up and +Z points to the
// camera. Checked on the example rig through the left camera's own projection: of two
// scene points on one image column, the one higher in the image has the larger glTF y;
// of two on one line of sight, the nearer to the camera the larger glTF z.
// (So a Y-up viewer no longer shows the paper's rig upside down.)
TEST_F(ModelFiles, TheGltfIsYUpAsTheLeftCameraSawIt) {
  const ExampleScene ex = make_example_scene({});
  const Mat3 R = viewer_rotation(ex.rig);
  EXPECT_NEAR(R.determinant(), 1.0, 1e-9);
  const auto cam = stereo::decompose(ex.rig.left.P);
  const Vec3 c = ex.truth.box.X_WO.translation();                     // a point of the scene
  const Vec3 up_in_image = cam.X_WC.linear() * Vec3(0, -1, 0);        // towards smaller v
  auto pixel = [&](const Vec3& p) {
    const Eigen::Vector3d h = ex.rig.left.P * p.homogeneous();
    return Vec2(h.x() / h.z(), h.y() / h.z());
  };
  const Vec3 higher = c + 0.02 * up_in_image;
  ASSERT_LT(pixel(higher).y(), pixel(c).y() - 1.0) << "higher in the image";
  // (nearly straight up: the rig's K has a little skew)
  EXPECT_LT(std::abs(pixel(higher).x() - pixel(c).x()), 0.1 * std::abs(pixel(higher).y() - pixel(c).y()));
  EXPECT_GT((R * higher).y(), (R * c).y() + 0.019);
  const Vec3 nearer = c + 0.05 * (cam.X_WC.translation() - c).normalized();
  EXPECT_GT((R * nearer).z(), (R * c).z() + 0.049);
  // And save_gltf writes that rotation on the root node.
  save_gltf(path("y_up.gltf"), "y_up", scene_meshes(build_scene(ex.script, ex.images, ex.rig)), R);
  tinygltf::TinyGLTF loader;
  tinygltf::Model model;
  std::string err, warn;
  ASSERT_TRUE(loader.LoadASCIIFromFile(&model, &err, &warn, path("y_up.gltf"))) << err;
  const auto& root = model.nodes[static_cast<std::size_t>(model.scenes[0].nodes[0])];
  ASSERT_EQ(root.rotation.size(), 4u);
  const Eigen::Quaterniond q(root.rotation[3], root.rotation[0], root.rotation[1], root.rotation[2]);
  EXPECT_LT((q.toRotationMatrix() - R).norm(), 1e-9);
}

// A scene with nothing modelled still writes a valid glTF: no zero-length buffer
// (the schema's buffer.byteLength minimum is 1), and it loads.
TEST_F(ModelFiles, AnEmptySceneWritesAValidGltf) {
  save_gltf(path("empty.gltf"), "empty", {});
  std::ifstream f(path("empty.gltf"));
  const nlohmann::json j = nlohmann::json::parse(f);
  EXPECT_EQ(j["asset"]["version"], "2.0");
  if (j.contains("buffers")) {
    for (const auto& b : j["buffers"]) EXPECT_GE(b["byteLength"].get<long>(), 1) << b.dump();
  }
  tinygltf::TinyGLTF loader;
  tinygltf::Model model;
  std::string err, warn;
  EXPECT_TRUE(loader.LoadASCIIFromFile(&model, &err, &warn, path("empty.gltf"))) << err;
  EXPECT_TRUE(model.meshes.empty());
}

}  // namespace
}  // namespace vgrasp::io
