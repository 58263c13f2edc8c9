#include "vgrasp/stereo/synthetic_render.hpp"

#include <algorithm>
#include <cmath>
#include <random>
#include <sstream>
#include <stdexcept>

#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>

#include "vgrasp/stereo/edge_features.hpp"

namespace vgrasp::stereo {
namespace {

// Blends value with coverage alpha (CV_32F, same size as roi).
void blend(cv::Mat& image, const cv::Rect& roi, const cv::Mat& alpha, double value) {
  for (int y = 0; y < roi.height; ++y)
    for (int x = 0; x < roi.width; ++x) {
      const float a = alpha.at<float>(y, x);
      if (a <= 0) continue;
      uint8_t& p = image.at<uint8_t>(roi.y + y, roi.x + x);
      p = cv::saturate_cast<uint8_t>(p * (1 - a) + value * a);
    }
}

cv::Rect bbox(const std::vector<Vec2>& pts, const cv::Mat& image) {
  double x0 = 1e18, y0 = 1e18, x1 = -1e18, y1 = -1e18;
  for (const Vec2& p : pts) {
    x0 = std::min(x0, p.x()), y0 = std::min(y0, p.y());
    x1 = std::max(x1, p.x()), y1 = std::max(y1, p.y());
  }
  const cv::Rect r(static_cast<int>(std::floor(x0)) - 1, static_cast<int>(std::floor(y0)) - 1,
                   static_cast<int>(std::ceil(x1 - x0)) + 3, static_cast<int>(std::ceil(y1 - y0)) + 3);
  return r & cv::Rect(0, 0, image.cols, image.rows);
}

void check_image(const cv::Mat& image, const char* who) {
  if (image.type() != CV_8UC1 || image.empty()) {
    std::ostringstream os;
    os << who << ": expected a non-empty CV_8UC1 image, got type " << image.type();
    throw std::invalid_argument(os.str());
  }
}

}  // namespace

void fill_polygon_aa(cv::Mat& image, const std::vector<Vec2>& polygon_px, double value,
                     int supersample) {
  check_image(image, "fill_polygon_aa");
  if (polygon_px.size() < 3) return;
  const cv::Rect roi = bbox(polygon_px, image);
  if (roi.empty()) return;
  const int S = std::max(1, supersample);
  cv::Mat hi(roi.height * S, roi.width * S, CV_8U, cv::Scalar(0));
  constexpr int kShift = 8;
  std::vector<cv::Point> pts;
  for (const Vec2& p : polygon_px) {
    // Low-res pixel x covers [x − 0.5, x + 0.5); hi-res pixel k is centred at (k + 0.5)/S − 0.5 + roi.x.
    const double hx = (p.x() - roi.x + 0.5) * S - 0.5, hy = (p.y() - roi.y + 0.5) * S - 0.5;
    pts.emplace_back(static_cast<int>(std::lround(hx * (1 << kShift))),
                     static_cast<int>(std::lround(hy * (1 << kShift))));
  }
  cv::fillPoly(hi, std::vector<std::vector<cv::Point>>{pts}, cv::Scalar(255), cv::LINE_8, kShift);
  cv::Mat lo;
  cv::resize(hi, lo, roi.size(), 0, 0, cv::INTER_AREA);
  lo.convertTo(lo, CV_32F, 1.0 / 255);
  blend(image, roi, lo, value);
}

void fill_ellipse_aa(cv::Mat& image, const Mat3& Q_px, double value, int supersample) {
  check_image(image, "fill_ellipse_aa");
  const auto E = ellipse_from_conic(Q_px);
  if (!E) return;
  const std::vector<Vec2> box{E->centre + Vec2(-E->a, -E->a), E->centre + Vec2(E->a, E->a)};
  const cv::Rect roi = bbox(box, image);
  if (roi.empty()) return;
  const int S = std::max(1, supersample);
  cv::Mat alpha(roi.size(), CV_32F, cv::Scalar(0));
  for (int y = 0; y < roi.height; ++y)
    for (int x = 0; x < roi.width; ++x) {
      int in = 0;
      for (int j = 0; j < S; ++j)
        for (int i = 0; i < S; ++i) {
          const Eigen::Vector3d p(roi.x + x - 0.5 + (i + 0.5) / S, roi.y + y - 0.5 + (j + 0.5) / S, 1);
          in += p.dot(E->Q * p) < 0;
        }
      alpha.at<float>(y, x) = static_cast<float>(in) / (S * S);
    }
  blend(image, roi, alpha, value);
}

void blur_and_noise(cv::Mat& image, double blur_sigma_px, double noise_sigma, unsigned seed) {
  check_image(image, "blur_and_noise");
  cv::Mat f;
  image.convertTo(f, CV_32F);
  if (blur_sigma_px > 0) cv::GaussianBlur(f, f, cv::Size(0, 0), blur_sigma_px);
  if (noise_sigma > 0) {
    std::mt19937 rng(seed);
    std::normal_distribution<float> g(0.f, static_cast<float>(noise_sigma));
    for (int y = 0; y < f.rows; ++y)
      for (int x = 0; x < f.cols; ++x) f.at<float>(y, x) += g(rng);
  }
  f.convertTo(image, CV_8U);
}

Mat3 sphere_image_conic(const Mat34& P, const Vec3& centre_W, double radius_m) {
  const CameraDecomposition d = decompose(P);
  const Vec3 c = d.R_CW * (centre_W - d.p_WC);
  if (!(c.norm() > radius_m)) {
    std::ostringstream os;
    os << "sphere_image_conic: camera inside the sphere (distance " << c.norm() << " m, radius "
       << radius_m << " m)";
    throw std::invalid_argument(os.str());
  }
  const Mat3 Qn = -(c * c.transpose() - (c.squaredNorm() - radius_m * radius_m) * Mat3::Identity());
  const Mat3 Ki = d.K.inverse();
  return Ki.transpose() * Qn * Ki;
}

std::array<Vec3, 8> box_corners(const BoxSpec& box) {
  std::array<Vec3, 8> c;
  for (int i = 0; i < 8; ++i) {
    const Vec3 o(((i & 1) ? 0.5 : -0.5) * box.size_m.x(), ((i & 2) ? 0.5 : -0.5) * box.size_m.y(),
                 ((i & 4) ? 0.5 : -0.5) * box.size_m.z());
    c[i] = box.X_WO * o;
  }
  return c;
}

void render_box(cv::Mat& image, const Mat34& P, const BoxSpec& box,
                const std::array<double, 6>& face_values, int supersample) {
  check_image(image, "render_box");
  const auto c = box_corners(box);
  const CameraDecomposition d = decompose(P);
  // Faces as corner cycles: −x, +x, −y, +y, −z, +z.
  static const int faces[6][4] = {{0, 2, 6, 4}, {1, 3, 7, 5}, {0, 1, 5, 4},
                                  {2, 3, 7, 6}, {0, 1, 3, 2}, {4, 5, 7, 6}};
  std::vector<Vec2> all;
  for (const Vec3& p : c) all.push_back(project(P, p));
  const cv::Rect roi = bbox(all, image);
  if (roi.empty()) return;
  // All front faces into one supersampled canvas, then area-averaged: shared
  // edges between faces get exact coverage (no background seams).
  const int S = std::max(1, supersample);
  constexpr int kShift = 8;
  cv::Mat hv(roi.height * S, roi.width * S, CV_32F, cv::Scalar(0)),
      hm(roi.height * S, roi.width * S, CV_32F, cv::Scalar(0));
  const Vec3 centre = box.X_WO.translation();
  for (int f = 0; f < 6; ++f) {
    Vec3 fc = Vec3::Zero();
    for (int k = 0; k < 4; ++k) fc += c[faces[f][k]] / 4;
    if ((fc - centre).dot(d.p_WC - fc) <= 0) continue;  // back face
    std::vector<cv::Point> pts;
    for (int k = 0; k < 4; ++k) {
      const Vec2 p = all[faces[f][k]];
      const double hx = (p.x() - roi.x + 0.5) * S - 0.5, hy = (p.y() - roi.y + 0.5) * S - 0.5;
      pts.emplace_back(static_cast<int>(std::lround(hx * (1 << kShift))),
                       static_cast<int>(std::lround(hy * (1 << kShift))));
    }
    const std::vector<std::vector<cv::Point>> poly{pts};
    cv::fillPoly(hv, poly, cv::Scalar(face_values[f]), cv::LINE_8, kShift);
    cv::fillPoly(hm, poly, cv::Scalar(1.0), cv::LINE_8, kShift);
  }
  cv::Mat lv, lm;
  cv::resize(hv, lv, roi.size(), 0, 0, cv::INTER_AREA);
  cv::resize(hm, lm, roi.size(), 0, 0, cv::INTER_AREA);
  for (int y = 0; y < roi.height; ++y)
    for (int x = 0; x < roi.width; ++x) {
      const float a = lm.at<float>(y, x);
      if (a <= 0) continue;
      uint8_t& p = image.at<uint8_t>(roi.y + y, roi.x + x);
      p = cv::saturate_cast<uint8_t>(p * (1 - a) + lv.at<float>(y, x));
    }
}

Mat3 circle_image_conic(const Mat34& P, const Vec3& centre_W, const Vec3& normal_W, double radius_m) {
  const Vec3 n = normal_W.normalized();
  const Vec3 e1 = n.unitOrthogonal(), e2 = n.cross(e1);
  // Plane coordinates (x, y, 1) → pixels: H = P·[e1 e2 c; 0 0 1].
  Eigen::Matrix<double, 4, 3> B;
  B << e1, e2, centre_W, 0, 0, 1;
  const Mat3 H = P * B;
  const Mat3 C0 = Eigen::Vector3d(1, 1, -radius_m * radius_m).asDiagonal();
  const Mat3 Hi = H.inverse();
  Mat3 Q = Hi.transpose() * C0 * Hi;
  // Sign: negative at the projected centre.
  const Eigen::Vector3d x = H.col(2);
  if (x.dot(Q * x) > 0) Q = -Q;
  return Q;
}

}  // namespace vgrasp::stereo
