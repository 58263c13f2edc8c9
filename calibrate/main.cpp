// calibrate: Zhang calibration from chessboard images (thesis §4.6) through OpenCV,
// written as OpenCV FileStorage YAML that vision_server --calib reads.
//   calibrate --board 9x6 --square 0.025 -o camera.yaml images/*.png
//   calibrate --board 9x6 --square 0.025 --dir images/ --drop-outliers -o camera.yaml
//   calibrate --maps maps/ ...   per-image reprojection maps (which image, which corner is off)
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <sstream>

#include <CLI/CLI.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "vgrasp/io/calibration_yaml.hpp"
#include "vgrasp/vision/calibration.hpp"

using namespace vgrasp;

namespace {

// A bar redrawn in place on a terminal; nothing when stderr is a file or a pipe (the
// per-image lines on stdout say the same). The name is printed whole, the line cleared.
void progress(std::size_t done, std::size_t total, const std::string& what) {
  static const bool tty = ::isatty(STDERR_FILENO) != 0;
  if (!tty) return;
  const int width = 30;
  const int filled = total ? static_cast<int>(width * done / total) : width;
  std::cerr << "\r\033[K[" << std::string(filled, '#') << std::string(width - filled, '.') << "] " << done << "/"
            << total << " " << what << std::flush;
  if (done == total) std::cerr << "\r\033[K" << std::flush;
}

double largest_residual(const vision::CalibrationImageInfo& info) {
  double m = 0;
  for (const cv::Point2f& d : info.residuals_px) m = std::max(m, static_cast<double>(std::hypot(d.x, d.y)));
  return m;
}

// The image dimmed, each detected corner a dot and its residual (reprojected − detected) an
// arrow drawn `scale` times longer, coloured green → red by length up to `worst_px`.
cv::Mat residual_map(const cv::Mat& image, const vision::CalibrationImageInfo& info, double scale, double worst_px,
                     const std::string& title) {
  cv::Mat out;
  if (image.channels() == 1) cv::cvtColor(image, out, cv::COLOR_GRAY2BGR);
  else out = image.clone();
  out = out * 0.5;
  for (std::size_t i = 0; i < info.corners.size() && i < info.residuals_px.size(); ++i) {
    const cv::Point2f p = info.corners[i], d = info.residuals_px[i];
    const double t = std::min(1.0, std::hypot(d.x, d.y) / worst_px);
    const cv::Scalar colour(0, 255 * (1 - t), 255 * t);
    cv::circle(out, p, 2, colour, cv::FILLED, cv::LINE_AA);
    cv::arrowedLine(out, p, p + static_cast<float>(scale) * d, colour, 1, cv::LINE_AA, 0, 0.2);
  }
  cv::putText(out, title, {8, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {255, 255, 255}, 1, cv::LINE_AA);
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"vgrasp calibrate: camera intrinsics and Brown distortion from chessboard images"};
  std::vector<std::string> files;
  std::string dir, board = "9x6", output = "camera.yaml", frame_id = "camera", maps;
  double map_scale = 50;
  vision::CalibrationOptions opt;
  app.add_option("images", files, "chessboard images");
  app.add_option("--dir", dir, "use every .png/.jpg/.jpeg/.bmp/.tif in this folder (sorted)");
  app.add_option("--board", board, "inner corners COLSxROWS")->capture_default_str();
  app.add_option("--square", opt.square_m, "square side, metres")->capture_default_str();
  app.add_flag("--k3", opt.use_k3, "also estimate k3");
  app.add_flag("--drop-outliers", opt.drop_outliers, "drop images whose RMS is far above the rest and recalibrate");
  app.add_option("--frame-id", frame_id, "camera frame id written to the file")->capture_default_str();
  app.add_option("-o,--output", output, "output YAML")->capture_default_str();
  app.add_option("--maps", maps, "write each image's reprojection map (<name>.residuals.png) and all.residuals.png here");
  app.add_option("--map-scale", map_scale, "residual arrows drawn this many times longer")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  try {
    if (std::sscanf(board.c_str(), "%dx%d", &opt.inner_cols, &opt.inner_rows) != 2)
      throw std::runtime_error("--board: expected COLSxROWS (inner corners), got '" + board + "'");
    if (const auto problem = opt.validate(); !problem.empty()) throw std::runtime_error(problem);
    if (!dir.empty()) {
      if (!std::filesystem::is_directory(dir)) throw std::runtime_error("--dir " + dir + ": not a folder");
      for (const auto& e : std::filesystem::directory_iterator(dir)) {
        std::string ext = e.path().extension().string();
        std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
        if (ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".bmp" || ext == ".tif" || ext == ".tiff")
          files.push_back(e.path().string());
      }
      std::sort(files.begin(), files.end());
    }
    if (files.empty()) throw std::runtime_error("no images given (list them or use --dir)");
    std::vector<cv::Mat> images;
    for (std::size_t i = 0; i < files.size(); ++i) {
      progress(i, files.size(), files[i]);
      images.push_back(cv::imread(files[i], cv::IMREAD_COLOR));  // empty when unreadable: reported below
    }
    progress(files.size(), files.size(), "");
    const auto r = vision::calibrate_chessboard(images, opt);
    for (std::size_t i = 0; i < files.size(); ++i) {
      const auto& info = r.images[i];
      std::cout << files[i];
      if (images[i].empty()) {
        std::cout << "  unreadable image, skipped\n";
      } else if (!info.found) {
        std::cout << "  skipped: " << info.skip_reason << "\n";
      } else {
        std::cout << "  found  rms " << std::fixed << std::setprecision(3) << info.rms_px << " px  worst corner "
                  << largest_residual(info) << " px  sub-pixel window "
                  << 2 * info.subpix_half_window + 1 << " px (corner spacing " << std::setprecision(1)
                  << info.min_corner_distance_px << " px)";
        if (info.outlier) std::cout << (info.used ? "  OUTLIER (kept; --drop-outliers drops it)" : "  OUTLIER, dropped");
        else if (!info.used) std::cout << "  not used: " << info.skip_reason;
        std::cout << "\n";
      }
    }
    if (!r.ok) throw std::runtime_error(r.error);
    auto cam = r.camera;
    cam.frame_id = frame_id;
    std::cout << std::fixed << std::setprecision(3) << "calibration from " << r.images_used << " images: rms "
              << r.rms_px << " px  fx " << cam.fx << " fy " << cam.fy << " cx " << cam.cx << " cy " << cam.cy
              << "  distortion";
    for (double d : cam.distortion) std::cout << " " << std::setprecision(5) << d;
    std::cout << (r.recalibrated ? "  (recalibrated without outliers)" : "") << "\n";
    if (!maps.empty()) {
      std::filesystem::create_directories(maps);
      double worst = 0;
      for (const auto& info : r.images) worst = std::max(worst, largest_residual(info));
      cv::Mat all;
      for (std::size_t i = 0; i < files.size(); ++i) {
        const auto& info = r.images[i];
        if (images[i].empty() || info.residuals_px.empty()) continue;
        std::ostringstream title;
        title << std::filesystem::path(files[i]).filename().string() << "  rms " << std::fixed << std::setprecision(3)
              << info.rms_px << " px, worst " << largest_residual(info) << " px, arrows x" << std::defaultfloat << map_scale
              << (info.used ? "" : "  (not used)");
        const std::string path = (std::filesystem::path(maps) / std::filesystem::path(files[i]).stem()).string() +
                                 ".residuals.png";
        if (!cv::imwrite(path, residual_map(images[i], info, map_scale, worst, title.str())))
          throw std::runtime_error("--maps: cannot write " + path);
        if (info.used) {  // every used image's residuals over one frame: a pattern means the model misfits
          if (all.empty()) all = cv::Mat(images[i].size(), CV_8UC3, cv::Scalar(40, 40, 40));
          const cv::Mat black(images[i].size(), images[i].type(), cv::Scalar::all(0));
          cv::Mat layer = residual_map(black, info, map_scale, worst, "");
          cv::max(all, layer, all);
        }
      }
      if (!all.empty()) {
        cv::putText(all, "all used images, arrows x" + std::to_string(static_cast<int>(map_scale)), {8, 20},
                    cv::FONT_HERSHEY_SIMPLEX, 0.5, {255, 255, 255}, 1, cv::LINE_AA);
        cv::imwrite((std::filesystem::path(maps) / "all.residuals.png").string(), all);
      }
      std::cout << "reprojection maps in " << maps << "\n";
    }
    io::save_camera_calibration(output, cam, r.rms_px);
    std::cout << "wrote " << output << "\n";
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "calibrate: error: " << e.what() << "\n";
    return 2;
  }
}
