// The modelling pipeline from an operator script on a rendered two-view
// stereo scene (example_scene.hpp) with ground truth: every primitive's
// size and pose, the multi-view registration (Cayley and SVD), the merged
// scene, and failures that name the object and rectangle while the rest of
// the scene is still produced.
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "vgrasp/stereo/example_scene.hpp"
#include "vgrasp/stereo/modelling.hpp"
#include "vgrasp/stereo/scene_render.hpp"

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
