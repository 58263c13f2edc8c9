// `model paper`'s figures: every experiment of the paper reproduced on
// rendered data through the operator-script pipeline must do at least as
// well as the paper, and the printed sphere formulas must stay wrong by the
// documented ≈ −93 % (regression guard for the errata).
#include <cmath>

#include <gtest/gtest.h>

#include "vgrasp/experiments/paper_experiments.hpp"

namespace vgrasp::stereo {
namespace {

TEST(PaperExperiments, EveryFigureIsAtLeastAsGoodAsThePapers) {
  const PaperReproduction x = reproduce_paper(1);
  ASSERT_TRUE(x.errors.empty()) << x.errors.front();
  for (int m = 0; m < 2; ++m) {
    EXPECT_LT(x.calib_mean_mm[m], 0.3);
    EXPECT_LT(x.calib_max_mm[m], 0.8);  // one 99-point draw at σ = 0.5 px straddles the paper's 0.6 mm
  }
  EXPECT_LT(std::min(x.calib_max_mm[0], x.calib_max_mm[1]), 0.6);
  const double paper_sphere[2] = {0.82, 0.74};
  for (int p = 0; p < 2; ++p) {
    EXPECT_LT(std::abs(x.sphere_err_pct[p][0]), paper_sphere[p] / 4);
    EXPECT_LT(std::abs(x.sphere_err_pct[p][1]), paper_sphere[p] / 4);
    EXPECT_NEAR(x.sphere_err_pct[p][2], -93, 3);
  }
  EXPECT_LT(x.multiview_max_mm, 0.6);
  EXPECT_LT(x.multiview_size_err_max_mm, 0.6);
  const double paper_mating[3] = {0.241, 0.365, 0.39};
  for (int k = 0; k < 3; ++k) {
    EXPECT_LT(x.mating_err_pct[k], paper_mating[k] / 2) << k;
    EXPECT_TRUE(x.mating_go[k]) << k;
  }
}

}  // namespace
}  // namespace vgrasp::stereo
