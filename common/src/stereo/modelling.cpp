#include "vgrasp/stereo/modelling.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>

#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>

#include "vgrasp/stereo/triangulation.hpp"

namespace vgrasp::stereo {
namespace {

const char* side_name(int i) { return i == 0 ? "left" : "right"; }

// A vertex line from fewer edge points, or spanning less, is weak (see vertex()).
constexpr int kMinLinePoints = 8;
constexpr double kMinLineLength_px = 6.0;

std::string rect_text(const cv::Rect& r) {
  std::ostringstream s;
  s << "[" << r.x << ", " << r.y << ", " << r.width << ", " << r.height << "]";
  return s.str();
}

EdgeOptions options_for(const EdgeOptions& base, const RectSpec& r) {
  EdgeOptions o = base;
  if (r.op) o.op = *r.op;
  if (r.threshold) o.threshold = *r.threshold;
  return o;
}

// Per-view cached decomposition (K for the ellipse fits, centres for rays).
struct RigInfo {
  const StereoRig& rig;
  Mat3 K[2];
  explicit RigInfo(const StereoRig& r) : rig(r) {
    K[0] = decompose(r.left.P).K;
    K[1] = decompose(r.right.P).K;
  }
  const Mat34& P(int i) const { return rig.camera(i).P; }
};

struct ObjectBuilder {
  const ObjectSpec& spec;
  const ViewImages& images;
  const RigInfo& info;
  const ModellingOptions& options;
  ObjectResult& out;

  std::string where(const std::string& feature, int image, int rect_index, const cv::Rect& r) const {
    std::string s = "object '" + spec.name + "', " + feature + ", " + side_name(image) + " image";
    if (rect_index >= 0) s += ", rectangle " + std::to_string(rect_index + 1) + " " + rect_text(r);
    return s;
  }

  bool image_ok(int i, const std::string& feature, std::string* error) const {
    const cv::Mat& img = images.image[i];
    if (!img.empty() && (img.cols != info.rig.width || img.rows != info.rig.height)) {
      *error = where(feature, i, -1, {}) + ": image is " + std::to_string(img.cols) + "x" + std::to_string(img.rows) +
               ", the calibration is for " + std::to_string(info.rig.width) + "x" + std::to_string(info.rig.height);
      return false;
    }
    if (!img.empty()) return true;
    *error = where(feature, i, -1, {}) + ": no image (" +
             (images.missing_reason[i].empty() ? "not given" : images.missing_reason[i]) + ")";
    return false;
  }

  // One vertex: each rectangle's edge points undistorted (ideal pixels), a line
  // fitted to them, the lines intersected and triangulated. A line of too little
  // support (a few edge points, a short run) is left out when at least two good
  // lines remain: its direction is noise, and at a shallow crossing it would
  // drag the vertex by pixels.
  std::optional<MeasuredPoint> vertex(const VertexSpec& v, std::string* error) {
    const std::string feature = "vertex '" + v.name + "'";
    MeasuredPoint m;
    m.name = v.name;
    Vec2 ideal[2];
    for (int i = 0; i < 2; ++i) {
      if (!image_ok(i, feature, error)) return std::nullopt;
      std::vector<std::pair<size_t, Line2>> lines;  // (rectangle, line)
      std::vector<size_t> weak;                      // rectangles with a line of too little support
      std::optional<size_t> first_failure;           // the first rectangle with too few points for a line
      const size_t first_trace = out.features.size();
      for (size_t j = 0; j < v.rects[i].size(); ++j) {
        const RectSpec& r = v.rects[i][j];
        const EdgePoints edges = detect_edges(images.image[i], r.rect, options_for(spec.edges, r));
        FeatureTrace t;
        t.image = i;
        t.label = spec.name + "/" + v.name + "/" + side_name(i) + "/" + std::to_string(j + 1);
        t.rect = r.rect;
        t.status = edges.status;
        t.edge_points_px = edges.points_px;
        std::optional<Line2> line;
        std::vector<Vec2> undistorted;
        if (edges.status == FeatureStatus::kOk) {
          undistorted.reserve(edges.points_px.size());
          for (const Vec2& p : edges.points_px) undistorted.push_back(to_ideal_pixel(info.rig, i, p));
          if (undistorted.size() >= 3) line = fit_line(undistorted);
          if (!line) {
            t.status = FeatureStatus::kTooFewPoints;
            t.reason = "only " + std::to_string(edges.points_px.size()) + " edge points for a line";
          }
        } else {
          t.reason = to_string(edges.status);
        }
        if (!line) {
          // Too few points is a weak edge like a short one; anything else (outside the
          // image, no edge at all) is the operator's to mend.
          if (t.status == FeatureStatus::kTooFewPoints && !first_failure) first_failure = j;
          out.features.push_back(std::move(t));
          if (out.features.back().status == FeatureStatus::kTooFewPoints) continue;
          *error = where(feature, i, static_cast<int>(j), r.rect) + ": " + out.features.back().reason;
          return std::nullopt;
        }
        double lo = 1e18, hi = -1e18;
        for (const Vec2& p : undistorted) {
          const double s = line->direction.dot(p - line->point);
          lo = std::min(lo, s), hi = std::max(hi, s);
        }
        if (line->n_points < kMinLinePoints || hi - lo < kMinLineLength_px) weak.push_back(j);
        t.status = FeatureStatus::kOk;
        t.line = *line;
        out.features.push_back(std::move(t));
        lines.emplace_back(j, *line);
      }
      if (lines.size() - weak.size() >= 2) {
        // Enough good lines: the weak ones (and rectangles with too few points) are left out.
        std::erase_if(lines, [&](const auto& l) { return std::find(weak.begin(), weak.end(), l.first) != weak.end(); });
        for (size_t j : weak)
          out.features[first_trace + j].reason =
              "weak edge (" + std::to_string(out.features[first_trace + j].line->n_points) + " points): not used, the other lines suffice";
        for (size_t j = first_trace; j < out.features.size(); ++j)
          if (out.features[j].status == FeatureStatus::kTooFewPoints) out.features[j].reason += ": not used, the other lines suffice";
      } else if (first_failure) {
        const FeatureTrace& t = out.features[first_trace + *first_failure];
        *error = where(feature, i, static_cast<int>(*first_failure), t.rect) + ": " + t.reason;
        return std::nullopt;
      }
      std::vector<Line2> used;
      for (const auto& l : lines) used.push_back(l.second);
      const Vertex2 x = intersect_lines(used);
      if (x.status != FeatureStatus::kOk) {
        *error = where(feature, i, -1, {}) + ": the lines do not intersect (" +
                 (x.reason.empty() ? to_string(x.status) : x.reason) + ")";
        return std::nullopt;
      }
      ideal[i] = x.point_px;
      m.uv_px[i] = to_measured_pixel(info.rig, i, x.point_px);
      m.line_rms_px[i] = x.rms_residual;
      const cv::Size sz = images.image[i].size();
      if (!(m.uv_px[i].x() > -0.5 * sz.width && m.uv_px[i].x() < 1.5 * sz.width &&
            m.uv_px[i].y() > -0.5 * sz.height && m.uv_px[i].y() < 1.5 * sz.height)) {
        *error = where(feature, i, -1, {}) + ": the lines meet far outside the image";
        return std::nullopt;
      }
    }
    const auto p = triangulate(info.P(0), info.P(1), ideal[0], ideal[1]);
    if (!p) {
      *error = "object '" + spec.name + "', " + feature + ": the two rays are parallel";
      return std::nullopt;
    }
    m.p_W = *p;
    const RefinedPoint r = refine_reprojection(info.P(0), info.P(1), ideal[0], ideal[1], *p);
    if (options.refine_points && r.p_W.allFinite()) m.p_W = r.p_W;
    m.reprojection_rms_px = r.rms_px;
    if (depth_in_camera(info.P(0), m.p_W) <= 0 || depth_in_camera(info.P(1), m.p_W) <= 0) {
      *error = "object '" + spec.name + "', " + feature +
               ": triangulated behind a camera (left and right rectangles on different features?)";
      return std::nullopt;
    }
    return m;
  }

  struct EllipsePair {
    Mat3 Q_px[2];    // ideal pixels
    Mat3 Q_norm[2];  // normalised (K⁻¹) coordinates
  };

  std::optional<EllipsePair> ellipse(const EllipseSpec& e, std::string* error) {
    const std::string feature = "ellipse '" + e.name + "'";
    EllipsePair out_pair;
    for (int i = 0; i < 2; ++i) {
      if (!image_ok(i, feature, error)) return std::nullopt;
      const RectSpec& r = e.rect[i];
      // All edge chains (an outline is often split by occlusion or a touching
      // surface), then a trimmed fit that drops foreign edges.
      EdgeOptions eo = options_for(spec.edges, r);
      eo.keep_dominant_chain = false;
      const EdgePoints edges = detect_edges(images.image[i], r.rect, eo);
      FeatureTrace t;
      t.image = i;
      t.label = spec.name + "/" + e.name + "/" + side_name(i);
      t.rect = r.rect;
      t.status = edges.status;
      t.edge_points_px = edges.points_px;
      auto fail = [&](FeatureStatus s, const std::string& why) {
        t.status = s;
        t.reason = why;
        out.features.push_back(t);
        *error = where(feature, i, 0, r.rect) + ": " + why;
        return std::nullopt;
      };
      if (edges.status != FeatureStatus::kOk) return fail(edges.status, to_string(edges.status));
      if (edges.points_px.size() < 6)
        return fail(FeatureStatus::kTooFewPoints,
                    "only " + std::to_string(edges.points_px.size()) + " edge points for an ellipse");
      std::vector<Vec2> ideal;
      ideal.reserve(edges.points_px.size());
      for (const Vec2& p : edges.points_px) ideal.push_back(to_ideal_pixel(info.rig, i, p));
      std::vector<Vec2> inliers;
      if (!fit_ellipse_trimmed(ideal, 1.0, 6, &inliers) || inliers.size() < 6)
        return fail(FeatureStatus::kFitFailed, "the edge points are not on an ellipse");
      // Final fit in normalised coordinates (removes the skew / fx ≠ fy bias).
      const Mat3 Ki = info.K[i].inverse();
      std::vector<Vec2> pn;
      pn.reserve(inliers.size());
      for (const Vec2& p : inliers) pn.push_back((Ki * p.homogeneous()).hnormalized());
      const auto en = fit_ellipse(pn);
      auto ep = en ? transform_ellipse(*en, info.K[i]) : std::nullopt;
      if (!en || !ep) return fail(FeatureStatus::kFitFailed, "the edge points are not on an ellipse");
      double ss = 0;
      for (const Vec2& p : inliers) ss += std::pow(sampson_distance(ep->Q, p), 2);
      ep->rms_residual = std::sqrt(ss / inliers.size());
      ep->n_points = static_cast<int>(inliers.size());
      t.edge_points_px.clear();
      for (const Vec2& p : inliers) t.edge_points_px.push_back(to_measured_pixel(info.rig, i, p));
      t.status = FeatureStatus::kOk;
      t.ellipse = *ep;
      out.features.push_back(std::move(t));
      out_pair.Q_px[i] = ep->Q;
      out_pair.Q_norm[i] = en->Q;
    }
    return out_pair;
  }

  // The point seen at p_W, with its (measured) pixels, for derived points.
  MeasuredPoint derived(const std::string& name, const Vec3& p_W) const {
    MeasuredPoint m;
    m.name = name;
    m.p_W = p_W;
    for (int i = 0; i < 2; ++i) m.uv_px[i] = to_measured_pixel(info.rig, i, project(info.P(i), p_W));
    return m;
  }
};

void add_points_summary(Primitive& p, const std::vector<MeasuredPoint>& pts) {
  double worst = 0;
  for (const auto& m : pts) worst = std::max(worst, m.reprojection_rms_px);
  if (!pts.empty()) p.residuals.emplace_back("max_point_reprojection_px", worst);
}

Primitive make_cuboid(const std::string& name, const Cuboid& c) {
  Primitive p{name, c, {}, {}};
  p.dimensions_m = {{"length", c.size_m.x()}, {"width", c.size_m.y()}, {"height", c.size_m.z()}};
  p.residuals = {{"vertex_rms_m", c.rms_vertex_residual_m},
                 {"orthogonality_rad", c.max_orthogonality_error_rad}};
  return p;
}

// Primitives of the point-based types from their points (in spec order).
// Returns the reason when the geometry is degenerate.
std::string primitives_from_points(PrimitiveType type, const std::string& name,
                                   const std::vector<MeasuredPoint>& pts,
                                   std::vector<Primitive>& prims) {
  auto P = [&](size_t i) { return pts.at(i).p_W; };
  switch (type) {
    case PrimitiveType::kCuboid: {
      const Cuboid c = cuboid_from_vertices(P(0), P(1), P(2), P(3));
      if (!c.ok) return c.reason;
      prims.push_back(make_cuboid(name, c));
      return {};
    }
    case PrimitiveType::kTable: {
      const Cuboid top = cuboid_from_vertices(P(0), P(1), P(2), P(3));
      const Cuboid leg = cuboid_from_vertices(P(4), P(5), P(6), P(7));
      if (!top.ok) return "top: " + top.reason;
      if (!leg.ok) return "leg: " + leg.reason;
      const Table t = table_from_top_and_leg(top, leg);
      if (!t.ok) return t.reason;
      prims.push_back(make_cuboid(name + "/top", t.top));
      for (int k = 0; k < 4; ++k) prims.push_back(make_cuboid(name + "/leg " + std::to_string(k + 1), t.legs[k]));
      return {};
    }
    case PrimitiveType::kRectangle: {
      const PlanarRect r = rectangle_from_corners({P(0), P(1), P(2), P(3)});
      if (!r.ok) return r.reason;
      Primitive p{name, r, {{"width", r.width_m}, {"height", r.height_m}},
                  {{"planarity_rms_m", r.planarity_rms_m},
                   {"orthogonality_rad", r.max_orthogonality_error_rad}}};
      prims.push_back(std::move(p));
      return {};
    }
    case PrimitiveType::kPyramid: {
      std::vector<Vec3> base;
      for (size_t i = 0; i + 1 < pts.size(); ++i) base.push_back(P(i));
      const Pyramid y = pyramid_from_vertices(base, pts.back().p_W);
      if (!y.ok) return y.reason;
      Primitive p{name, y, {{"height", y.height_m}}, {{"base_planarity_rms_m", y.base_planarity_rms_m}}};
      for (size_t i = 0; i < y.base_W.size(); ++i)
        p.dimensions_m.emplace_back("base_edge_" + std::to_string(i + 1),
                                    (y.base_W[(i + 1) % y.base_W.size()] - y.base_W[i]).norm());
      prims.push_back(std::move(p));
      return {};
    }
    case PrimitiveType::kPoints:
      return {};
    default:
      return "not a point-based type";
  }
}

bool point_based(PrimitiveType t) {
  return t != PrimitiveType::kSphere && t != PrimitiveType::kCylinder && t != PrimitiveType::kCone;
}

std::vector<Vec3> circle_points(const Pose& X, double radius, double z, int n = 48, int axis = 2) {
  std::vector<Vec3> c;
  for (int k = 0; k <= n; ++k) {
    const double a = 2 * M_PI * k / n;
    Vec3 p_O;
    const double ca = radius * std::cos(a), sa = radius * std::sin(a);
    if (axis == 2) p_O = Vec3(ca, sa, z);
    else if (axis == 1) p_O = Vec3(ca, z, sa);
    else p_O = Vec3(z, ca, sa);
    c.push_back(X * p_O);
  }
  return c;
}

}  // namespace

Pose Primitive::X_WO() const {
  return std::visit([](const auto& g) { return g.X_WO; }, geometry);
}

int Scene::objects_ok() const {
  int n = 0;
  for (const auto& o : objects) n += o.ok ? 1 : 0;
  return n;
}

ObjectResult build_object(const ObjectSpec& spec, const ViewImages& input, const StereoRig& rig,
                          const ModellingOptions& options) {
  // Grey, 8 bit: colour is converted, anything else is reported as unusable.
  ViewImages images = input;
  for (int i = 0; i < 2; ++i) {
    cv::Mat& m = images.image[i];
    if (m.empty()) continue;
    if (m.depth() != CV_8U || (m.channels() != 1 && m.channels() != 3 && m.channels() != 4)) {
      images.missing_reason[i] = "not an 8-bit grey or colour image";
      m.release();
    } else if (m.channels() == 3) {
      cv::cvtColor(m, m, cv::COLOR_BGR2GRAY);
    } else if (m.channels() == 4) {
      cv::cvtColor(m, m, cv::COLOR_BGRA2GRAY);
    }
  }
  ObjectResult out;
  out.name = spec.name;
  out.label = spec.label;
  out.type = spec.type;
  out.view = spec.view;
  out.seen_in_views = {spec.view};
  if (const std::string shape = check_object_shape(spec); !shape.empty()) {
    out.error = shape;
    return out;
  }
  const RigInfo info(rig);
  ObjectBuilder b{spec, images, info, options, out};
  std::string error;
  for (const VertexSpec& v : spec.vertices) {
    auto m = b.vertex(v, &error);
    if (!m) {
      out.error = error;
      return out;
    }
    out.points.push_back(std::move(*m));
  }
  std::vector<ObjectBuilder::EllipsePair> ell;
  for (const EllipseSpec& e : spec.ellipses) {
    auto q = b.ellipse(e, &error);
    if (!q) {
      out.error = error;
      return out;
    }
    ell.push_back(*q);
  }
  const std::string who = std::string(to_string(spec.type)) + " '" + spec.name + "': ";
  switch (spec.type) {
    case PrimitiveType::kSphere: {
      const Sphere s = sphere_cone_tangency(info.P(0), info.P(1), ell[0].Q_px[0], ell[0].Q_px[1]);
      if (!s.ok) {
        out.error = who + s.reason;
        return out;
      }
      const auto eL = major_axis_ends_px(ell[0].Q_norm[0], info.K[0]);
      const auto eR = major_axis_ends_px(ell[0].Q_norm[1], info.K[1]);
      if (eL && eR) {
        const Sphere c = sphere_paper_corrected(info.P(0), info.P(1), eL->first, eL->second,
                                                eR->first, eR->second);
        if (c.ok) out.sphere_radius_paper_corrected_m = c.radius_m;
      }
      Primitive p{spec.name, s, {{"radius", s.radius_m}},
                  {{"radius_left_m", s.radius_L_m}, {"radius_right_m", s.radius_R_m},
                   {"centre_ray_gap_m", s.centre_ray_gap_m}}};
      if (out.sphere_radius_paper_corrected_m)
        p.residuals.emplace_back("radius_paper_corrected_m", *out.sphere_radius_paper_corrected_m);
      out.primitives.push_back(std::move(p));
      out.points.push_back(b.derived("centre", s.centre_W()));
      break;
    }
    case PrimitiveType::kCylinder: {
      const Circle3 c1 = circle_from_conics(info.P(0), info.P(1), ell[0].Q_px[0], ell[0].Q_px[1]);
      const Circle3 c2 = circle_from_conics(info.P(0), info.P(1), ell[1].Q_px[0], ell[1].Q_px[1]);
      if (!c1.ok || !c2.ok) {
        out.error = who + "end circle '" + spec.ellipses[c1.ok ? 1 : 0].name + "': " + (c1.ok ? c2.reason : c1.reason);
        return out;
      }
      const Cylinder y = cylinder_from_end_circles(c1, c2);
      if (!y.ok) {
        out.error = who + y.reason;
        return out;
      }
      out.primitives.push_back(Primitive{spec.name, y, {{"radius", y.radius_m}, {"height", y.height_m}},
                                         {{"end_tilt_rad", y.end_tilt_rad},
                                          {"radius_difference_m", y.radius_difference_m},
                                          {"normal_disagreement_rad", std::max(c1.normal_disagreement_rad, c2.normal_disagreement_rad)}}});
      out.points.push_back(b.derived(spec.ellipses[0].name + " centre", c1.centre_W));
      out.points.push_back(b.derived(spec.ellipses[1].name + " centre", c2.centre_W));
      break;
    }
    case PrimitiveType::kCone: {
      const Circle3 base = circle_from_conics(info.P(0), info.P(1), ell[0].Q_px[0], ell[0].Q_px[1]);
      if (!base.ok) {
        out.error = who + "base circle: " + base.reason;
        return out;
      }
      const Cone c = cone_from_base_and_apex(base, out.points[0].p_W);
      if (!c.ok) {
        out.error = who + c.reason;
        return out;
      }
      out.primitives.push_back(Primitive{spec.name, c, {{"base_radius", c.base_radius_m}, {"height", c.height_m}},
                                         {{"axis_tilt_rad", c.axis_tilt_rad},
                                          {"normal_disagreement_rad", base.normal_disagreement_rad}}});
      out.points.push_back(b.derived(spec.ellipses[0].name + " centre", base.centre_W));
      break;
    }
    default:
      if (const std::string e = primitives_from_points(spec.type, spec.name, out.points, out.primitives); !e.empty()) {
        out.error = who + e;
        return out;
      }
  }
  for (Primitive& p : out.primitives) add_points_summary(p, out.points);
  out.ok = true;
  return out;
}

const char* primitive_kind(const Primitive& p) {
  static const char* const kNames[] = {"cuboid", "sphere", "cylinder", "cone", "pyramid", "rectangle"};
  return kNames[p.geometry.index()];
}

Primitive transformed(const Primitive& p, const Pose& X) {
  Primitive q = p;
  std::visit(
      [&](auto& g) {
        g.X_WO = X * g.X_WO;
        using T = std::decay_t<decltype(g)>;
        if constexpr (std::is_same_v<T, Cuboid>) {
          for (Vec3& c : g.corners_W) c = X * c;
        } else if constexpr (std::is_same_v<T, Pyramid>) {
          for (Vec3& c : g.base_W) c = X * c;
          g.apex_W = X * g.apex_W;
        }
      },
      q.geometry);
  return q;
}

std::vector<std::vector<Vec3>> wireframe(const Primitive& p) {
  std::vector<std::vector<Vec3>> lines;
  std::visit(
      [&](const auto& g) {
        using T = std::decay_t<decltype(g)>;
        if constexpr (std::is_same_v<T, Cuboid>) {
          const auto& c = g.corners_W;  // figure vertices 1..8 at 0..7
          lines.push_back({c[0], c[1], c[2], c[3], c[0]});
          lines.push_back({c[4], c[5], c[6], c[7], c[4]});
          for (int k = 0; k < 4; ++k) lines.push_back({c[k], c[k + 4]});
        } else if constexpr (std::is_same_v<T, Sphere>) {
          for (int axis = 0; axis < 3; ++axis) lines.push_back(circle_points(g.X_WO, g.radius_m, 0, 48, axis));
        } else if constexpr (std::is_same_v<T, Cylinder>) {
          const double h = 0.5 * g.height_m;
          lines.push_back(circle_points(g.X_WO, g.radius_m, -h));
          lines.push_back(circle_points(g.X_WO, g.radius_m, h));
          for (int k = 0; k < 4; ++k) {
            const double a = k * M_PI / 2;
            const Vec3 r(g.radius_m * std::cos(a), g.radius_m * std::sin(a), 0);
            lines.push_back({g.X_WO * (r - Vec3(0, 0, h)), g.X_WO * (r + Vec3(0, 0, h))});
          }
        } else if constexpr (std::is_same_v<T, Cone>) {
          lines.push_back(circle_points(g.X_WO, g.base_radius_m, 0));
          const Vec3 apex = g.X_WO * Vec3(0, 0, g.height_m);
          for (int k = 0; k < 4; ++k) {
            const double a = k * M_PI / 2;
            lines.push_back({g.X_WO * Vec3(g.base_radius_m * std::cos(a), g.base_radius_m * std::sin(a), 0), apex});
          }
        } else if constexpr (std::is_same_v<T, Pyramid>) {
          std::vector<Vec3> base = g.base_W;
          if (!base.empty()) base.push_back(base.front());
          lines.push_back(base);
          for (const Vec3& b : g.base_W) lines.push_back({b, g.apex_W});
        } else if constexpr (std::is_same_v<T, PlanarRect>) {
          const double w = 0.5 * g.width_m, h = 0.5 * g.height_m;
          lines.push_back({g.X_WO * Vec3(-w, -h, 0), g.X_WO * Vec3(w, -h, 0), g.X_WO * Vec3(w, h, 0),
                           g.X_WO * Vec3(-w, h, 0), g.X_WO * Vec3(-w, -h, 0)});
        }
      },
      p.geometry);
  return lines;
}

namespace {

ObjectResult moved(const ObjectResult& o, const Pose& X) {
  ObjectResult m = o;
  for (auto& p : m.points) p.p_W = X * p.p_W;
  for (auto& p : m.primitives) p = transformed(p, X);
  return m;
}

const ObjectResult* find_object(const std::vector<ObjectResult>& v, const std::string& name) {
  for (const auto& o : v)
    if (o.name == name) return &o;
  return nullptr;
}

const MeasuredPoint* find_point(const ObjectResult& o, const std::string& name) {
  for (const auto& p : o.points)
    if (p.name == name) return &p;
  return nullptr;
}

std::optional<double> lookup_dimension(const ObjectResult& o, const std::string& dim) {
  for (const auto& p : o.primitives)
    for (const auto& [k, v] : p.dimensions_m)
      if (k == dim) return v;
  const auto dash = dim.find('-');
  if (dash != std::string::npos) {
    const MeasuredPoint* a = find_point(o, dim.substr(0, dash));
    const MeasuredPoint* b = find_point(o, dim.substr(dash + 1));
    if (a && b) return (a->p_W - b->p_W).norm();
  }
  return std::nullopt;
}

}  // namespace

Scene build_scene(const OperatorScript& script, const std::vector<ViewImages>& images,
                  const StereoRig& rig, const ModellingOptions& options) {
  if (images.size() != script.views.size())
    throw std::invalid_argument("build_scene: " + std::to_string(images.size()) + " image pairs for " +
                                std::to_string(script.views.size()) + " views");
  if (const std::string e = validate(rig); !e.empty()) throw std::invalid_argument("build_scene: calibration: " + e);
  Scene scene;
  scene.name = script.scene;
  const size_t nv = script.views.size();
  scene.local_objects.resize(nv);
  std::map<std::string, size_t> view_index;
  for (size_t k = 0; k < nv; ++k) view_index[script.views[k].name] = k;

  // 1. Every object in its own view's world.
  for (const ObjectSpec& spec : script.objects) {
    auto it = view_index.find(spec.view);
    if (it == view_index.end()) {
      scene.errors.push_back("object '" + spec.name + "': unknown view '" + spec.view + "'");
      ObjectResult bad;
      bad.name = spec.name;
      bad.type = spec.type;
      bad.view = spec.view;
      bad.error = scene.errors.back();
      scene.objects.push_back(bad);
      continue;
    }
    ObjectResult r = build_object(spec, images[it->second], rig, options);
    if (!r.ok) scene.errors.push_back(r.error);
    scene.local_objects[it->second].push_back(std::move(r));
  }

  // 2. Views into the scene frame. Each view's shared points are named
  //    "object/point" (objects measured in both views, same point names). View k
  //    is first registered (Cayley or SVD, as the script says) to the placed view
  //    it shares most points with, preferring the previous one on a tie; then all
  //    placed views are adjusted together over every shared point.
  scene.views.resize(nv);
  std::vector<std::map<std::string, Vec3>> named(nv);
  for (size_t k = 0; k < nv; ++k)
    for (const ObjectResult& o : scene.local_objects[k])
      if (o.ok)
        for (const MeasuredPoint& m : o.points) named[k].emplace(o.name + "/" + m.name, m.p_W);
  for (size_t k = 0; k < nv; ++k) scene.views[k].name = script.views[k].name;
  if (nv > 0) scene.views[0].ok = true;
  auto shared = [&](size_t a, size_t b) {
    std::vector<std::string> names;
    for (const auto& [n, p] : named[a])
      if (named[b].count(n)) names.push_back(n);
    return names;
  };
  // Placing views in order of their index; a view that shares too little with every
  // placed view is retried after the others (it may share with a later one).
  std::vector<bool> placed(nv, false);
  if (nv > 0) placed[0] = true;
  for (bool progress = true; progress;) {
    progress = false;
    for (size_t k = 1; k < nv; ++k) {
      if (placed[k]) continue;
      std::optional<size_t> best;
      std::vector<std::string> best_names;
      for (size_t j = 0; j < nv; ++j) {
        if (!placed[j] || j == k) continue;
        auto names = shared(k, j);
        if (!best || names.size() > best_names.size() || (names.size() == best_names.size() && j + 1 == k)) {
          best = j;
          best_names = std::move(names);
        }
      }
      if (!best || best_names.size() < 3) continue;
      std::vector<Vec3> p_to, p_this;
      for (const std::string& n : best_names) {
        p_to.push_back(named[*best].at(n));
        p_this.push_back(named[k].at(n));
      }
      ViewResult& v = scene.views[k];
      RegistrationResult reg = script.registration == RegistrationChoice::kCayley
                                   ? register_cayley(p_to, p_this, options.cayley)
                                   : register_svd(p_to, p_this);
      v.registered_to = scene.views[*best].name;
      v.common_points = best_names;
      if (!reg.ok) {
        v.error = "view '" + v.name + "': registration to view '" + v.registered_to + "' failed: " + reg.reason;
        v.registration = std::move(reg);
        continue;
      }
      v.X_scene_view = scene.views[*best].X_scene_view * reg.X_AB;
      v.registration = std::move(reg);
      v.ok = true;
      v.error.clear();
      placed[k] = true;
      progress = true;
    }
  }
  for (size_t k = 1; k < nv; ++k) {
    ViewResult& v = scene.views[k];
    if (v.ok) continue;
    if (v.error.empty()) {
      size_t most = 0;
      std::string with;
      for (size_t j = 0; j < nv; ++j)
        if (placed[j] && shared(k, j).size() >= most) {
          most = shared(k, j).size();
          with = scene.views[j].name;
        }
      v.error = "view '" + v.name + "': " + std::to_string(most) + " points in common with " +
                (with.empty() ? std::string("any placed view") : "view '" + with + "', the most of any placed view") +
                " (objects measured in both, same point names); expected at least 3";
    }
    scene.errors.push_back(v.error);
  }
  if (options.joint_adjustment && std::count(placed.begin(), placed.end(), true) >= 2) {
    std::vector<Pose> initial(nv, Pose::Identity());
    for (size_t k = 0; k < nv; ++k) initial[k] = scene.views[k].X_scene_view;
    const JointRegistration j = register_jointly(named, initial, placed);
    for (size_t k = 0; k < nv; ++k) {
      if (!placed[k]) continue;
      ViewResult& v = scene.views[k];
      v.X_scene_view = j.X_0v[k];
      v.adjustment = ViewAdjustment{j.names[k], j.residuals_m[k], j.rms_m[k], j.max_m[k]};
    }
  }

  // 3. Merge: one object per name in the scene frame. Point-based objects
  //    seen from several views average their points and are rebuilt.
  std::map<std::string, size_t> merged_index;
  std::map<std::string, std::vector<int>> merged_count;  // per point, how many views
  for (size_t k = 0; k < nv; ++k) {
    for (const ObjectResult& o : scene.local_objects[k]) {
      if (!o.ok) {
        scene.objects.push_back(o);
        continue;
      }
      if (!scene.views[k].ok) {
        ObjectResult bad = o;
        bad.ok = false;
        bad.error = "object '" + o.name + "': its view '" + scene.views[k].name + "' could not be placed in the scene";
        scene.errors.push_back(bad.error);
        scene.objects.push_back(std::move(bad));
        continue;
      }
      ObjectResult m = moved(o, scene.views[k].X_scene_view);
      auto it = merged_index.find(o.name);
      if (it == merged_index.end()) {
        merged_index[o.name] = scene.objects.size();
        merged_count[o.name] = std::vector<int>(m.points.size(), 1);
        scene.objects.push_back(std::move(m));
        continue;
      }
      ObjectResult& first = scene.objects[it->second];
      first.seen_in_views.push_back(scene.views[k].name);
      if (!point_based(first.type) || first.type != m.type) continue;
      auto& count = merged_count[o.name];
      for (size_t i = 0; i < first.points.size(); ++i)
        if (const MeasuredPoint* n = find_point(m, first.points[i].name)) {
          first.points[i].p_W = (count[i] * first.points[i].p_W + n->p_W) / (count[i] + 1);
          ++count[i];
        }
      std::vector<Primitive> rebuilt;
      if (primitives_from_points(first.type, first.name, first.points, rebuilt).empty()) {
        for (Primitive& p : rebuilt) add_points_summary(p, first.points);
        first.primitives = std::move(rebuilt);
      }
    }
  }

  // An object that failed in one view but was modelled from another is the modelled
  // one (its failure stays in scene.errors).
  {
    std::set<std::string> modelled;
    for (const ObjectResult& o : scene.objects)
      if (o.ok) modelled.insert(o.name);
    std::erase_if(scene.objects, [&](const ObjectResult& o) { return !o.ok && modelled.count(o.name); });
  }

  // 4. Part mating and known sizes on the merged scene.
  for (const MatingSpec& ms : script.mating) {
    MatingCheck c;
    c.name = ms.name;
    const ObjectResult* a = find_object(scene.objects, ms.part1);
    const ObjectResult* b = find_object(scene.objects, ms.part2);
    if (!a || !b) {
      c.error = "mating '" + ms.name + "': no object named '" + (a ? ms.part2 : ms.part1) + "'";
    } else if (!a->ok || !b->ok) {
      c.error = "mating '" + ms.name + "': object '" + (a->ok ? b->name : a->name) + "' was not modelled";
    } else if (a->points.size() != 3 || b->points.size() != 3) {
      c.error = "mating '" + ms.name + "': parts need exactly 3 points each, found " +
                std::to_string(a->points.size()) + " and " + std::to_string(b->points.size());
    } else {
      MatingTolerances tol;
      tol.margin_m = ms.margin_m;
      c.result = check_part_mating({a->points[0].p_W, a->points[1].p_W, a->points[2].p_W},
                                   {b->points[0].p_W, b->points[1].p_W, b->points[2].p_W}, tol);
      c.ok = c.result.ok;
      if (!c.ok) c.error = "mating '" + ms.name + "': " + c.result.reason;
    }
    if (!c.error.empty()) scene.errors.push_back(c.error);
    scene.mating.push_back(std::move(c));
  }
  for (const KnownSize& ks : script.known_sizes) {
    SizeCheckResult r;
    r.known = ks;
    const ObjectResult* o = find_object(scene.objects, ks.object);
    std::optional<double> d;
    if (!o || !o->ok) {
      r.error = "known size: object '" + ks.object + "' was not modelled";
    } else if (!(d = lookup_dimension(*o, ks.dimension))) {
      r.error = "known size: object '" + ks.object + "' has no dimension or point pair '" + ks.dimension + "'";
    } else {
      r.ok = true;
      r.measured_m = *d;
      r.error_m = *d - ks.value_m;
      r.relative_error = ks.value_m != 0 ? r.error_m / ks.value_m : 0;
    }
    if (!r.error.empty()) scene.errors.push_back(r.error);
    scene.size_checks.push_back(std::move(r));
  }
  return scene;
}

}  // namespace vgrasp::stereo
