// calibrate: Zhang calibration from chessboard images (thesis §4.6) through OpenCV,
// written as OpenCV FileStorage YAML that vision_server --calib reads.
//   calibrate --board 9x6 --square 0.025 -o camera.yaml images/*.png
//   calibrate --board 9x6 --square 0.025 --dir images/ --drop-outliers -o camera.yaml
#include <algorithm>
#include <filesystem>
#include <iomanip>
#include <iostream>

#include <CLI/CLI.hpp>
#include <opencv2/imgcodecs.hpp>

#include "vgrasp/io/calibration_yaml.hpp"
#include "vgrasp/vision/calibration.hpp"

using namespace vgrasp;

namespace {

void progress(std::size_t done, std::size_t total, const std::string& what) {
  const int width = 30;
  const int filled = total ? static_cast<int>(width * done / total) : width;
  std::cerr << "\r[" << std::string(filled, '#') << std::string(width - filled, '.') << "] " << done << "/" << total
            << " " << what.substr(0, 40) << std::string(40 - std::min<std::size_t>(40, what.size()), ' ') << std::flush;
  if (done == total) std::cerr << "\n";
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"vgrasp calibrate: camera intrinsics and Brown distortion from chessboard images"};
  std::vector<std::string> files;
  std::string dir, board = "9x6", output = "camera.yaml", frame_id = "camera";
  vision::CalibrationOptions opt;
  app.add_option("images", files, "chessboard images");
  app.add_option("--dir", dir, "use every .png/.jpg/.jpeg/.bmp/.tif in this folder (sorted)");
  app.add_option("--board", board, "inner corners COLSxROWS")->capture_default_str();
  app.add_option("--square", opt.square_m, "square side, metres")->capture_default_str();
  app.add_flag("--k3", opt.use_k3, "also estimate k3");
  app.add_flag("--drop-outliers", opt.drop_outliers, "drop images whose RMS is far above the rest and recalibrate");
  app.add_option("--frame-id", frame_id, "camera frame id written to the file")->capture_default_str();
  app.add_option("-o,--output", output, "output YAML")->capture_default_str();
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
    progress(files.size(), files.size(), "detecting boards and calibrating");
    const auto r = vision::calibrate_chessboard(images, opt);
    for (std::size_t i = 0; i < files.size(); ++i) {
      const auto& info = r.images[i];
      std::cout << std::left << std::setw(40) << files[i] << std::right;
      if (images[i].empty()) {
        std::cout << "  unreadable image, skipped\n";
      } else if (!info.found) {
        std::cout << "  skipped: " << info.skip_reason << "\n";
      } else {
        std::cout << "  found  rms " << std::fixed << std::setprecision(3) << info.rms_px << " px  sub-pixel window "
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
    io::save_camera_calibration(output, cam, r.rms_px);
    std::cout << "wrote " << output << "\n";
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "calibrate: error: " << e.what() << "\n";
    return 2;
  }
}
