#include "vgrasp/vision_server/synthetic_scene.hpp"

#include <cmath>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

namespace vgrasp::vision_server {

Pose synthetic_trajectory_X_CO(double t) {
  const Vec3 p(0.15 * std::sin(0.31 * t), 0.08 * std::sin(0.23 * t + 0.5), 1.0 + 0.3 * std::sin(0.17 * t));
  // Facing the camera (O's z towards the camera: rotate 180° about x), with slow tilts.
  const Eigen::AngleAxisd face(M_PI, Vec3::UnitX());
  const Eigen::AngleAxisd yaw(0.35 * std::sin(0.21 * t), Vec3::UnitY());
  const Eigen::AngleAxisd pitch(0.25 * std::sin(0.19 * t + 1.0), Vec3::UnitX());
  const Eigen::AngleAxisd roll(0.3 * std::sin(0.13 * t), Vec3::UnitZ());
  Pose X = Pose::Identity();
  X.linear() = (yaw * pitch * face * roll).toRotationMatrix();
  X.translation() = p;
  return X;
}

namespace {

// Projects the square [-h, h]² in O's plane z = z_O, edges subdivided so that
// distortion bends them, as fixed-point (shift 4) polygon vertices.
std::vector<cv::Point> project_square(double h, double z_O, const Pose& X_CO, const vision::CameraIntrinsics& cam) {
  constexpr int kPerEdge = 24;
  const Vec3 corners[4] = {{-h, h, z_O}, {h, h, z_O}, {h, -h, z_O}, {-h, -h, z_O}};
  std::vector<cv::Point3d> pts;
  for (int e = 0; e < 4; ++e) {
    for (int k = 0; k < kPerEdge; ++k) {
      const Vec3 P = corners[e] + (corners[(e + 1) % 4] - corners[e]) * (static_cast<double>(k) / kPerEdge);
      const Vec3 Pc = X_CO * P;
      pts.emplace_back(Pc.x(), Pc.y(), Pc.z());
    }
  }
  std::vector<cv::Point2d> img;
  cv::projectPoints(pts, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), cv::Mat(cam.K_cv()), cam.distortion_cv(), img);
  std::vector<cv::Point> out;
  out.reserve(img.size());
  for (const auto& p : img) out.emplace_back(cvRound(p.x * 16.0), cvRound(p.y * 16.0));
  return out;
}

}  // namespace

void render_synthetic(const SyntheticScene& scene, const vision::CameraIntrinsics& camera, const Pose& X_CO,
                      std::mt19937& rng, cv::Mat& out) {
  out.create(camera.height, camera.width, CV_8UC3);
  // Background: a vertical grey gradient (wall) over a darker floor.
  for (int v = 0; v < out.rows; ++v) {
    const int g = v < out.rows * 2 / 3 ? 150 + v / 8 : 90;
    out.row(v).setTo(cv::Scalar(g, g, g - 10));
  }
  const bool in_front = (X_CO * Vec3::Zero()).z() > 0.05;
  if (in_front) {
    // Shift 4: vertices in 1/16 px; OpenCV's fixed-point grid puts pixel centres at integers.
    const auto face = project_square(scene.face_side_m / 2, -0.001, X_CO, camera);
    const auto marker = project_square(scene.marker_side_m / 2, 0.0, X_CO, camera);
    cv::fillPoly(out, std::vector<std::vector<cv::Point>>{face}, cv::Scalar(235, 235, 235), cv::LINE_AA, 4);
    cv::fillPoly(out, std::vector<std::vector<cv::Point>>{marker}, cv::Scalar(30, 30, 200), cv::LINE_AA, 4);
  }
  if (scene.noise_sigma > 0) {
    cv::Mat noise(out.size(), CV_16SC3);
    cv::theRNG().state = rng();
    cv::randn(noise, 0, scene.noise_sigma);
    cv::Mat tmp;
    out.convertTo(tmp, CV_16SC3);
    tmp += noise;
    tmp.convertTo(out, CV_8UC3);
  }
}

}  // namespace vgrasp::vision_server
