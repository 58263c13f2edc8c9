#pragma once
// The paper's experiments (§4) reproduced on rendered data through the same
// pipeline `model run` uses (operator scripts → build_scene), for
// `model paper` and the table in docs/stereo.md. Fixed seeds; each figure next to
// the paper's.
//  * §4.1 calibration: the 99 plate points (9 per plate × 11 positions,
//    10 mm apart) with pixel noise σ, both cameras calibrated from them
//    (normalised DLT and the paper's h34 = 1 fit), then a second noisy set
//    triangulated: mean / max 3-D error (paper: < 0.6 mm with 16 mm lenses).
//  * Table 1: the 1.885 cm sphere rendered with the 8 mm rig at ≈ 0.30 m and
//    ≈ 0.37 m, its outline marked: radius error by cone tangency, by the
//    corrected Eqs. (4)–(6) and by the formulas as printed (paper 0.82 %, 0.74 %).
//  * §4.2.2 multi-view: the example scene (box, sphere, cylinder) from two
//    viewpoints; registration residuals and size errors (paper: < 0.6 mm).
//  * Table 2 part mating: the peg face (50.2 × 19.9 mm) and the opening
//    (102.6 × 20.3 mm) rendered 9.1, 8.1, 7.1 cm apart, their corners
//    marked as line intersections: distance error and the go / no-go.
#include <string>
#include <vector>

namespace vgrasp::stereo {

struct PaperReproduction {
  double sigma_px = 0.5;
  double calib_mean_mm[2] = {0, 0}, calib_max_mm[2] = {0, 0};  ///< [0] DLT, [1] h34
  double sphere_err_pct[2][3] = {};  ///< [position][cone, corrected, printed]
  double multiview_rms_mm = 0, multiview_max_mm = 0, multiview_size_err_max_mm = 0;
  double mating_err_pct[3] = {0, 0, 0};
  bool mating_go[3] = {false, false, false};
  std::vector<std::string> errors;  ///< pipeline errors, if any (none expected)
};

PaperReproduction reproduce_paper(unsigned seed = 1);

}  // namespace vgrasp::stereo
