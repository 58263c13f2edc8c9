#pragma once
// The paper's experiments (§4) reproduced on rendered data through the same
// pipeline `model run` uses (operator scripts → build_scene), for
// `model paper` and the table in docs/stereo.md. Each figure twice: with the
// true camera matrices (what the images were rendered through), and with the
// rig a user would have — recovered from §4.1's simulated calibration plate
// with pixel noise, one fresh calibration per seed — next to the paper's.
//  * §4.1 calibration: the 99 plate points (9 per plate × 11 positions,
//    10 mm apart) with pixel noise σ, both cameras calibrated from them
//    (normalised DLT and the paper's h34 = 1 fit), then 99 *other* points
//    (the plate shifted by half a step in x, y and z) with fresh noise
//    triangulated: mean / max 3-D error (paper: < 0.6 mm with 16 mm lenses).
//    The exact-P figure triangulates the same noisy pixels with the true P.
//  * Table 1: the 1.885 cm sphere rendered with the 8 mm rig at ≈ 0.30 m and
//    ≈ 0.37 m, its outline marked: radius error by cone tangency, by the
//    corrected Eqs. (4)–(6) and by the formulas as printed (paper 0.82 %, 0.74 %).
//  * §4.2.2 multi-view: the example scene (box, sphere, cylinder) from two
//    viewpoints; registration residuals and size errors (paper: < 0.6 mm).
//  * Table 2 part mating: the peg face (50.2 × 19.9 mm) and the opening
//    (102.6 × 20.3 mm) rendered 9.1, 8.1, 7.1 cm apart, their corners
//    marked as line intersections: distance error and the go / no-go.
// Each of the three rigs (16 mm, 8 mm, the mating rig) is calibrated with the
// plate placed where its experiment happens; the mating rig's plate grid is
// spread to 5 cm so that it spans the two parts (a 3 cm grid would leave the
// parts' outer corners 7 cm outside the calibrated volume).
#include <string>
#include <vector>

namespace vgrasp::stereo {

/// The figures of §4.2–§4.4 on one rig.
struct PaperFigures {
  double sphere_err_pct[2][3] = {};  ///< [position][cone tangency, corrected Eqs. 4–6, as printed], signed
  double multiview_rms_mm = 0, multiview_max_mm = 0, multiview_size_err_max_mm = 0;
  double mating_err_pct[3] = {0, 0, 0};  ///< |measured − true| / true
  bool mating_go[3] = {false, false, false};
};

/// One seed: one noise draw, one calibration per rig.
struct PaperReproduction {
  unsigned seed = 1;
  double sigma_px = 0.5;
  /// §4.1 on the 99 validation points: [0] normalised DLT, [1] h34 = 1 fit.
  double calib_mean_mm[2] = {0, 0}, calib_max_mm[2] = {0, 0};
  /// The same noisy validation pixels triangulated with the true P.
  double exact_mean_mm = 0, exact_max_mm = 0;
  PaperFigures exact;       ///< modelled with the true camera matrices
  PaperFigures calibrated;  ///< modelled with the rigs calibrated from the plate (normalised DLT)
  std::vector<std::string> errors;  ///< pipeline errors, if any (none expected)
};

PaperReproduction reproduce_paper(unsigned seed = 1, double sigma_px = 0.5);

/// Seeds first_seed … first_seed + n − 1 on up to `threads` threads (0: the
/// hardware's), in seed order.
std::vector<PaperReproduction> reproduce_paper_seeds(unsigned first_seed, int n, double sigma_px = 0.5,
                                                     int threads = 0);

struct FigureStats {
  int n = 0;
  double mean = 0, sd = 0, min = 0, max = 0;
  double mean_abs = 0;  ///< mean of |x| (signed figures: the size of the error)
};
FigureStats figure_stats(const std::vector<double>& values);

/// One row of `model paper`'s table: a figure over the seeds, with the true P
/// and with the calibrated rigs, and the paper's value. A row beats the paper
/// when the calibrated rigs' mean of |value| over the seeds is below `paper_value`.
struct PaperRow {
  std::string experiment, quantity, unit;  ///< unit: "mm" or "%"
  FigureStats exact, calibrated;
  std::string paper;           ///< as the paper states it
  double paper_value = 0;      ///< the paper's figure in `unit`; 0 when it gives none to compare
  int go_exact = -1, go_calibrated = -1;  ///< part mating: how many seeds said "go" (−1: not a mating row)
  bool beats_paper() const;
};
std::vector<PaperRow> paper_table(const std::vector<PaperReproduction>& runs);

}  // namespace vgrasp::stereo
