// Accuracy of the full pipeline (detector + pose) on rendered views with ground truth:
// 10 cm red square, 640×480, distances 0.3–3 m, tilt up to 60° (random axis), roll ±45°,
// noise sigma 4 grey levels, blur 0.7 px, non-red clutter. Fixed seeds.
#include <gtest/gtest.h>

#include "accuracy_helpers.hpp"

using namespace vgrasp;
using namespace vgrasp::vision;
using namespace accuracy;

TEST(MarkerAccuracy, FiveHundredIndependentViewsMeetCornerAndPoseTargets) {
  const CameraIntrinsics cam = default_synthetic_camera();
  RenderWorkspace rws;
  RenderOptions ropt;
  ropt.noise_sigma = 4;
  ropt.blur_sigma_px = 0.7;
  ropt.supersample = 6;  // 36 lattice samples per edge pixel: edge quantisation <= 1/72 px, keeps the test < 20 s
  MarkerDetectorConfig cfg;
  cfg.tracking = false;
  std::mt19937_64 rng(2024);
  Stats st;
  int skipped = 0;
  for (int n = 0; n < 500;) {
    const ViewParams p = draw(rng, cam);
    MarkerScene scene;
    scene.X_CO = sample_view(rng, cam, p.dist, p.tilt, p.az, p.roll, p.u, p.v);
    scene.clutter_seed = static_cast<std::uint64_t>(n);
    ropt.seed = static_cast<std::uint64_t>(n) + 1;
    const RenderResult r = render_marker_scene(cam, scene, ropt, rws);
    bool inside = r.corners_in_image;
    for (const auto& c : r.corners_px) inside = inside && c.x() > 4 && c.y() > 4 && c.x() < cam.width - 5 && c.y() < cam.height - 5;
    if (!inside) {
      ++skipped;
      continue;
    }
    MarkerWorkspace ws;
    const MarkerDetection d = detect_marker(r.image, cam, cfg, ws);
    if (!d.found && p.dist < 2.5)
      std::printf("  lost (dist %.3f m, tilt %.1f, roll %.1f, az %.1f, u %.1f, v %.1f, view %d): %s\n", p.dist, p.tilt,
                  p.roll, p.az, p.u, p.v, n, d.lost_reason.c_str());
    score(r, d, true, st);
    ++n;
  }
  st.print("independent views (no tracking)");
  std::printf("  (%d views skipped because a corner fell outside the image)\n", skipped);
  EXPECT_EQ(st.views, 500);
  EXPECT_GE(st.found, 480);                         // measured 489/500; losses at > 50° tilt
  EXPECT_LE(st.wrong, 3);                           // measured 1: an IPPE flip at 3 m (no prior)
  EXPECT_LE(Stats::mean(st.corner), 0.06);          // target 0.1 px; measured ~0.03
  EXPECT_LE(Stats::mean(st.trans_pct), 0.1);        // target 0.5 %; measured ~0.05 %
  EXPECT_LE(Stats::mean(st.rot_deg), 0.3);          // target 0.5°; measured ~0.18°
  EXPECT_GE(st.far_found_m, 2.9);                   // detection out to 3 m
}

