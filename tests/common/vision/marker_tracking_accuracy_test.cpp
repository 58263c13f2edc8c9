// Accuracy of the full pipeline (detector + pose) on rendered views with ground truth:
// 10 cm red square, 640×480, distances 0.3–3 m, tilt up to 60° (random axis), roll ±45°,
// noise sigma 4 grey levels, blur 0.7 px, non-red clutter. Fixed seeds.
// Tracking on: sequences.
#include <gtest/gtest.h>

#include "accuracy_helpers.hpp"

using namespace vgrasp;
using namespace vgrasp::vision;
using namespace accuracy;

// Smooth sequences (10 frames each, pose interpolated between two random views) with
// tracking on: the previous pose resolves the planar IPPE ambiguity and the previous
// labels keep the corner numbering. Flips are counted on the tracked frames.
TEST(MarkerTrackingAccuracy, TrackedSequencesHaveNoFlipsAndStableLabels) {
  const CameraIntrinsics cam = default_synthetic_camera();
  RenderWorkspace rws;
  RenderOptions ropt;
  ropt.noise_sigma = 4;
  ropt.blur_sigma_px = 0.7;
  ropt.supersample = 6;  // 36 lattice samples per edge pixel: edge quantisation <= 1/72 px, keeps the test < 20 s
  MarkerDetectorConfig cfg;
  std::mt19937_64 rng(77);
  Stats first, tracked;
  int n_tracked_frames = 0, label_changes = 0;
  for (int seq = 0; seq < 30; ++seq) {
    ViewParams a = draw(rng, cam), b = draw(rng, cam);
    MarkerWorkspace ws;
    int s0 = -1;
    for (int f = 0; f < 10; ++f) {
      const double t = f / 9.0;
      ViewParams p;
      p.dist = a.dist + t * (b.dist - a.dist);
      p.tilt = a.tilt + t * (b.tilt - a.tilt);
      p.az = a.az + t * (b.az - a.az) * 0.2;
      p.roll = a.roll + t * (b.roll - a.roll);
      p.u = a.u + t * (b.u - a.u);
      p.v = a.v + t * (b.v - a.v);
      MarkerScene scene;
      scene.X_CO = sample_view(rng, cam, p.dist, p.tilt, p.az, p.roll, p.u, p.v);
      scene.clutter_seed = static_cast<std::uint64_t>(seq);
      ropt.seed = static_cast<std::uint64_t>(1000 + seq * 10 + f);
      const RenderResult r = render_marker_scene(cam, scene, ropt, rws);
      MarkerDetection d = detect_marker(r.image, cam, cfg, ws);
      if (!d.found) {
        s0 = -1;  // lost: the next detection is a first frame again
        continue;
      }
      if (s0 < 0) {
        s0 = rule_shift(r.corners_px);
        score(r, d, true, first);
        continue;
      }
      // Tracked frame: labels must continue those of the first frame of this run.
      ++n_tracked_frames;
      int best = 0;
      double be = 1e300;
      for (int s = 0; s < 4; ++s) {
        double e = 0;
        for (int k = 0; k < 4; ++k) e += (d.corners_px[k] - r.corners_px[(k + s) % 4]).squaredNorm();
        if (e < be) be = e, best = s;
      }
      if (best != s0) ++label_changes;
      // Score against GT relabelled with the run's labels.
      RenderResult rr = r;
      for (int k = 0; k < 4; ++k) rr.corners_px[k] = r.corners_px[(k + s0) % 4];
      rr.X_CO.linear() = r.X_CO.linear() * Eigen::AngleAxisd(-s0 * M_PI / 2, Vec3::UnitZ()).toRotationMatrix();
      score(rr, d, false, tracked);
    }
  }
  first.print("first frames of runs");
  tracked.print("tracked frames");
  std::printf("  tracked frames %d, label changes %d\n", n_tracked_frames, label_changes);
  EXPECT_GE(n_tracked_frames, 200);
  EXPECT_EQ(label_changes, 0);
  EXPECT_EQ(tracked.flips, 0);
  EXPECT_EQ(tracked.wrong, 0);
  EXPECT_LE(Stats::mean(tracked.corner), 0.06);
}
