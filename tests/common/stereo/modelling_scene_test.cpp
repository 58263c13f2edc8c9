// The modelling pipeline from an operator script on a rendered two-view
// stereo scene (example_scene.hpp) with ground truth: every primitive's
// size and pose, the multi-view registration (Cayley and SVD), the merged
// scene, and failures that name the object and rectangle while the rest of
// the scene is still produced.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <stdexcept>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "vgrasp/experiments/example_scene.hpp"
#include "vgrasp/stereo/modelling.hpp"
#include "vgrasp/experiments/paper_constants.hpp"
#include "vgrasp/stereo/scene_render.hpp"
#include "vgrasp/stereo/synthetic_render.hpp"

namespace vgrasp::stereo {
namespace {

const ObjectResult* find(const Scene& s, const std::string& name) {
  for (const auto& o : s.objects)
    if (o.name == name) return &o;
  return nullptr;
}


void print_scene(const char* tag, const Scene& s, const ExampleTruth& t) {
  for (const auto& e : s.errors) std::printf("[%s] error: %s\n", tag, e.c_str());
  for (const auto& c : s.size_checks)
    std::printf("[%s] %s.%s: measured %.3f mm, true %.3f mm, error %+.3f mm (%+.3f %%)\n", tag,
                c.known.object.c_str(), c.known.dimension.c_str(), 1e3 * c.measured_m, 1e3 * c.known.value_m,
                1e3 * c.error_m, 100 * c.relative_error);
  for (const auto& v : s.views)
    if (v.registration)
      std::printf("[%s] view %s: %zu common points, residual rms %.3f mm max %.3f mm, %s%s\n", tag, v.name.c_str(),
                  v.common_points.size(), 1e3 * v.registration->rms_m, 1e3 * v.registration->max_m,
                  v.registration->method == RegistrationMethod::kCayley ? "Cayley" : "SVD",
                  v.registration->fell_back ? " (fell back)" : "");
  (void)t;
}

class ModellingScene : public ::testing::TestWithParam<ExampleRig> {};

TEST_P(ModellingScene, EveryPrimitiveMatchesTheGroundTruth) {
  ExampleOptions opt;
  opt.rig = GetParam();
  const ExampleScene ex = make_example_scene(opt);
  const Scene s = build_scene(ex.script, ex.images, ex.rig);
  const char* tag = GetParam() == ExampleRig::kPaper ? "paper" : "opencv";
  print_scene(tag, s, ex.truth);
  ASSERT_TRUE(s.errors.empty()) << s.errors.front();
  ASSERT_EQ(s.objects.size(), 3u);
  const double scale = GetParam() == ExampleRig::kPaper ? 1.0 : 5.0;
  for (const auto& c : s.size_checks) {
    ASSERT_TRUE(c.ok) << c.error;
    EXPECT_LT(std::abs(c.error_m), 0.6e-3 * scale) << c.known.object << "." << c.known.dimension;
  }
  const ObjectResult* box = find(s, "box");
  ASSERT_TRUE(box && box->ok);
  EXPECT_EQ(box->seen_in_views.size(), 2u);
  const Pose X = box->primitives[0].X_WO();
  EXPECT_LT((X.translation() - ex.truth.box.X_WO.translation()).norm(), 0.6e-3 * scale);
  EXPECT_LT(rotation_angle_between(X, ex.truth.box.X_WO), 1.0 * M_PI / 180);
  const ObjectResult* ball = find(s, "ball");
  ASSERT_TRUE(ball && ball->ok);
  const auto& sph = std::get<Sphere>(ball->primitives[0].geometry);
  EXPECT_LT(std::abs(sph.radius_m - ex.truth.sphere_radius_m) / ex.truth.sphere_radius_m, 0.008);  // paper: 0.74–0.82 %
  EXPECT_LT((sph.centre_W() - ex.truth.sphere_centre_W).norm(), 0.6e-3 * scale);
  ASSERT_TRUE(ball->sphere_radius_paper_corrected_m.has_value());
  EXPECT_LT(std::abs(*ball->sphere_radius_paper_corrected_m - ex.truth.sphere_radius_m) / ex.truth.sphere_radius_m, 0.01);
  const ObjectResult* can = find(s, "can");
  ASSERT_TRUE(can && can->ok);
  const auto& cyl = std::get<Cylinder>(can->primitives[0].geometry);
  const Vec3 axis = cyl.X_WO.linear().col(2);
  EXPECT_LT(std::acos(std::min(1.0, std::abs(axis.dot(ex.truth.cylinder_axis_W)))), 2.0 * M_PI / 180);
  // The turned view is placed where it was rendered from.
  ASSERT_TRUE(s.views[1].ok) << s.views[1].error;
  EXPECT_LT((s.views[1].X_scene_view.translation() - ex.truth.X_W_view2.translation()).norm(), 1e-3 * scale);
  EXPECT_LT(rotation_angle_between(s.views[1].X_scene_view, ex.truth.X_W_view2), 0.3 * M_PI / 180);
}

INSTANTIATE_TEST_SUITE_P(Rigs, ModellingScene, ::testing::Values(ExampleRig::kPaper, ExampleRig::kOpenCv));

}  // namespace
}  // namespace vgrasp::stereo

namespace vgrasp::stereo {
namespace {

ObjectSpec& object_named(OperatorScript& s, const std::string& name, const std::string& view = "front") {
  for (auto& o : s.objects)
    if (o.name == name && o.view == view) return o;
  throw std::logic_error("no object " + name);
}

TEST(ModellingSceneErrors, RectangleOutsideTheImageFailsThatObjectOnlyAndNamesIt) {
  ExampleScene ex = make_example_scene({});
  object_named(ex.script, "box").vertices[1].rects[0][0].rect = cv::Rect(900, 700, 20, 20);
  const Scene s = build_scene(ex.script, ex.images, ex.rig);
  const ObjectResult* box = find(s, "box");
  ASSERT_NE(box, nullptr);
  // The turned view's box is still measured, so the scene's box is that one (ok,
  // seen in one view); the front one failed and says where.
  EXPECT_TRUE(box->ok);
  EXPECT_EQ(box->seen_in_views, std::vector<std::string>{"turned"});
  bool named = false;
  for (const auto& e : s.errors)
    named = named || (e.find("object 'box'") != std::string::npos && e.find("vertex '2'") != std::string::npos &&
                      e.find("left image, rectangle 1 [900, 700, 20, 20]") != std::string::npos &&
                      e.find("outside") != std::string::npos);
  EXPECT_TRUE(named) << (s.errors.empty() ? "no errors" : s.errors.front());
  EXPECT_TRUE(find(s, "ball")->ok);
  EXPECT_TRUE(find(s, "can")->ok);
}

TEST(ModellingSceneErrors, NoEdgeInARectangleAndParallelLinesAreNamed) {
  ExampleOptions opt;
  opt.two_views = false;
  ExampleScene ex = make_example_scene(opt);
  // An empty patch of background for the first rectangle of vertex 1 (right image).
  object_named(ex.script, "box").vertices[0].rects[1][0].rect = cv::Rect(600, 440, 30, 30);
  // A second box whose vertex 1 has the same edge rectangle twice (parallel lines).
  ObjectSpec twin = object_named(ex.script, "box");
  twin.name = "box_twin";
  twin.vertices = object_named(ex.script, "box").vertices;
  twin.vertices[0] = ex.script.objects[0].vertices[2];
  twin.vertices[0].rects[0] = {twin.vertices[0].rects[0][0], twin.vertices[0].rects[0][0]};
  twin.vertices[0].name = "1";
  ex.script.objects.push_back(twin);
  const Scene s = build_scene(ex.script, ex.images, ex.rig);
  const ObjectResult* box = find(s, "box");
  ASSERT_TRUE(box && !box->ok);
  EXPECT_NE(box->error.find("vertex '1', right image, rectangle 1 [600, 440, 30, 30]: no edge"), std::string::npos)
      << box->error;
  const ObjectResult* twin_r = find(s, "box_twin");
  ASSERT_TRUE(twin_r && !twin_r->ok);
  EXPECT_NE(twin_r->error.find("the lines do not intersect"), std::string::npos) << twin_r->error;
  EXPECT_TRUE(find(s, "ball")->ok);
  EXPECT_TRUE(find(s, "can")->ok);
  // The failed rectangle is kept for the overlay, marked failed.
  bool traced = false;
  for (const auto& t : box->features) traced = traced || (t.rect == cv::Rect(600, 440, 30, 30) && t.status != FeatureStatus::kOk);
  EXPECT_TRUE(traced);
}

TEST(ModellingSceneErrors, MissingImageFailsItsViewsObjectsWithTheReason) {
  ExampleScene ex = make_example_scene({});
  ex.images[1].image[1].release();
  ex.images[1].missing_reason[1] = "turned_right.png: file not found";
  const Scene s = build_scene(ex.script, ex.images, ex.rig);
  // Front view: everything modelled. Turned view: nothing measured, cannot be placed.
  EXPECT_EQ(s.objects_ok(), 3);
  EXPECT_FALSE(s.views[1].ok);
  bool named = false;
  for (const auto& e : s.errors) named = named || e.find("right image: no image (turned_right.png: file not found)") != std::string::npos;
  EXPECT_TRUE(named);
  EXPECT_EQ(find(s, "box")->seen_in_views.size(), 1u);
}

TEST(ModellingSceneErrors, ImagesOfAnotherSizeAreRejectedColourIsConverted) {
  ExampleOptions opt;
  opt.two_views = false;
  ExampleScene ex = make_example_scene(opt);
  cv::Mat colour;
  cv::cvtColor(ex.images[0].image[0], colour, cv::COLOR_GRAY2BGR);
  ex.images[0].image[0] = colour;
  Scene s = build_scene(ex.script, ex.images, ex.rig);
  EXPECT_EQ(s.objects_ok(), 3) << (s.errors.empty() ? "" : s.errors.front());
  cv::resize(ex.images[0].image[1], ex.images[0].image[1], cv::Size(320, 240));
  s = build_scene(ex.script, ex.images, ex.rig);
  EXPECT_EQ(s.objects_ok(), 0);
  EXPECT_NE(find(s, "box")->error.find("right image: image is 320x240, the calibration is for 640x480"), std::string::npos)
      << find(s, "box")->error;
}

TEST(ModellingSceneErrors, UnknownViewAndShapeMismatchAreReported) {
  ExampleOptions opt;
  opt.two_views = false;
  ExampleScene ex = make_example_scene(opt);
  ex.script.objects[1].view = "nowhere";
  ex.script.objects[2].ellipses.pop_back();  // a cylinder with one end
  const Scene s = build_scene(ex.script, ex.images, ex.rig);
  ASSERT_EQ(s.objects.size(), 3u);
  EXPECT_TRUE(find(s, "box")->ok);
  EXPECT_NE(find(s, "ball")->error.find("unknown view 'nowhere'"), std::string::npos);
  EXPECT_NE(find(s, "can")->error.find("expected 0 vertices and 2 ellipses"), std::string::npos);
}

TEST(ModellingScene, ThreeViewpointsAreAdjustedIntoTheFirstOnesFrame) {
  ExampleOptions opt;
  opt.view2_rotation_rad = 40.0 * M_PI / 180;
  opt.view3_rotation_rad = 76.4 * M_PI / 180;
  const ExampleScene ex = make_example_scene(opt);
  ASSERT_EQ(ex.script.views.size(), 3u);
  const Scene s = build_scene(ex.script, ex.images, ex.rig);
  ASSERT_TRUE(s.errors.empty()) << s.errors.front();
  ASSERT_TRUE(s.views[2].ok) << s.views[2].error;
  EXPECT_LT((s.views[2].X_scene_view.translation() - ex.truth.X_W_view3.translation()).norm(), 1e-3);
  // Registered to view 2, then adjusted with all three views over every shared point:
  // held to one registration's error (≈ 0.3° from 7 points over ~4 cm), not two chained.
  EXPECT_LT(rotation_angle_between(s.views[2].X_scene_view, ex.truth.X_W_view3), 0.3 * M_PI / 180);
  ASSERT_TRUE(s.views[2].adjustment);
  const ObjectResult* box = find(s, "box");
  EXPECT_EQ(box->seen_in_views.size(), 3u);
  EXPECT_LT((box->primitives[0].X_WO().translation() - ex.truth.box.X_WO.translation()).norm(), 0.6e-3);
  for (const auto& c : s.size_checks) EXPECT_LT(std::abs(c.error_m), 0.6e-3) << c.known.object << "." << c.known.dimension;
}

// A view that shares nothing with the one before it but enough with an earlier
// one is registered to that one (a chain of consecutive views would lose it), and
// the joint adjustment reports every placed view's residuals.
TEST(ModellingScene, AViewSharingPointsOnlyWithAnEarlierViewIsPlaced) {
  ExampleOptions opt;
  opt.view2_rotation_rad = 40.0 * M_PI / 180;
  opt.view3_rotation_rad = 76.4 * M_PI / 180;
  ExampleScene ex = make_example_scene(opt);
  const std::string v2 = ex.script.views[1].name, v3 = ex.script.views[2].name;
  // View 2 measures only the box, view 3 only the ball and the can.
  std::erase_if(ex.script.objects, [&](const ObjectSpec& o) {
    return (o.view == v2 && o.name != "box") || (o.view == v3 && o.name == "box");
  });
  const Scene s = build_scene(ex.script, ex.images, ex.rig);
  ASSERT_TRUE(s.errors.empty()) << s.errors.front();
  ASSERT_TRUE(s.views[2].ok) << s.views[2].error;
  EXPECT_EQ(s.views[2].registered_to, ex.script.views[0].name);
  EXPECT_EQ(s.views[1].registered_to, ex.script.views[0].name);
  EXPECT_LT((s.views[2].X_scene_view.translation() - ex.truth.X_W_view3.translation()).norm(), 1e-3);
  EXPECT_LT(rotation_angle_between(s.views[2].X_scene_view, ex.truth.X_W_view3), 0.6 * M_PI / 180);
  for (size_t k = 0; k < 3; ++k) {
    ASSERT_TRUE(s.views[k].adjustment) << k;
    EXPECT_GE(s.views[k].adjustment->points.size(), 3u) << k;
    EXPECT_LT(s.views[k].adjustment->max_m, 0.5e-3) << k;
  }
  // Without the earlier view's shared objects the view cannot be placed, and says so.
  std::erase_if(ex.script.objects, [&](const ObjectSpec& o) { return o.view == ex.script.views[0].name && o.name != "box"; });
  const Scene t = build_scene(ex.script, ex.images, ex.rig);
  EXPECT_FALSE(t.views[2].ok);
  EXPECT_NE(t.views[2].error.find("expected at least 3"), std::string::npos) << t.views[2].error;
}

TEST(ModellingScene, SvdRegistrationAgreesWithCayleyOnTheExample) {
  ExampleScene ex = make_example_scene({});
  const Scene a = build_scene(ex.script, ex.images, ex.rig);
  ex.script.registration = RegistrationChoice::kSvd;
  const Scene b = build_scene(ex.script, ex.images, ex.rig);
  ASSERT_TRUE(a.views[1].ok && b.views[1].ok);
  EXPECT_EQ(b.views[1].registration->method, RegistrationMethod::kSvd);
  EXPECT_LT((a.views[1].X_scene_view.translation() - b.views[1].X_scene_view.translation()).norm(), 0.2e-3);
  EXPECT_LT(rotation_angle_between(a.views[1].X_scene_view, b.views[1].X_scene_view), 0.1 * M_PI / 180);
}

TEST(ModellingScene, PartMatingAndPointDistancesRunOnTheMergedScene) {
  ExampleOptions opt;
  opt.two_views = false;
  ExampleScene ex = make_example_scene(opt);
  // Two `points` objects: the box's top-face vertices 1 2 3, twice.
  ObjectSpec peg{"peg", PrimitiveType::kPoints, "", "front", ex.script.objects[0].edges, {}, {}};
  for (int k = 0; k < 3; ++k) peg.vertices.push_back(ex.script.objects[0].vertices[k]);
  ObjectSpec hole = peg;
  hole.name = "hole";
  ex.script.objects.push_back(peg);
  ex.script.objects.push_back(hole);
  ex.script.mating.push_back(MatingSpec{"insert", "peg", "hole", 0.0});
  ex.script.known_sizes = {{"peg", "1-2", ex.truth.box.size_m.x()}};
  const Scene s = build_scene(ex.script, ex.images, ex.rig);
  ASSERT_EQ(s.mating.size(), 1u);
  ASSERT_TRUE(s.mating[0].ok) << s.mating[0].error;
  EXPECT_NEAR(s.mating[0].result.distance_m, 0.0, 1e-9);
  EXPECT_NEAR(s.mating[0].result.normal_angle_rad, 0.0, 1e-9);
  ASSERT_TRUE(s.size_checks[0].ok) << s.size_checks[0].error;
  EXPECT_LT(std::abs(s.size_checks[0].error_m), 0.6e-3);
}

TEST(SceneRender, MeshesAreClosedAndTheViewShowsThem) {
  ExampleOptions opt;
  opt.two_views = false;
  const ExampleScene ex = make_example_scene(opt);
  const Scene s = build_scene(ex.script, ex.images, ex.rig);
  const auto meshes = scene_meshes(s, 24);
  ASSERT_EQ(meshes.size(), 3u);
  for (const auto& m : meshes) {
    double volume = 0;  // divergence theorem: positive for outward orientation
    for (const auto& t : m.triangles)
      volume += m.vertices_W[t[0]].dot(m.vertices_W[t[1]].cross(m.vertices_W[t[2]])) / 6;
    EXPECT_GT(volume, 0) << m.name;
  }
  // The box is closed: every directed edge once, and its reverse once.
  std::map<std::pair<int, int>, int> edges;
  for (const auto& t : meshes[0].triangles)
    for (int k = 0; k < 3; ++k) ++edges[{t[k], t[(k + 1) % 3]}];
  for (const auto& [e, n] : edges) {
    EXPECT_EQ(n, 1);
    EXPECT_EQ(edges.count({e.second, e.first}), 1u);
  }
  const auto& box = std::get<Cuboid>(find(s, "box")->primitives[0].geometry);
  double vol = 0;
  for (const auto& t : meshes[0].triangles)
    vol += meshes[0].vertices_W[t[0]].dot(meshes[0].vertices_W[t[1]].cross(meshes[0].vertices_W[t[2]])) / 6;
  EXPECT_NEAR(vol, box.size_m.prod(), 1e-3 * box.size_m.prod());
  // A view from the left camera's centre sees the box where the left image does.
  const CameraDecomposition d = decompose(ex.rig.left.P);
  ViewCamera cam;
  cam.K = d.K;
  cam.X_WC = d.X_WC;
  cam.width = ex.rig.width;
  cam.height = ex.rig.height;
  const cv::Mat img = render_view({meshes[0]}, cam);
  const Vec2 c = project(ex.rig.left.P, box.X_WO.translation());
  const cv::Vec3b centre_px = img.at<cv::Vec3b>(cvRound(c.y()), cvRound(c.x()));
  const cv::Vec3b corner_px = img.at<cv::Vec3b>(2, 2);
  EXPECT_NE(centre_px, corner_px);  // box colour vs background
}

// Every kind of primitive tessellates without zero-area triangles (degenerate
// triangles break normals in viewers), closed solids are closed, and a rectangle is
// one face rather than two coincident opposite ones (z-fighting).
TEST(SceneRender, MeshesHaveNoDegenerateTrianglesAndRectanglesOneFace) {
  Pose X = Pose::Identity();
  X.linear() = Eigen::AngleAxisd(0.4, Vec3(1, 2, 3).normalized()).toRotationMatrix();
  X.translation() = Vec3(0.1, -0.05, 0.4);
  Cuboid box;
  box.X_WO = X;
  box.size_m = Vec3(0.03, 0.02, 0.01);
  Sphere ball;
  ball.X_WO = X;
  ball.radius_m = 0.02;
  Cylinder can;
  can.X_WO = X;
  can.radius_m = 0.01;
  can.height_m = 0.03;
  Cone cone;
  cone.X_WO = X;
  cone.base_radius_m = 0.015;
  cone.height_m = 0.02;
  Pyramid pyr;
  pyr.base_W = {X * Vec3(0, 0, 0), X * Vec3(0.02, 0, 0), X * Vec3(0.02, 0.02, 0), X * Vec3(0, 0.02, 0)};
  pyr.apex_W = X * Vec3(0.01, 0.01, 0.03);
  PlanarRect rect;
  rect.X_WO = X;
  rect.width_m = 0.8;
  rect.height_m = 2.0;
  const std::vector<Primitive> prims = {{"box", box, {}, {}},   {"ball", ball, {}, {}}, {"can", can, {}, {}},
                                        {"cone", cone, {}, {}}, {"pyr", pyr, {}, {}},   {"door", rect, {}, {}}};
  for (const Primitive& p : prims) {
    const TriangleMesh m = mesh_of(p, 24);
    ASSERT_FALSE(m.triangles.empty()) << p.name;
    std::map<std::pair<int, int>, int> edges;
    for (const auto& t : m.triangles) {
      const Vec3 &a = m.vertices_W[t[0]], &b = m.vertices_W[t[1]], &c = m.vertices_W[t[2]];
      const double longest = std::max({(b - a).norm(), (c - b).norm(), (a - c).norm()});
      EXPECT_GT((b - a).cross(c - a).norm(), 1e-6 * longest * longest) << p.name << ": zero-area triangle";
      for (int k = 0; k < 3; ++k) ++edges[{t[k], t[(k + 1) % 3]}];
    }
    if (p.name == "door") {
      EXPECT_EQ(m.triangles.size(), 2u);
      continue;
    }
    for (const auto& [e, n] : edges) {  // closed and consistently oriented
      EXPECT_EQ(n, 1) << p.name;
      EXPECT_EQ(edges.count({e.second, e.first}), 1u) << p.name;
    }
  }
}

}  // namespace
}  // namespace vgrasp::stereo

namespace vgrasp::stereo {
namespace {

// A door-like rectangle (rendered face, corners as line intersections) through
// an operator script: width, height and normal recovered.
TEST(ModellingScene, RectangleFromARenderedFace) {
  StereoRig rig;
  rig.left.P = paper::H_L_m();
  rig.right.P = paper::H_R_m();
  rig.width = paper::kImageWidth;
  rig.height = paper::kImageHeight;
  const Mat34 P[2] = {rig.left.P, rig.right.P};
  const CameraDecomposition dL = decompose(P[0]), dR = decompose(P[1]);
  const Vec3 n = -(dL.optical_axis_W() + dR.optical_axis_W()).normalized();  // facing the cameras
  const Vec3 x = n.unitOrthogonal(), y = n.cross(x);
  const Vec3 c = paper::optical_axes_crossing(P[0], P[1]).p_W;
  const double W = 0.040, H = 0.028;
  const std::vector<Vec3> quad = {c - 0.5 * W * x - 0.5 * H * y, c + 0.5 * W * x - 0.5 * H * y,
                                  c + 0.5 * W * x + 0.5 * H * y, c - 0.5 * W * x + 0.5 * H * y};
  OperatorScript s;
  s.views.push_back(ViewSpec{"v", {"l", "r"}});
  ObjectSpec door{"door", PrimitiveType::kRectangle, "door", "v", EdgeOptions{EdgeOperator::kKirsch, 20, true}, {}, {}};
  ViewImages vi;
  for (int i = 0; i < 2; ++i) {
    cv::Mat img(480, 640, CV_8U, cv::Scalar(45));
    std::vector<Vec2> px;
    for (const Vec3& q : quad) px.push_back(project(P[i], q));
    fill_polygon_aa(img, px, 180);
    blur_and_noise(img, 0.8, 2.0, 40 + i);
    vi.image[i] = img;
  }
  for (size_t k = 0; k < 4; ++k) {
    VertexSpec v{std::to_string(k + 1), {}};
    for (size_t nb : {(k + 1) % 4, (k + 3) % 4})
      for (int i = 0; i < 2; ++i) {
        const Vec2 a = project(P[i], quad[k] + 0.3 * (quad[nb] - quad[k])), b = project(P[i], quad[k] + 0.5 * (quad[nb] - quad[k]));
        const int x0 = static_cast<int>(std::min(a.x(), b.x())) - 4, y0 = static_cast<int>(std::min(a.y(), b.y())) - 4;
        v.rects[i].push_back(RectSpec{cv::Rect(x0, y0, static_cast<int>(std::abs(a.x() - b.x())) + 9,
                                               static_cast<int>(std::abs(a.y() - b.y())) + 9), {}, {}});
      }
    door.vertices.push_back(v);
  }
  s.objects.push_back(door);
  const Scene sc = build_scene(s, {vi}, rig);
  ASSERT_TRUE(sc.errors.empty()) << sc.errors.front();
  const auto& r = std::get<PlanarRect>(sc.objects[0].primitives[0].geometry);
  EXPECT_NEAR(r.width_m, W, 0.3e-3);
  EXPECT_NEAR(r.height_m, H, 0.3e-3);
  EXPECT_LT(std::acos(std::min(1.0, std::abs(r.X_WO.linear().col(2).dot(n)))), 1.0 * M_PI / 180);
  EXPECT_EQ(sc.objects[0].label, "door");
}

}  // namespace
}  // namespace vgrasp::stereo
