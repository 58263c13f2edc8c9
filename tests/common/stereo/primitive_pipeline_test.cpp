// The cone, the pyramid and the table through the whole pipeline, as the cuboid,
// sphere and cylinder are in modelling_scene_test: rendered through the paper's
// H_L/H_R (anti-aliased by 8× supersampling, 0.8 px blur, σ = 2 grey levels of
// noise) standing on a support seen from 40° above → an operator script with
// rectangles around the middle of each visible edge (and around the visible
// half of the cone's base) → edges → line and ellipse fits → triangulation →
// primitive → mesh, every size and pose against the ground truth. Tolerances are
// the paper's 0.6 mm for sizes and positions (what the cuboid is held to) and
// the mesh's volume within what those sizes allow.
#include <algorithm>
#include <cmath>
#include <cstdio>

#include <Eigen/Geometry>
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "vgrasp/experiments/paper_constants.hpp"
#include "vgrasp/stereo/modelling.hpp"
#include "vgrasp/stereo/scene_render.hpp"
#include "vgrasp/stereo/synthetic_render.hpp"

namespace vgrasp::stereo {
namespace {

constexpr int kSupersample = 8;

// The support frame S: origin on the support under the object, z up (the support's
// normal, 40° towards the cameras), y towards the cameras along the support.
struct Stage {
  Mat34 P[2] = {paper::H_L_m(), paper::H_R_m()};
  Vec3 eye[2];
  Pose X_WS = Pose::Identity();
  StereoRig rig;
  Stage() {
    const CameraDecomposition L = decompose(P[0]), R = decompose(P[1]);
    eye[0] = L.p_WC;
    eye[1] = R.p_WC;
    const Vec3 w = (L.optical_axis_W() + R.optical_axis_W()).normalized();  // viewing direction
    const Vec3 y_img = (Vec3::UnitY() - Vec3::UnitY().dot(w) * w).normalized();  // image-down, ⊥ w
    const double elev = 40 * M_PI / 180;
    const Vec3 up = (std::sin(elev) * -w + std::cos(elev) * -y_img).normalized();
    const Vec3 towards = (-w - (-w).dot(up) * up).normalized();
    X_WS.linear().col(2) = up;
    X_WS.linear().col(1) = towards;
    X_WS.linear().col(0) = towards.cross(up);
    X_WS.translation() = paper::calibration_plate_points_m()[49];
    rig.left.P = P[0];
    rig.right.P = P[1];
    rig.width = paper::kImageWidth;
    rig.height = paper::kImageHeight;
  }
  Pose on_support(double turn_rad, const Vec3& p_S) const {
    Pose X = Pose::Identity();
    X.linear() = Eigen::AngleAxisd(turn_rad, Vec3::UnitZ()).toRotationMatrix();
    X.translation() = p_S;
    return X_WS * X;
  }
};

// A face of a convex solid (corner cycle) is seen when its outward normal points to the eye.
bool front_facing(const std::vector<Vec3>& face, const Vec3& inside, const Vec3& eye) {
  Vec3 fc = Vec3::Zero();
  for (const Vec3& v : face) fc += v / static_cast<double>(face.size());
  Vec3 n = (face[1] - face[0]).cross(face[2] - face[0]);
  if (n.dot(fc - inside) < 0) n = -n;
  return n.dot(eye - fc) > 0;
}

// Supersampled canvas: polygons filled without anti-aliasing at 8×, then area-averaged,
// so shared edges between faces get exact coverage.
struct Canvas {
  cv::Mat hi = cv::Mat(paper::kImageHeight * kSupersample, paper::kImageWidth * kSupersample, CV_8U, cv::Scalar(40));
  void fill(const std::vector<Vec2>& poly_px, double value) {
    std::vector<cv::Point> pts;
    for (const Vec2& p : poly_px)
      pts.emplace_back(static_cast<int>(std::lround(((p.x() + 0.5) * kSupersample - 0.5) * 256)),
                       static_cast<int>(std::lround(((p.y() + 0.5) * kSupersample - 0.5) * 256)));
    cv::fillPoly(hi, std::vector<std::vector<cv::Point>>{pts}, cv::Scalar(value), cv::LINE_8, 8);
  }
  // The front faces of a convex solid (faces as corner cycles in W).
  void solid(const Mat34& P, const Vec3& eye, const std::vector<std::vector<Vec3>>& faces,
             const std::vector<double>& values) {
    Vec3 centre = Vec3::Zero();
    int n = 0;
    for (const auto& f : faces)
      for (const Vec3& v : f) centre += v, ++n;
    centre /= n;
    for (size_t k = 0; k < faces.size(); ++k) {
      if (!front_facing(faces[k], centre, eye)) continue;
      std::vector<Vec2> px;
      for (const Vec3& v : faces[k]) px.push_back(project(P, v));
      fill(px, values[k % values.size()]);
    }
  }
  cv::Mat image(unsigned seed) const {
    cv::Mat img;
    cv::resize(hi, img, cv::Size(paper::kImageWidth, paper::kImageHeight), 0, 0, cv::INTER_AREA);
    blur_and_noise(img, 0.8, 2.0, seed);
    return img;
  }
};

std::vector<std::vector<Vec3>> box_faces(const BoxSpec& b) {
  const auto c = box_corners(b);
  static const int f[6][4] = {{0, 2, 6, 4}, {1, 3, 7, 5}, {0, 1, 5, 4}, {2, 3, 7, 6}, {0, 1, 3, 2}, {4, 5, 7, 6}};
  std::vector<std::vector<Vec3>> out;
  for (const auto& q : f) out.push_back({c[q[0]], c[q[1]], c[q[2]], c[q[3]]});
  return out;
}

cv::Rect bbox_px(const std::vector<Vec2>& pts, int pad) {
  double x0 = 1e18, y0 = 1e18, x1 = -1e18, y1 = -1e18;
  for (const Vec2& p : pts) x0 = std::min(x0, p.x()), y0 = std::min(y0, p.y()), x1 = std::max(x1, p.x()), y1 = std::max(y1, p.y());
  const int a = static_cast<int>(std::floor(x0)) - pad, b = static_cast<int>(std::floor(y0)) - pad;
  return {a, b, static_cast<int>(std::ceil(x1)) + pad - a, static_cast<int>(std::ceil(y1)) + pad - b};
}

// The operator's rectangle around the middle fifth of edge a → b, padded by 4 px.
RectSpec edge_rect(const Mat34& P, const Vec3& a, const Vec3& b) {
  return RectSpec{bbox_px({project(P, a + 0.4 * (b - a)), project(P, a + 0.6 * (b - a))}, 4), {}, {}};
}

double mesh_volume(const TriangleMesh& m) {
  double v = 0;
  for (const auto& t : m.triangles) v += m.vertices_W[t[0]].dot(m.vertices_W[t[1]].cross(m.vertices_W[t[2]])) / 6;
  return v;
}

const Primitive& only_primitive(const Scene& s) {
  EXPECT_EQ(s.objects.size(), 1u);
  EXPECT_TRUE(s.objects.at(0).ok) << s.objects.at(0).error;
  return s.objects.at(0).primitives.at(0);
}

Scene model(const Stage& st, ObjectSpec object, const cv::Mat img[2]) {
  OperatorScript s;
  s.views.push_back(ViewSpec{"v", {"l.png", "r.png"}});
  object.view = "v";
  s.objects.push_back(std::move(object));
  ViewImages vi;
  vi.image[0] = img[0];
  vi.image[1] = img[1];
  return build_scene(s, {vi}, st.rig);
}

TEST(PrimitivePipeline, APyramidOnASupport) {
  const Stage st;
  const Pose X_WO = st.on_support(0.35, Vec3(0, 0, 0));
  // Low enough (side faces 34° steep, under the cameras' 40°) that all four base corners are seen.
  const double side = 0.030, height = 0.010;
  std::vector<Vec3> base;
  for (const Vec2& c : {Vec2(-1, -1), Vec2(1, -1), Vec2(1, 1), Vec2(-1, 1)})
    base.push_back(X_WO * Vec3(0.5 * side * c.x(), 0.5 * side * c.y(), 0));
  const Vec3 apex = X_WO * Vec3(0, 0, height);
  std::vector<std::vector<Vec3>> faces = {{base[3], base[2], base[1], base[0]}};  // the base, facing down
  for (int k = 0; k < 4; ++k) faces.push_back({base[k], base[(k + 1) % 4], apex});
  ObjectSpec obj{"tent", PrimitiveType::kPyramid, "", "", EdgeOptions{EdgeOperator::kSobel, 15, true}, {}, {}};
  for (int k = 0; k < 4; ++k) obj.vertices.push_back(VertexSpec{std::to_string(k + 1), {}});
  obj.vertices.push_back(VertexSpec{"apex", {}});
  cv::Mat img[2];
  for (int i = 0; i < 2; ++i) {
    Canvas c;
    c.solid(st.P[i], st.eye[i], faces, {90, 120, 160, 200, 230});
    img[i] = c.image(11 + i);
    // Which side faces the camera sees (face k + 1 is base[k] → base[k+1] → apex).
    bool side_visible[4];
    for (int k = 0; k < 4; ++k) side_visible[k] = front_facing(faces[k + 1], X_WO * Vec3(0, 0, height / 4), st.eye[i]);
    for (int k = 0; k < 4; ++k) {
      auto& rects = obj.vertices[k].rects[i];
      // Base edges k → k+1 and k−1 → k are outlines where their side face is seen; the
      // edge up to the apex where either neighbouring side face is.
      if (side_visible[k]) rects.push_back(edge_rect(st.P[i], base[k], base[(k + 1) % 4]));
      if (side_visible[(k + 3) % 4]) rects.push_back(edge_rect(st.P[i], base[k], base[(k + 3) % 4]));
      if (side_visible[k] || side_visible[(k + 3) % 4]) rects.push_back(edge_rect(st.P[i], base[k], apex));
      ASSERT_GE(rects.size(), 2u) << "base vertex " << k << " hidden in image " << i;
      if (side_visible[k] || side_visible[(k + 3) % 4]) obj.vertices[4].rects[i].push_back(edge_rect(st.P[i], apex, base[k]));
    }
  }
  const Scene s = model(st, obj, img);
  const Primitive& p = only_primitive(s);
  const auto& y = std::get<Pyramid>(p.geometry);
  double worst = 0;
  for (int k = 0; k < 4; ++k) worst = std::max(worst, (y.base_W[k] - base[k]).norm());
  std::printf("pyramid: height err %+.3f mm, apex %.3f mm, worst base corner %.3f mm, planarity %.3f mm\n",
              1e3 * (y.height_m - height), 1e3 * (y.apex_W - apex).norm(), 1e3 * worst, 1e3 * y.base_planarity_rms_m);
  EXPECT_NEAR(y.height_m, height, 0.6e-3);
  EXPECT_LT((y.apex_W - apex).norm(), 0.6e-3);
  for (int k = 0; k < 4; ++k) {
    EXPECT_LT((y.base_W[k] - base[k]).norm(), 0.6e-3) << k;
    EXPECT_NEAR((y.base_W[(k + 1) % 4] - y.base_W[k]).norm(), side, 0.6e-3) << k;
  }
  EXPECT_LT(y.base_planarity_rms_m, 0.3e-3);
  const TriangleMesh m = mesh_of(p);
  EXPECT_NEAR(mesh_volume(m), side * side * height / 3, 0.05 * side * side * height / 3);
}

TEST(PrimitivePipeline, AConeOnASupport) {
  const Stage st;
  const Pose X_WO = st.on_support(0.0, Vec3(0, 0, 0));
  const double radius = 0.015, height = 0.030;
  const Vec3 base_c = X_WO.translation(), axis = X_WO.linear().col(2), apex = base_c + height * axis;
  ObjectSpec obj{"cone", PrimitiveType::kCone, "", "", EdgeOptions{EdgeOperator::kSobel, 15, true}, {}, {}};
  obj.ellipses.push_back(EllipseSpec{"base", {}});
  obj.vertices.push_back(VertexSpec{"apex", {}});
  cv::Mat img[2];
  for (int i = 0; i < 2; ++i) {
    // The cone's image: the hull of the apex and the base circle (the base faces the support).
    std::vector<cv::Point2f> pts;
    std::vector<Vec2> rim;
    const Vec2 a_px = project(st.P[i], apex);
    for (int k = 0; k < 720; ++k) {
      const double t = 2 * M_PI * k / 720;
      const Vec2 q = project(st.P[i], X_WO * Vec3(radius * std::cos(t), radius * std::sin(t), 0));
      rim.push_back(q);
      pts.emplace_back(static_cast<float>(q.x()), static_cast<float>(q.y()));
    }
    pts.emplace_back(static_cast<float>(a_px.x()), static_cast<float>(a_px.y()));
    std::vector<cv::Point2f> hull;
    cv::convexHull(pts, hull);
    std::vector<Vec2> poly;
    for (const auto& h : hull) poly.emplace_back(h.x, h.y);
    Canvas c;
    c.fill(poly, 170);
    img[i] = c.image(21 + i);
    // The base's outline is seen on its near half (the far half is behind the cone).
    const Vec3 towards = st.eye[i] - base_c;
    const Vec3 near = (towards - towards.dot(axis) * axis).normalized();
    std::vector<Vec2> arc;
    for (int k = 0; k < 96; ++k) {
      const double t = 2 * M_PI * k / 96;
      const Vec3 r = X_WO.linear() * Vec3(std::cos(t), std::sin(t), 0);
      if (r.dot(near) >= 0.25) arc.push_back(project(st.P[i], base_c + radius * r));
    }
    obj.ellipses[0].rect[i] = RectSpec{bbox_px(arc, 2), {}, {}};
    // The apex: the two outline lines, each tangent to the base's image.
    size_t lo = 0, hi = 0;
    auto bearing = [&](const Vec2& q) { return std::atan2(q.y() - a_px.y(), q.x() - a_px.x()); };
    const double b0 = bearing(rim[0]);
    auto rel = [&](const Vec2& q) { return std::remainder(bearing(q) - b0, 2 * M_PI); };
    for (size_t k = 0; k < rim.size(); ++k) {
      if (rel(rim[k]) < rel(rim[lo])) lo = k;
      if (rel(rim[k]) > rel(rim[hi])) hi = k;
    }
    for (size_t k : {lo, hi}) {
      const Vec2 t = rim[k];
      obj.vertices[0].rects[i].push_back(RectSpec{bbox_px({a_px + 0.4 * (t - a_px), a_px + 0.6 * (t - a_px)}, 4), {}, {}});
    }
  }
  const Scene s = model(st, obj, img);
  const Primitive& p = only_primitive(s);
  const auto& c = std::get<Cone>(p.geometry);
  std::printf("cone: radius err %+.3f mm, height err %+.3f mm, base centre %.3f mm, axis %.3f deg\n",
              1e3 * (c.base_radius_m - radius), 1e3 * (c.height_m - height), 1e3 * (c.X_WO.translation() - base_c).norm(),
              std::acos(std::clamp(c.X_WO.linear().col(2).dot(axis), -1.0, 1.0)) * 180 / M_PI);
  EXPECT_NEAR(c.base_radius_m, radius, 0.6e-3);
  EXPECT_NEAR(c.height_m, height, 0.6e-3);
  EXPECT_LT((c.X_WO.translation() - base_c).norm(), 0.6e-3);
  EXPECT_LT(std::acos(std::clamp(c.X_WO.linear().col(2).dot(axis), -1.0, 1.0)), 2 * M_PI / 180);
  const TriangleMesh m = mesh_of(p, 64);
  const double v = M_PI * radius * radius * height / 3;
  EXPECT_NEAR(mesh_volume(m), v, 0.08 * v);
}

// A table (§2.1.4): a 60 × 40 × 8 mm top on four 6 × 6 × 30 mm legs flush with its
// corners, turned 35° so that one side is seen by both cameras. Every face has its
// own grey, so the boundary between a leg and the top is an edge. The operator marks
// the top's vertices 1 2 3 6 and the front leg's on that side; the other three legs
// are the measured one mirrored, and must land on the true ones.
TEST(PrimitivePipeline, ATableOnASupport) {
  const Stage st;
  const Pose X_WT = st.on_support(0.6, Vec3(0, 0, 0));  // table frame: x side, y towards the cameras, z up
  const Vec3 L = X_WT.linear().col(0), F = X_WT.linear().col(1), U = X_WT.linear().col(2);
  const Vec3 top_size(0.060, 0.040, 0.008), leg_size(0.006, 0.006, 0.030);
  // Box frames with axes (L, −F, −U): the figure's vertices 1 2 3 6 are then on the
  // faces seen from the front, above and the +L side (the corner hidden from there,
  // back-bottom on −L, is not one of them).
  Mat3 R;
  R << L, -F, -U;
  BoxSpec top;
  top.X_WO.linear() = R;
  top.X_WO.translation() = X_WT.translation() + U * (leg_size.z() + 0.5 * top_size.z());
  top.size_m = Vec3(top_size.x(), top_size.y(), top_size.z());
  std::array<BoxSpec, 4> legs;
  for (int k = 0; k < 4; ++k) {
    const double sx = k & 1 ? 1 : -1, sy = k & 2 ? 1 : -1;
    legs[k].X_WO.linear() = R;
    legs[k].X_WO.translation() = X_WT.translation() + U * (0.5 * leg_size.z()) +
                                 L * sx * 0.5 * (top_size.x() - leg_size.x()) + F * sy * 0.5 * (top_size.y() - leg_size.y());
    legs[k].size_m = Vec3(leg_size.x(), leg_size.y(), leg_size.z());
  }
  const BoxSpec& measured_leg = legs[3];  // +L, front
  ObjectSpec obj{"desk", PrimitiveType::kTable, "", "", EdgeOptions{EdgeOperator::kSobel, 15, true}, {}, {}};
  for (const char* part : {"top ", "leg "})
    for (const char* n : {"1", "2", "3", "6"}) obj.vertices.push_back(VertexSpec{std::string(part) + n, {}});
  const int fig[4] = {0, 1, 3, 5};  // figure vertices 1, 2, 3, 6 as box corner indices (bits x, y, z)
  cv::Mat img[2];
  for (int i = 0; i < 2; ++i) {
    Canvas c;
    std::vector<int> order = {0, 1, 2, 3};
    std::sort(order.begin(), order.end(), [&](int a, int b) {
      return (legs[a].X_WO.translation() - st.eye[i]).norm() > (legs[b].X_WO.translation() - st.eye[i]).norm();
    });
    for (int k : order) c.solid(st.P[i], st.eye[i], box_faces(legs[k]), {105, 125, 95, 115, 60, 80});
    c.solid(st.P[i], st.eye[i], box_faces(top), {150, 195, 170, 215, 235, 140});
    img[i] = c.image(31 + i);
    // Rectangles around the middle of each edge at the vertex that a seen face borders;
    // a leg's top face (its −z face, under the table top) is never seen.
    for (int part = 0; part < 2; ++part) {
      const BoxSpec& b = part ? measured_leg : top;
      const auto corners = box_corners(b);
      const auto faces = box_faces(b);
      auto seen = [&](int axis, int side) {
        if (part == 1 && axis == 2 && side == 0) return false;
        return front_facing(faces[2 * axis + side], b.X_WO.translation(), st.eye[i]);
      };
      for (int v = 0; v < 4; ++v) {
        auto& rects = obj.vertices[4 * part + v].rects[i];
        const int a = fig[v];
        for (int axis = 0; axis < 3; ++axis) {
          bool vis = false;
          for (int other = 0; other < 3; ++other)
            if (other != axis) vis = vis || seen(other, (a >> other) & 1);
          if (vis) rects.push_back(edge_rect(st.P[i], corners[a], corners[a ^ (1 << axis)]));
        }
        ASSERT_GE(rects.size(), 2u) << obj.vertices[4 * part + v].name << " hidden in image " << i;
      }
    }
  }
  const Scene s = model(st, obj, img);
  ASSERT_EQ(s.objects.size(), 1u);
  ASSERT_TRUE(s.objects[0].ok) << s.objects[0].error;
  const auto& prims = s.objects[0].primitives;
  ASSERT_EQ(prims.size(), 5u);  // the top and four legs
  const auto& t = std::get<Cuboid>(prims[0].geometry);
  double worst_leg = 0;
  for (int k = 1; k < 5; ++k) {
    const auto& l = std::get<Cuboid>(prims[k].geometry);
    double nearest = 1e9;
    for (const BoxSpec& g : legs) nearest = std::min(nearest, (l.X_WO.translation() - g.X_WO.translation()).norm());
    worst_leg = std::max(worst_leg, nearest);
    EXPECT_LT((l.size_m - leg_size).cwiseAbs().maxCoeff(), 0.6e-3) << prims[k].name;
  }
  const double top_rot = rotation_angle_between(t.X_WO, top.X_WO);
  std::printf("table: top size err %.3f mm, top centre %.3f mm, top rotation %.3f deg, measured leg centre %.3f mm, "
              "worst mirrored leg %.3f mm\n",
              1e3 * (t.size_m - top_size).cwiseAbs().maxCoeff(), 1e3 * (t.X_WO.translation() - top.X_WO.translation()).norm(),
              top_rot * 180 / M_PI,
              1e3 * (std::get<Cuboid>(prims[1].geometry).X_WO.translation() - measured_leg.X_WO.translation()).norm(),
              1e3 * worst_leg);
  EXPECT_LT((t.size_m - top_size).cwiseAbs().maxCoeff(), 0.6e-3);
  EXPECT_LT((t.X_WO.translation() - top.X_WO.translation()).norm(), 0.6e-3);
  // The top is 8 mm thick: its height edge (2 → 6) is short, so its axes tilt by up to
  // 2° (the cuboid's own bound in modelling_pipeline_test).
  EXPECT_LT(top_rot, 2.0 * M_PI / 180);
  // A mirrored leg moves by twice the top's centre error across each symmetry plane
  // and by twice the plane's tilt times the leg's 27 mm lever: about 2·0.45 mm +
  // 2·0.027 m·0.023 rad ≈ 2.1 mm for the diagonal leg at the errors measured here.
  EXPECT_LT(worst_leg, 2.5e-3);
  double volume = 0;
  for (const Primitive& p : prims) volume += mesh_volume(mesh_of(p));
  const double v = top_size.prod() + 4 * leg_size.prod();
  EXPECT_NEAR(volume, v, 0.05 * v);
}

}  // namespace
}  // namespace vgrasp::stereo
