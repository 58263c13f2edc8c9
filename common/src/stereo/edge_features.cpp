#include "vgrasp/stereo/edge_features.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>

namespace vgrasp::stereo {
namespace {

struct Candidate {
  Vec2 p;       // full-image sub-pixel position
  int ox, oy;   // originating pixel, relative to the clipped rectangle
};

float bilinear(const cv::Mat& m, double x, double y) {
  x = std::clamp(x, 0.0, m.cols - 1.0);
  y = std::clamp(y, 0.0, m.rows - 1.0);
  const int x0 = std::min(static_cast<int>(x), m.cols - 2 < 0 ? 0 : m.cols - 2);
  const int y0 = std::min(static_cast<int>(y), m.rows - 2 < 0 ? 0 : m.rows - 2);
  const int x1 = std::min(x0 + 1, m.cols - 1), y1 = std::min(y0 + 1, m.rows - 1);
  const double fx = x - x0, fy = y - y0;
  return static_cast<float>((1 - fy) * ((1 - fx) * m.at<float>(y0, x0) + fx * m.at<float>(y0, x1)) +
                            fy * ((1 - fx) * m.at<float>(y1, x0) + fx * m.at<float>(y1, x1)));
}

cv::Mat kirsch_magnitude(const cv::Mat& f) {
  // The 8 compass kernels: 5 on three consecutive ring cells, −3 elsewhere.
  static const int ring[8][2] = {{0, 0}, {0, 1}, {0, 2}, {1, 2}, {2, 2}, {2, 1}, {2, 0}, {1, 0}};
  cv::Mat best(f.size(), CV_32F, cv::Scalar(0));
  for (int k = 0; k < 8; ++k) {
    cv::Mat ker(3, 3, CV_32F, cv::Scalar(0));
    for (int j = 0; j < 8; ++j) {
      const bool five = (j - k + 8) % 8 < 3;
      ker.at<float>(ring[j][0], ring[j][1]) = five ? 5.f : -3.f;
    }
    cv::Mat r;
    cv::filter2D(f, r, CV_32F, ker, cv::Point(-1, -1), 0, cv::BORDER_REPLICATE);
    best = cv::max(best, r);
  }
  return best / 15.0;
}

Mat3 conic_from_coeffs(const Eigen::Matrix<double, 6, 1>& a) {
  Mat3 Q;
  Q << a(0), a(1) / 2, a(3) / 2, a(1) / 2, a(2), a(4) / 2, a(3) / 2, a(4) / 2, a(5);
  return Q;
}

}  // namespace

const char* to_string(FeatureStatus s) {
  switch (s) {
    case FeatureStatus::kOk: return "ok";
    case FeatureStatus::kRectOutsideImage: return "rectangle outside the image";
    case FeatureStatus::kNoEdgeFound: return "no edge found";
    case FeatureStatus::kTooFewPoints: return "too few edge points";
    case FeatureStatus::kFitFailed: return "fit failed";
    case FeatureStatus::kLinesParallel: return "lines parallel";
  }
  return "?";
}

EdgePoints detect_edges(const cv::Mat& gray, const cv::Rect& rect, const EdgeOptions& options) {
  if (gray.empty() || gray.type() != CV_8UC1) {
    std::ostringstream os;
    os << "detect_edges: expected a non-empty CV_8UC1 image, got type " << gray.type() << " size "
       << gray.cols << "x" << gray.rows;
    throw std::invalid_argument(os.str());
  }
  EdgePoints out;
  const cv::Rect r = rect & cv::Rect(0, 0, gray.cols, gray.rows);
  if (r.width < 2 || r.height < 2) {
    out.status = FeatureStatus::kRectOutsideImage;
    return out;
  }
  const int B = 2;
  const cv::Rect e = cv::Rect(r.x - B, r.y - B, r.width + 2 * B, r.height + 2 * B) &
                     cv::Rect(0, 0, gray.cols, gray.rows);
  cv::Mat f;
  gray(e).convertTo(f, CV_32F);
  const int dx = r.x - e.x, dy = r.y - e.y;  // rect origin inside f
  const double thr = options.threshold;
  std::vector<Candidate> cand;
  auto inside = [&](const Vec2& p) {
    return p.x() >= r.x - 0.5 && p.x() <= r.x + r.width - 0.5 && p.y() >= r.y - 0.5 &&
           p.y() <= r.y + r.height - 0.5;
  };

  if (options.op == EdgeOperator::kLaplacian || options.op == EdgeOperator::kThreshold) {
    cv::Mat L;
    if (options.op == EdgeOperator::kLaplacian) {
      // Laplacian of Gaussian (sigma 1 px): the bare 3×3 Laplacian is too
      // noise-sensitive to give a usable zero-crossing chain. Scaled by
      // σ²·√(2π)·e^{1/2} so that the two sides of a step of height h differ by ≈ 2h.
      const cv::Mat k = (cv::Mat_<float>(3, 3) << 0, 1, 0, 1, -4, 1, 0, 1, 0);
      cv::Mat g;
      cv::GaussianBlur(f, g, cv::Size(0, 0), 1.0, 1.0, cv::BORDER_REPLICATE);
      cv::filter2D(g, L, CV_32F, k, cv::Point(-1, -1), 0, cv::BORDER_REPLICATE);
      L *= std::sqrt(2 * M_PI) * std::exp(0.5);
    }
    for (int y = 0; y < r.height; ++y) {
      for (int x = 0; x < r.width; ++x) {
        const int fx = x + dx, fy = y + dy;
        for (int dir = 0; dir < 2; ++dir) {
          const int qx = fx + (dir == 0), qy = fy + (dir == 1);
          if (qx >= f.cols || qy >= f.rows) continue;
          double t;
          if (options.op == EdgeOperator::kLaplacian) {
            const double a = L.at<float>(fy, fx), b = L.at<float>(qy, qx);
            if (!(a * b < 0) || std::abs(a - b) / 2 < thr) continue;
            t = a / (a - b);
          } else {
            const bool a = f.at<float>(fy, fx) >= thr, b = f.at<float>(qy, qx) >= thr;
            if (a == b) continue;
            t = 0.5;
          }
          const Vec2 p(e.x + fx + t * (qx - fx), e.y + fy + t * (qy - fy));
          if (inside(p)) cand.push_back({p, x, y});
        }
      }
    }
  } else {
    cv::Mat gx, gy, mag, detect;
    cv::Sobel(f, gx, CV_32F, 1, 0, 3, 1, 0, cv::BORDER_REPLICATE);
    cv::Sobel(f, gy, CV_32F, 0, 1, 3, 1, 0, cv::BORDER_REPLICATE);
    double off = 0.0;  // Roberts responses sit between pixels
    if (options.op == EdgeOperator::kSobel) {
      cv::magnitude(gx, gy, mag);
      mag /= 4.0;
    } else if (options.op == EdgeOperator::kRoberts) {
      const cv::Mat k1 = (cv::Mat_<float>(2, 2) << -1, 0, 0, 1);
      const cv::Mat k2 = (cv::Mat_<float>(2, 2) << 0, -1, 1, 0);
      cv::Mat r1, r2;
      cv::filter2D(f, r1, CV_32F, k1, cv::Point(0, 0), 0, cv::BORDER_REPLICATE);
      cv::filter2D(f, r2, CV_32F, k2, cv::Point(0, 0), 0, cv::BORDER_REPLICATE);
      cv::magnitude(r1, r2, mag);
      mag /= std::sqrt(2.0);
      off = 0.5;
      // Direction at the between-pixel site: average the four Sobel responses.
      cv::Mat k = (cv::Mat_<float>(2, 2) << 0.25, 0.25, 0.25, 0.25);
      cv::filter2D(gx, gx, CV_32F, k, cv::Point(0, 0), 0, cv::BORDER_REPLICATE);
      cv::filter2D(gy, gy, CV_32F, k, cv::Point(0, 0), 0, cv::BORDER_REPLICATE);
    } else {
      // Kirsch decides which pixels are edges; its kernels are not centred
      // (≈ 0.2–0.3 px bias along the winning direction), so the sub-pixel
      // position comes from the symmetric Sobel profile instead.
      detect = kirsch_magnitude(f);
      cv::magnitude(gx, gy, mag);
      mag /= 4.0;
    }
    if (detect.empty()) detect = mag;
    for (int y = 0; y < r.height; ++y) {
      for (int x = 0; x < r.width; ++x) {
        const int fx = x + dx, fy = y + dy;
        if (detect.at<float>(fy, fx) < thr) continue;
        const double m0 = mag.at<float>(fy, fx);
        Vec2 d(gx.at<float>(fy, fx), gy.at<float>(fy, fx));
        if (!(d.norm() > 1e-9)) continue;
        d.normalize();
        const double mm = bilinear(mag, fx - d.x(), fy - d.y());
        const double mp = bilinear(mag, fx + d.x(), fy + d.y());
        if (m0 < mm || m0 < mp) continue;
        const double den = mm - 2 * m0 + mp;
        const double delta = den < 0 ? std::clamp(0.5 * (mm - mp) / den, -0.5, 0.5) : 0.0;
        const Vec2 p = Vec2(e.x + fx + off, e.y + fy + off) + delta * d;
        if (inside(p)) cand.push_back({p, x, y});
      }
    }
  }
  out.detected = static_cast<int>(cand.size());
  if (cand.empty()) {
    out.status = FeatureStatus::kNoEdgeFound;
    return out;
  }
  if (options.keep_dominant_chain) {
    cv::Mat mask(r.height, r.width, CV_8U, cv::Scalar(0)), labels, stats, centroids;
    for (const Candidate& c : cand) mask.at<uint8_t>(c.oy, c.ox) = 255;
    const int n = cv::connectedComponentsWithStats(mask, labels, stats, centroids, 8, CV_32S);
    int best = 1, best_area = -1;
    for (int l = 1; l < n; ++l) {
      const int a = stats.at<int>(l, cv::CC_STAT_AREA);
      if (a > best_area) best_area = a, best = l;
    }
    for (const Candidate& c : cand)
      if (labels.at<int>(c.oy, c.ox) == best) out.points_px.push_back(c.p);
  } else {
    for (const Candidate& c : cand) out.points_px.push_back(c.p);
  }
  out.status = FeatureStatus::kOk;
  return out;
}

std::optional<Line2> fit_line(const std::vector<Vec2>& points) {
  if (points.size() < 2) return std::nullopt;
  Vec2 m = Vec2::Zero();
  for (const Vec2& p : points) m += p;
  m /= static_cast<double>(points.size());
  Eigen::Matrix2d C = Eigen::Matrix2d::Zero();
  for (const Vec2& p : points) C += (p - m) * (p - m).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(C);
  if (!(es.eigenvalues()(1) > 1e-18)) return std::nullopt;
  Line2 L;
  L.point = m;
  L.direction = es.eigenvectors().col(1).normalized();
  L.normal = Vec2(-L.direction.y(), L.direction.x());
  L.c = L.normal.dot(m);
  double ss = 0;
  for (const Vec2& p : points) {
    const double d = std::abs(L.distance(p));
    ss += d * d;
    L.max_residual = std::max(L.max_residual, d);
  }
  L.n_points = static_cast<int>(points.size());
  L.rms_residual = std::sqrt(ss / points.size());
  return L;
}

std::optional<Ellipse2> ellipse_from_conic(const Mat3& Q_in) {
  if (!Q_in.allFinite() || !(Q_in.norm() > 0)) return std::nullopt;
  Mat3 Q = 0.5 * (Q_in + Q_in.transpose());
  Q /= Q.norm();
  Eigen::Matrix2d A = Q.topLeftCorner<2, 2>();
  if (A.determinant() <= 0) return std::nullopt;  // not an ellipse (hyperbola/parabola)
  if (A.trace() < 0) {
    Q = -Q;
    A = -A;
  }
  const Vec2 b = Q.topRightCorner<2, 1>();
  const Vec2 xc = -A.ldlt().solve(b);
  const double k = Q(2, 2) + b.dot(xc);
  if (!(k < 0)) return std::nullopt;  // imaginary or point ellipse
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(A);
  Ellipse2 E;
  E.Q = Q;
  E.centre = xc;
  E.a = std::sqrt(-k / es.eigenvalues()(0));
  E.b = std::sqrt(-k / es.eigenvalues()(1));
  const Vec2 u = es.eigenvectors().col(0);
  E.angle = std::atan2(u.y(), u.x());
  E.major_end_1 = xc - E.a * u;
  E.major_end_2 = xc + E.a * u;
  return E;
}

std::optional<Ellipse2> fit_ellipse(const std::vector<Vec2>& points) {
  const int n = static_cast<int>(points.size());
  if (n < 6) return std::nullopt;
  Vec2 m = Vec2::Zero();
  for (const Vec2& p : points) m += p;
  m /= n;
  double md = 0;
  for (const Vec2& p : points) md += (p - m).norm();
  md /= n;
  if (!(md > 0)) return std::nullopt;
  const double s = std::sqrt(2.0) / md;
  Eigen::Matrix3d S1 = Eigen::Matrix3d::Zero(), S2 = Eigen::Matrix3d::Zero(),
                  S3 = Eigen::Matrix3d::Zero();
  for (const Vec2& p0 : points) {
    const Vec2 p = s * (p0 - m);
    const Eigen::Vector3d d1(p.x() * p.x(), p.x() * p.y(), p.y() * p.y()), d2(p.x(), p.y(), 1.0);
    S1 += d1 * d1.transpose();
    S2 += d1 * d2.transpose();
    S3 += d2 * d2.transpose();
  }
  const Eigen::FullPivLU<Eigen::Matrix3d> lu(S3);
  if (!lu.isInvertible()) return std::nullopt;
  const Eigen::Matrix3d T = -lu.inverse() * S2.transpose();
  const Eigen::Matrix3d M0 = S1 + S2 * T;
  Eigen::Matrix3d M;
  M.row(0) = M0.row(2) / 2;
  M.row(1) = -M0.row(1);
  M.row(2) = M0.row(0) / 2;
  Eigen::EigenSolver<Eigen::Matrix3d> es(M);
  int best = -1;
  double best_val = 0;
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector3d v = es.eigenvectors().col(i).real();
    const double cond = 4 * v(0) * v(2) - v(1) * v(1);
    if (cond > 0 && (best < 0 || cond > best_val)) best = i, best_val = cond;
  }
  if (best < 0) return std::nullopt;
  const Eigen::Vector3d a1 = es.eigenvectors().col(best).real();
  const Eigen::Vector3d a2 = T * a1;
  Eigen::Matrix<double, 6, 1> coef;
  coef << a1, a2;
  const Mat3 Qn = conic_from_coeffs(coef);
  Mat3 Tn;
  Tn << s, 0, -s * m.x(), 0, s, -s * m.y(), 0, 0, 1;
  auto E = ellipse_from_conic(Tn.transpose() * Qn * Tn);
  if (!E) return std::nullopt;
  double ss = 0;
  for (const Vec2& p : points) {
    const Eigen::Vector3d x = p.homogeneous();
    const double fval = x.dot(E->Q * x);
    const double g = 2 * (E->Q * x).head<2>().norm();
    const double d = g > 0 ? fval / g : 0;
    ss += d * d;
  }
  E->rms_residual = std::sqrt(ss / n);
  E->n_points = n;
  return E;
}

std::optional<Ellipse2> transform_ellipse(const Ellipse2& e, const Mat3& H) {
  const Mat3 Hi = H.inverse();
  auto out = ellipse_from_conic(Hi.transpose() * e.Q * Hi);
  if (out) out->n_points = e.n_points;
  return out;
}

LineFeature fit_line_in_rect(const cv::Mat& gray, const cv::Rect& rect,
                             const EdgeOptions& options) {
  LineFeature f;
  f.edges = detect_edges(gray, rect, options);
  f.status = f.edges.status;
  if (f.status != FeatureStatus::kOk) {
    f.reason = to_string(f.status);
    return f;
  }
  auto L = fit_line(f.edges.points_px);
  if (!L || f.edges.points_px.size() < 3) {
    f.status = FeatureStatus::kTooFewPoints;
    f.reason = "only " + std::to_string(f.edges.points_px.size()) + " edge points for a line";
    return f;
  }
  f.line = *L;
  return f;
}

EllipseFeature fit_ellipse_in_rect(const cv::Mat& gray, const cv::Rect& rect,
                                   const EdgeOptions& options, const std::optional<Mat3>& K) {
  EllipseFeature f;
  f.edges = detect_edges(gray, rect, options);
  f.status = f.edges.status;
  if (f.status != FeatureStatus::kOk) {
    f.reason = to_string(f.status);
    return f;
  }
  if (f.edges.points_px.size() < 6) {
    f.status = FeatureStatus::kTooFewPoints;
    f.reason = "only " + std::to_string(f.edges.points_px.size()) + " edge points for an ellipse";
    return f;
  }
  std::optional<Ellipse2> E;
  if (K) {
    const Mat3 Ki = K->inverse();
    std::vector<Vec2> pn;
    pn.reserve(f.edges.points_px.size());
    for (const Vec2& p : f.edges.points_px) pn.push_back((Ki * p.homogeneous()).hnormalized());
    f.ellipse_norm = fit_ellipse(pn);
    if (f.ellipse_norm) E = transform_ellipse(*f.ellipse_norm, *K);
  } else {
    E = fit_ellipse(f.edges.points_px);
  }
  if (!E) {
    f.status = FeatureStatus::kFitFailed;
    f.reason = "edge points are not on an ellipse";
    return f;
  }
  f.ellipse_px = *E;
  if (K) {
    // Residual in pixels of the pixel-space conic.
    double ss = 0;
    for (const Vec2& p : f.edges.points_px) {
      const Eigen::Vector3d x = p.homogeneous();
      const double g = 2 * (E->Q * x).head<2>().norm();
      const double d = g > 0 ? x.dot(E->Q * x) / g : 0;
      ss += d * d;
    }
    f.ellipse_px.rms_residual = std::sqrt(ss / f.edges.points_px.size());
    f.ellipse_px.n_points = static_cast<int>(f.edges.points_px.size());
  }
  return f;
}

Vertex2 intersect_lines(const std::vector<Line2>& lines, double min_angle_rad) {
  Vertex2 v;
  if (lines.size() < 2) {
    v.status = FeatureStatus::kTooFewPoints;
    v.reason = "a vertex needs at least two lines, got " + std::to_string(lines.size());
    return v;
  }
  Eigen::Matrix2d N = Eigen::Matrix2d::Zero();
  Vec2 r = Vec2::Zero();
  for (const Line2& L : lines) {
    N += L.normal * L.normal.transpose();
    r += L.normal * L.c;
  }
  // Largest angle between any two of the lines.
  double max_sin = 0;
  for (size_t i = 0; i < lines.size(); ++i)
    for (size_t j = i + 1; j < lines.size(); ++j)
      max_sin = std::max(max_sin, std::abs(lines[i].normal.x() * lines[j].normal.y() -
                                           lines[i].normal.y() * lines[j].normal.x()));
  if (max_sin < std::sin(min_angle_rad)) {
    std::ostringstream os;
    os << "lines parallel: largest angle between them " << std::asin(std::min(1.0, max_sin)) * 180 / M_PI
       << " deg < " << min_angle_rad * 180 / M_PI << " deg";
    v.status = FeatureStatus::kLinesParallel;
    v.reason = os.str();
    return v;
  }
  v.point_px = N.ldlt().solve(r);
  double ss = 0;
  for (const Line2& L : lines) ss += std::pow(L.distance(v.point_px), 2);
  v.rms_residual = std::sqrt(ss / lines.size());
  v.status = FeatureStatus::kOk;
  return v;
}

VertexFeature vertex_from_rects(const cv::Mat& gray, const std::vector<cv::Rect>& rects,
                                const EdgeOptions& options) {
  VertexFeature v;
  std::vector<Line2> lines;
  for (size_t i = 0; i < rects.size(); ++i) {
    v.lines.push_back(fit_line_in_rect(gray, rects[i], options));
    const LineFeature& f = v.lines.back();
    if (f.status != FeatureStatus::kOk) {
      const cv::Rect& r = rects[i];
      std::ostringstream os;
      os << "rectangle " << i << " (x " << r.x << ", y " << r.y << ", " << r.width << "x" << r.height
         << "): " << (f.reason.empty() ? to_string(f.status) : f.reason);
      v.status = f.status;
      v.reason = os.str();
      v.failed_rect = static_cast<int>(i);
      return v;
    }
    lines.push_back(f.line);
  }
  v.vertex = intersect_lines(lines);
  v.status = v.vertex.status;
  v.reason = v.vertex.reason;
  return v;
}

double sampson_distance(const Mat3& Q, const Vec2& p) {
  const Eigen::Vector3d x = p.homogeneous();
  const double g = 2 * (Q * x).head<2>().norm();
  return g > 0 ? x.dot(Q * x) / g : 0.0;
}

std::optional<Ellipse2> fit_ellipse_trimmed(const std::vector<Vec2>& points, double min_band, int iterations,
                                            std::vector<Vec2>* inliers) {
  std::vector<Vec2> kept = points;
  std::optional<Ellipse2> E = fit_ellipse(kept);
  for (int it = 0; E && it < iterations; ++it) {
    std::vector<double> d(points.size());
    for (size_t i = 0; i < points.size(); ++i) d[i] = std::abs(sampson_distance(E->Q, points[i]));
    std::vector<double> sorted = d;
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    const double med = sorted[sorted.size() / 2];
    for (double& x : sorted) x = std::abs(x - med);
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    const double band = std::max(min_band, med + 3 * 1.4826 * sorted[sorted.size() / 2]);
    std::vector<Vec2> next;
    for (size_t i = 0; i < points.size(); ++i)
      if (d[i] <= band) next.push_back(points[i]);
    if (next.size() < 6) break;
    const bool same = next.size() == kept.size();
    kept = std::move(next);
    auto refit = fit_ellipse(kept);
    if (!refit) break;
    E = refit;
    if (same) break;
  }
  if (E && inliers) *inliers = kept;
  return E;
}

}  // namespace vgrasp::stereo
