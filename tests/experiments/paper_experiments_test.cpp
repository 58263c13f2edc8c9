// `model paper`'s figures over several seeds, each seed with its own noise draw
// and its own calibration of every rig. §4.1 is held to what the pixel noise
// implies: the first-order (Cramér–Rao) 3-D error of triangulating points seen
// with σ = 0.5 px through the true cameras, computed here from the projection's
// Jacobian alone. The later experiments, modelled with the calibrated rigs, must
// beat the paper's figures on average and stay within a few times the paper's
// on the worst seed, and the calibration must visibly enter them (the calibrated
// spread is many times the true-P spread). The printed sphere formulas must stay
// wrong by the documented ≈ −93 % (regression guard for the errata).
#include <cmath>

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include "vgrasp/experiments/paper_constants.hpp"
#include "vgrasp/experiments/paper_experiments.hpp"

namespace vgrasp::stereo {
namespace {

constexpr int kSeeds = 16;
constexpr double kSigmaPx = 0.5;

// RMS 3-D error (m) of triangulating p from pixels with noise σ in both images:
// sqrt(σ² tr((AᵀA)⁻¹)), A the 4×3 Jacobian of the two projections.
double predicted_rms_error_m(const Mat34& PL, const Mat34& PR, const Vec3& p, double sigma_px) {
  Eigen::Matrix<double, 4, 3> A;
  for (int i = 0; i < 2; ++i) {
    const Mat34& P = i ? PR : PL;
    const Vec3 x = P * p.homogeneous();
    for (int r = 0; r < 2; ++r)
      A.row(2 * i + r) = (P.row(r).head<3>() * x.z() - x(r) * P.row(2).head<3>()) / (x.z() * x.z());
  }
  return sigma_px * std::sqrt((A.transpose() * A).inverse().trace());
}

class PaperExperiments : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    runs_ = new std::vector<PaperReproduction>(reproduce_paper_seeds(1, kSeeds, kSigmaPx, 2));
  }
  static void TearDownTestSuite() { delete runs_; }
  static const PaperRow& row(const std::string& quantity_start) {
    static const std::vector<PaperRow> rows = paper_table(*runs_);
    for (const PaperRow& r : rows)
      if (r.quantity.rfind(quantity_start, 0) == 0) return r;
    throw std::logic_error("no row '" + quantity_start + "'");
  }
  static std::vector<PaperReproduction>* runs_;
};
std::vector<PaperReproduction>* PaperExperiments::runs_ = nullptr;

TEST_F(PaperExperiments, RunWithoutPipelineErrors) {
  for (const PaperReproduction& r : *runs_) EXPECT_TRUE(r.errors.empty()) << "seed " << r.seed << ": " << r.errors.front();
}

TEST_F(PaperExperiments, StereoAccuracyIsWhatThePixelNoiseImplies) {
  const auto other = paper::plate_points_for_rig_m(paper::H_L_m(), paper::H_R_m(), 11, 0.010, 0.015, Vec3(0.5, 0.5, 0.5));
  double ss = 0;
  for (const Vec3& p : other) ss += std::pow(predicted_rms_error_m(paper::H_L_m(), paper::H_R_m(), p, kSigmaPx), 2);
  const double rms_mm = 1e3 * std::sqrt(ss / other.size());
  // The mean of |e| of a flat 3-D Gaussian (depth dominates) is 0.8–1.0 × its RMS; the
  // calibration from 99 equally noisy points adds about a tenth more.
  for (int m = 0; m < 2; ++m) {
    const PaperRow& r = row(m ? "mean 3-D error of 99 other points, σ 0.5 px, h34" : "mean 3-D error of 99 other points, σ 0.5 px, normalised DLT");
    EXPECT_GT(r.exact.mean, 0.75 * rms_mm);
    EXPECT_LT(r.exact.mean, 1.05 * rms_mm);
    EXPECT_GT(r.calibrated.mean, r.exact.mean);
    EXPECT_LT(r.calibrated.mean, 1.25 * rms_mm) << "predicted rms " << rms_mm << " mm";
  }
}

TEST_F(PaperExperiments, CalibratedRigsBeatThePaperOnAverageAndNeverByFar) {
  for (const char* q : {"radius error at ≈ 0.30 m (8 mm lenses), cone tangency", "radius error at ≈ 0.30 m (8 mm lenses), corrected",
                        "radius error at ≈ 0.37 m (8 mm lenses), cone tangency", "radius error at ≈ 0.37 m (8 mm lenses), corrected",
                        "rms of the common points", "largest common-point residual", "largest error of a known size",
                        "plane distance error at 91 mm", "plane distance error at 81 mm", "plane distance error at 71 mm"}) {
    const PaperRow& r = row(q);
    EXPECT_TRUE(r.beats_paper()) << q << ": calibrated mean |x| " << r.calibrated.mean_abs << ", paper " << r.paper_value;
    EXPECT_LT(std::max(std::abs(r.calibrated.min), std::abs(r.calibrated.max)), 2.5 * r.paper_value) << q;
    if (r.go_calibrated >= 0) {
      EXPECT_EQ(r.go_calibrated, kSeeds) << q;
    }
  }
}

TEST_F(PaperExperiments, CalibrationErrorEntersTheFigures) {
  // With the true P the sphere's radius is exact to a few hundredths of a percent; the
  // calibrated 8 mm rig's scale error moves it by tenths, differently for every seed.
  const PaperRow& s = row("radius error at ≈ 0.30 m (8 mm lenses), cone tangency");
  EXPECT_LT(s.exact.mean_abs, 0.1);
  EXPECT_GT(s.calibrated.sd, 5 * s.exact.sd);
  const PaperRow& m = row("plane distance error at 91 mm");
  EXPECT_GT(m.calibrated.mean_abs, m.exact.mean_abs);
}

TEST_F(PaperExperiments, PrintedSphereFormulasStayWrong) {
  for (const char* q : {"radius error at ≈ 0.30 m (8 mm lenses), Eqs. 4–6 as printed", "radius error at ≈ 0.37 m (8 mm lenses), Eqs. 4–6 as printed"}) {
    EXPECT_NEAR(row(q).exact.mean, -93, 3) << q;
    EXPECT_NEAR(row(q).calibrated.mean, -93, 3) << q;
  }
}

}  // namespace
}  // namespace vgrasp::stereo
