// model: human-assisted stereo modelling (the paper "Human-assisted virtual
// environment modeling for robots"), from an operator script.
//   model run scripts/examples/stereo/desk.yaml --out reports/model
//   model example DIR [--rig paper|opencv]    # renders a stereo data set + its script
//   model interactive --left L.png --right R.png --calibration C.yaml --save S.yaml
//   model calibrate --left L*.png --right R*.png --board 9x6 --square 0.025 -o C.yaml
//   model calibrate --points plate.csv --size 640x480 [--h34] -o C.yaml
//   model paper [--seeds 100]                 # the paper's experiments, true and calibrated P, Markdown table
// `run` writes scene.json, scene.gltf, <view>_{left,right}_overlay.png and
// view.png (the modelled scene with the robot) and prints one line per
// object. Exit 0 when every object was modelled, 2 when some were not (the
// rest of the scene is still written), 1 when the script or calibration is
// unusable.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>

#include "interactive.hpp"
#include "vgrasp/io/model_inputs.hpp"
#include "vgrasp/io/operator_script_yaml.hpp"
#include "vgrasp/io/scene_export.hpp"
#include "vgrasp/io/stereo_calibration_yaml.hpp"
#include "vgrasp/experiments/example_scene.hpp"
#include "vgrasp/experiments/paper_experiments.hpp"
#include "vgrasp/stereo/scene_render.hpp"
#include "vgrasp/stereo/stereo_calibration.hpp"

namespace fs = std::filesystem;
using namespace vgrasp;
using namespace vgrasp::stereo;

namespace {

void write_png(const fs::path& p, const cv::Mat& img) {
  if (!cv::imwrite(p.string(), img)) throw std::runtime_error(p.string() + ": cannot be written");
}

std::string dims_text(const ObjectResult& o) {
  std::string s;
  for (const Primitive& p : o.primitives) {
    if (o.primitives.size() > 1) s += p.name.substr(p.name.find('/') + 1) + ": ";
    for (const auto& [k, v] : p.dimensions_m) s += fmt::format("{} {:.2f} mm  ", k, 1e3 * v);
    if (o.primitives.size() > 1) s += "| ";
    if (o.primitives.size() > 2) break;  // tables: top and one leg are enough on one line
  }
  return s;
}

// A view of the scene from behind and above view 0's cameras, with the robot beside it.
cv::Mat scene_view(const Scene& scene, const StereoRig& rig, double robot_scale, const std::string& eye_text) {
  std::vector<TriangleMesh> meshes = scene_meshes(scene);
  Vec3 lo = Vec3::Constant(1e18), hi = Vec3::Constant(-1e18);
  const Vec3 up = scene_up_from_cameras(rig);
  double floor = 1e18;
  for (const auto& m : meshes)
    for (const Vec3& v : m.vertices_W) {
      lo = lo.cwiseMin(v);
      hi = hi.cwiseMax(v);
      floor = std::min(floor, up.dot(v));
    }
  if (meshes.empty()) {
    lo = hi = decompose(rig.left.P).p_WC + 0.3 * decompose(rig.left.P).optical_axis_W();
    floor = up.dot(lo);
  }
  const Vec3 centre = 0.5 * (lo + hi);
  const double R = std::max(0.05, 0.5 * (hi - lo).norm());
  const Vec3 fwd_raw = decompose(rig.left.P).optical_axis_W();
  const Vec3 fwd = (fwd_raw - fwd_raw.dot(up) * up).normalized();
  const Vec3 right = fwd.cross(up);
  // Floor frame: z = up, through the lowest modelled point.
  Pose X_W_floor = Pose::Identity();
  X_W_floor.linear() << right, fwd, up;
  const Vec3 foot = centre + (floor - up.dot(centre)) * up;
  X_W_floor.translation() = foot;
  const double scale = robot_scale > 0 ? robot_scale : 2.0 * R;  // robot base ≈ the scene's size
  Pose X_WR = Pose::Identity();
  X_WR.linear() = X_W_floor.linear() * Eigen::AngleAxisd(-M_PI / 2, Vec3::UnitZ()).toRotationMatrix();
  X_WR.translation() = foot + fwd * (R + 0.35 * scale) + right * 0.3 * R;
  for (auto& m : robot_meshes(X_WR, scale)) meshes.push_back(std::move(m));
  Vec3 eye = centre - fwd * 4.5 * R + up * 3.0 * R - right * 2.5 * R;
  if (!eye_text.empty()) {
    double x, y, z;
    if (std::sscanf(eye_text.c_str(), "%lf,%lf,%lf", &x, &y, &z) != 3)
      throw std::runtime_error("--view-eye: expected X,Y,Z in metres (scene frame), got '" + eye_text + "'");
    eye = Vec3(x, y, z);
  }
  const ViewCamera cam = look_at(eye, centre + fwd * 0.4 * R, up, 55.0 * M_PI / 180, 960, 720);
  return render_view(meshes, cam, std::max(0.01, 0.5 * R), X_W_floor);
}

int run(const std::string& script_path, const std::string& out_dir, const std::string& calib_override,
        double robot_scale, const std::string& eye, bool quiet) {
  OperatorScript script;
  StereoRig rig;
  const fs::path base = fs::path(script_path).parent_path();
  try {
    script = io::load_operator_script(script_path);
    const fs::path calib = calib_override.empty() ? base / script.calibration : fs::path(calib_override);
    rig = io::load_stereo_calibration(calib.string());
  } catch (const std::exception& e) {
    std::cerr << "model: " << e.what() << "\n";
    return 1;
  }
  const std::vector<ViewImages> images = io::load_view_images(script, base.string());
  const Scene scene = build_scene(script, images, rig);
  fs::create_directories(out_dir);
  const fs::path out(out_dir);
  io::save_json((out / "scene.json").string(), io::scene_to_json(scene, rig));
  io::save_gltf((out / "scene.gltf").string(), scene.name, scene_meshes(scene), io::viewer_rotation(rig));
  for (size_t k = 0; k < script.views.size(); ++k)
    for (int i = 0; i < 2; ++i) {
      if (images[k].image[i].empty()) continue;
      // Overlays in the view's own world: the local objects, before registration.
      const cv::Mat ov = draw_overlay(images[k].image[i], i, scene.local_objects[k], rig);
      write_png(out / (script.views[k].name + (i ? "_right" : "_left") + "_overlay.png"), ov);
    }
  write_png(out / "view.png", scene_view(scene, rig, robot_scale, eye));
  if (!quiet) {
    std::cout << fmt::format("scene '{}': {}/{} objects modelled, {} views\n", scene.name, scene.objects_ok(),
                             scene.objects.size(), scene.views.size());
    for (const ObjectResult& o : scene.objects)
      std::cout << fmt::format("  {:<10} {:<9} {}\n", o.name, to_string(o.type), o.ok ? dims_text(o) : "FAILED: " + o.error);
    for (const ViewResult& v : scene.views) {
      if (v.registration && v.ok)
        std::cout << fmt::format("  view '{}' registered to '{}' by {}{} from {} points: residual rms {:.3f} mm, max {:.3f} mm\n",
                                 v.name, v.registered_to, v.registration->method == RegistrationMethod::kCayley ? "Cayley" : "SVD",
                                 v.registration->fell_back ? " (Cayley singular, fell back)" : "",
                                 v.common_points.size(), 1e3 * v.registration->rms_m, 1e3 * v.registration->max_m);
      if (v.adjustment && v.ok)
        std::cout << fmt::format("  view '{}' after the joint adjustment of all views: {} points, rms {:.3f} mm, max {:.3f} mm "
                                 "from their scene positions\n",
                                 v.name, v.adjustment->points.size(), 1e3 * v.adjustment->rms_m, 1e3 * v.adjustment->max_m);
    }
    for (const SizeCheckResult& c : scene.size_checks)
      if (c.ok)
        std::cout << fmt::format("  known size {}.{}: {:.3f} mm measured, {:.3f} mm known, error {:+.3f} mm ({:+.3f} %)\n",
                                 c.known.object, c.known.dimension, 1e3 * c.measured_m, 1e3 * c.known.value_m,
                                 1e3 * c.error_m, 100 * c.relative_error);
    for (const MatingCheck& m : scene.mating)
      if (m.ok)
        std::cout << fmt::format("  mating '{}': distance {:.2f} mm, normal angle {:.2f} deg, {}\n", m.name,
                                 1e3 * m.result.distance_m, m.result.normal_angle_rad * 180 / M_PI,
                                 m.result.can_insert ? "can insert" : "cannot insert yet");
    for (const std::string& e : scene.errors) std::cout << "  error: " << e << "\n";
    std::cout << "wrote " << (out / "scene.json").string() << ", scene.gltf, overlays and view.png\n";
  }
  return scene.errors.empty() ? 0 : 2;
}

int example(const std::string& dir, const std::string& rig_name, unsigned seed) {
  ExampleOptions opt;
  if (rig_name == "paper") opt.rig = ExampleRig::kPaper;
  else if (rig_name == "opencv") opt.rig = ExampleRig::kOpenCv;
  else {
    std::cerr << "model example: --rig: expected paper or opencv, got '" << rig_name << "'\n";
    return 1;
  }
  opt.seed = seed;
  const ExampleScene ex = make_example_scene(opt);
  fs::create_directories(dir);
  const fs::path out(dir);
  io::save_stereo_calibration((out / ex.script.calibration).string(), ex.rig);
  for (size_t k = 0; k < ex.script.views.size(); ++k)
    for (int i = 0; i < 2; ++i) write_png(out / ex.script.views[k].image[i], ex.images[k].image[i]);
  io::save_operator_script((out / "scene.yaml").string(), ex.script);
  std::cout << "wrote " << (out / "scene.yaml").string() << " with its calibration and "
            << 2 * ex.script.views.size() << " images\n";
  return 0;
}

std::string stats_text(const FigureStats& s) {
  return fmt::format("{:.3f} ± {:.3f} [{:.3f}, {:.3f}]", s.mean, s.sd, s.min, s.max);
}

struct PaperArgs {
  unsigned first_seed = 1;
  int seeds = 100;
  double sigma_px = 0.5;
  int threads = 0;
};

int paper(const PaperArgs& a) {
  if (a.seeds < 1) throw std::invalid_argument("--seeds: expected at least 1, got " + std::to_string(a.seeds));
  if (!(a.sigma_px >= 0)) throw std::invalid_argument("--sigma: expected a pixel noise >= 0");
  const auto runs = reproduce_paper_seeds(a.first_seed, a.seeds, a.sigma_px, a.threads);
  std::cout << fmt::format("{} seeds ({}…{}), pixel noise σ {} px on the calibration plate; mean ± sd [min, max] over the "
                           "seeds; \"calibrated\": every experiment modelled with rigs calibrated from that seed's plate\n\n",
                           a.seeds, a.first_seed, a.first_seed + a.seeds - 1, a.sigma_px);
  std::cout << "| experiment | quantity | true P | calibrated rig | paper | calibrated beats the paper |\n"
               "|---|---|---|---|---|---|\n";
  for (const PaperRow& r : paper_table(runs)) {
    std::string exact = stats_text(r.exact) + " " + r.unit, cal = stats_text(r.calibrated) + " " + r.unit;
    if (r.go_exact >= 0) {
      exact += fmt::format(", go {}/{}", r.go_exact, a.seeds);
      cal += fmt::format(", go {}/{}", r.go_calibrated, a.seeds);
    }
    std::cout << "| " << r.experiment << " | " << r.quantity << " | " << exact << " | " << cal << " | " << r.paper << " | "
              << (r.paper_value > 0 ? (r.beats_paper() ? "yes" : "**no**") : "—") << " |\n";
  }
  size_t n_errors = 0;
  for (const auto& run : runs)
    for (const std::string& e : run.errors) {
      if (++n_errors <= 20) std::cout << "error (seed " << run.seed << "): " << e << "\n";
    }
  if (n_errors > 20) std::cout << "... " << n_errors - 20 << " more errors\n";
  return n_errors == 0 ? 0 : 2;
}

// `model calibrate`: either route into one stereo calibration file.
struct CalibrateArgs {
  std::vector<std::string> left, right;
  std::string points, output = "stereo_calibration.yaml", board = "9x6", size = "640x480";
  double square_m = 0.025;
  bool h34 = false;
};

int calibrate(const CalibrateArgs& a) {
  if (!a.points.empty()) {
    // CSV lines "L|R, x, y, z, u, v" (metres, pixels); '#' comments.
    std::ifstream f(a.points);
    if (!f) throw std::runtime_error(a.points + ": cannot be read");
    std::vector<Vec3> pw[2];
    std::vector<Vec2> uv[2];
    std::string line;
    for (int n = 1; std::getline(f, line); ++n) {
      if (line.empty() || line[0] == '#') continue;
      char cam = 0;
      double x, y, z, u, v;
      if (std::sscanf(line.c_str(), " %c , %lf , %lf , %lf , %lf , %lf", &cam, &x, &y, &z, &u, &v) != 6 ||
          (cam != 'L' && cam != 'R') || !std::isfinite(x + y + z + u + v))
        throw std::runtime_error(a.points + ":" + std::to_string(n) + ": expected 'L|R, x, y, z, u, v', got '" + line + "'");
      pw[cam == 'R'].emplace_back(x, y, z);
      uv[cam == 'R'].emplace_back(u, v);
    }
    int w = 0, h = 0;
    if (std::sscanf(a.size.c_str(), "%dx%d", &w, &h) != 2 || w <= 0 || h <= 0)
      throw std::runtime_error("--size: expected WIDTHxHEIGHT, got '" + a.size + "'");
    const LinearStereoResult r = calibrate_stereo_linear(pw[0], uv[0], pw[1], uv[1], w, h,
                                                         a.h34 ? LinearMethod::kH34 : LinearMethod::kNormalisedDlt);
    for (int i = 0; i < 2; ++i) {
      const CameraDecomposition& d = r.decomposition[i];
      std::cout << fmt::format("{}: {} points, reprojection rms {:.3f} px max {:.3f} px; fx {:.1f} fy {:.1f} skew {:.2f} "
                               "cx {:.1f} cy {:.1f} px; centre [{:.4f} {:.4f} {:.4f}] m\n",
                               i ? "right" : "left", pw[i].size(), r.report[i].rms_px, r.report[i].max_px, d.K(0, 0),
                               d.K(1, 1), d.K(0, 1), d.K(0, 2), d.K(1, 2), d.p_WC.x(), d.p_WC.y(), d.p_WC.z());
    }
    io::save_stereo_calibration(a.output, r.rig);
  } else {
    if (a.left.empty() || a.left.size() != a.right.size())
      throw std::runtime_error("--left and --right: expected the same number (≥ 3) of chessboard images, got " +
                               std::to_string(a.left.size()) + " and " + std::to_string(a.right.size()));
    vision::CalibrationOptions opt;
    if (std::sscanf(a.board.c_str(), "%dx%d", &opt.inner_cols, &opt.inner_rows) != 2)
      throw std::runtime_error("--board: expected COLSxROWS (inner corners), got '" + a.board + "'");
    opt.square_m = a.square_m;
    if (const auto problem = opt.validate(); !problem.empty()) throw std::runtime_error(problem);
    std::vector<cv::Mat> imgs[2];
    for (int i = 0; i < 2; ++i)
      for (const std::string& p : i ? a.right : a.left) {
        imgs[i].push_back(cv::imread(p, cv::IMREAD_GRAYSCALE));
        if (imgs[i].back().empty()) throw std::runtime_error(p + ": not a readable image");
      }
    const StereoChessboardResult r = calibrate_stereo_chessboard(imgs[0], imgs[1], opt);
    if (!r.ok) throw std::runtime_error(r.error);
    // Lengths come out in the unit of --square (metres; 1 when the square's size is unknown).
    std::cout << fmt::format("{} pairs used; left rms {:.3f} px, right rms {:.3f} px, stereo rms {:.3f} px; baseline "
                             "{:.4g} m ({:.3f} squares)\n",
                             r.pairs_used, r.left.rms_px, r.right.rms_px, r.rms_px, r.t_RL_m.norm(),
                             r.t_RL_m.norm() / a.square_m);
    io::save_stereo_calibration(a.output, r.rig, std::make_pair(r.R_RL, r.t_RL_m));
  }
  std::cout << "wrote " << a.output << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"vgrasp model: human-assisted stereo modelling from an operator script"};
  app.require_subcommand(1);
  std::string script, out = "model_out", calib, eye;
  double robot_scale = 0;
  bool quiet = false;
  auto* run_cmd = app.add_subcommand("run", "model the scene an operator script describes");
  run_cmd->add_option("script", script, "operator script (YAML)")->required();
  run_cmd->add_option("-o,--out", out, "output folder")->capture_default_str();
  run_cmd->add_option("--calibration", calib, "stereo calibration file (default: the script's)");
  run_cmd->add_option("--robot-scale", robot_scale, "robot size in the view (1 = 0.5 m base; default: scene-sized)");
  run_cmd->add_option("--view-eye", eye, "viewpoint X,Y,Z (metres, scene frame) of view.png");
  run_cmd->add_flag("-q,--quiet", quiet, "print nothing but errors");

  std::string dir, rig = "paper";
  unsigned seed = 1;
  auto* ex_cmd = app.add_subcommand("example", "render a stereo data set with its calibration and operator script");
  ex_cmd->add_option("dir", dir, "output folder")->required();
  ex_cmd->add_option("--rig", rig, "paper (the paper's H_L/H_R) or opencv (distorted 640x480 pair)")->capture_default_str();
  ex_cmd->add_option("--seed", seed, "noise seed")->capture_default_str();

  model_tool::InteractiveOptions iopt;
  auto* int_cmd = app.add_subcommand("interactive", "mark rectangles on a stereo pair in a window and save the script");
  int_cmd->add_option("--left", iopt.left, "left image")->required();
  int_cmd->add_option("--right", iopt.right, "right image")->required();
  int_cmd->add_option("--calibration", iopt.calibration, "stereo calibration file")->required();
  int_cmd->add_option("--save", iopt.script_out, "operator script to write")->required();
  int_cmd->add_option("--script", iopt.script_in, "operator script to continue from");
  PaperArgs pa;
  auto* paper_cmd = app.add_subcommand("paper", "reproduce the paper's experiments on rendered data, with the true and "
                                                "with calibrated camera matrices (Markdown table)");
  paper_cmd->add_option("--seed", pa.first_seed, "first noise seed")->capture_default_str();
  paper_cmd->add_option("--seeds", pa.seeds, "number of seeds (one calibration and one noise draw each)")->capture_default_str();
  paper_cmd->add_option("--sigma", pa.sigma_px, "pixel noise on the calibration plate and the §4.1 points")->capture_default_str();
  paper_cmd->add_option("--threads", pa.threads, "worker threads (0: one per core)")->capture_default_str();
  CalibrateArgs ca;
  auto* cal_cmd = app.add_subcommand("calibrate", "stereo calibration: chessboard pairs (OpenCV) or 3-D/2-D points (DLT)");
  cal_cmd->add_option("--left", ca.left, "left chessboard images");
  cal_cmd->add_option("--right", ca.right, "right chessboard images (same poses, same order)");
  cal_cmd->add_option("--board", ca.board, "inner corners COLSxROWS")->capture_default_str();
  cal_cmd->add_option("--square", ca.square_m, "square side, metres")->capture_default_str();
  cal_cmd->add_option("--points", ca.points, "CSV of 'L|R, x, y, z, u, v' (metres, pixels) instead of chessboards");
  cal_cmd->add_option("--size", ca.size, "image size for --points, WIDTHxHEIGHT")->capture_default_str();
  cal_cmd->add_flag("--h34", ca.h34, "the paper's 11-parameter fit (h34 = 1) instead of normalised DLT");
  cal_cmd->add_option("-o,--output", ca.output, "stereo calibration YAML")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  try {
    if (*run_cmd) return run(script, out, calib, robot_scale, eye, quiet);
    if (*ex_cmd) return example(dir, rig, seed);
    if (*int_cmd) return model_tool::run_interactive(iopt);
    if (*cal_cmd) return calibrate(ca);
    if (*paper_cmd) return paper(pa);
  } catch (const std::exception& e) {
    std::cerr << "model: " << e.what() << "\n";
    return 1;
  }
  return 1;
}
