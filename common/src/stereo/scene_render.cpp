#include "vgrasp/stereo/scene_render.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>

#include "vgrasp/stereo/synthetic_render.hpp"

namespace vgrasp::stereo {
namespace {

// Mesh building blocks in a local frame, then mapped by X.
struct MeshBuilder {
  TriangleMesh m;
  int add(const Vec3& p) {
    m.vertices_W.push_back(p);
    return static_cast<int>(m.vertices_W.size()) - 1;
  }
  void tri(int a, int b, int c) { m.triangles.push_back({a, b, c}); }
  void quad(int a, int b, int c, int d) {
    tri(a, b, c);
    tri(a, c, d);
  }
  // Box of half sizes h centred at X.
  void box(const Pose& X, const Vec3& h) {
    int v[8];
    for (int i = 0; i < 8; ++i)
      v[i] = add(X * Vec3((i & 1 ? 1 : -1) * h.x(), (i & 2 ? 1 : -1) * h.y(), (i & 4 ? 1 : -1) * h.z()));
    quad(v[0], v[2], v[3], v[1]);  // −z
    quad(v[4], v[5], v[7], v[6]);  // +z
    quad(v[0], v[1], v[5], v[4]);  // −y
    quad(v[2], v[6], v[7], v[3]);  // +y
    quad(v[0], v[4], v[6], v[2]);  // −x
    quad(v[1], v[3], v[7], v[5]);  // +x
  }
  // Frustum along local z from z0 (radius r0) to z1 (radius r1), capped; r1 = 0 is a
  // cone with one apex vertex.
  void frustum(const Pose& X, double r0, double r1, double z0, double z1, int n) {
    std::vector<int> lo(n), hi(n);
    const int apex = r1 > 0 ? -1 : add(X * Vec3(0, 0, z1));
    for (int k = 0; k < n; ++k) {
      const double a = 2 * M_PI * k / n, c = std::cos(a), s = std::sin(a);
      lo[k] = add(X * Vec3(r0 * c, r0 * s, z0));
      hi[k] = r1 > 0 ? add(X * Vec3(r1 * c, r1 * s, z1)) : apex;
    }
    const int cb = add(X * Vec3(0, 0, z0)), ct = r1 > 0 ? add(X * Vec3(0, 0, z1)) : -1;
    for (int k = 0; k < n; ++k) {
      const int j = (k + 1) % n;
      if (r1 > 0) quad(lo[k], lo[j], hi[j], hi[k]);
      else tri(lo[k], lo[j], apex);
      tri(cb, lo[j], lo[k]);
      if (r1 > 0) tri(ct, hi[k], hi[j]);
    }
  }
  // UV sphere: one vertex at each pole with a triangle fan, quads between the rings
  // (no zero-area triangles at the poles).
  void sphere(const Pose& X, double r, int n) {
    const int rings = std::max(4, n / 2);
    const int north = add(X * Vec3(0, 0, r)), south = add(X * Vec3(0, 0, -r));
    std::vector<std::vector<int>> idx(rings + 1, std::vector<int>(n));
    for (int i = 1; i < rings; ++i) {
      const double th = M_PI * i / rings;
      for (int k = 0; k < n; ++k) {
        const double ph = 2 * M_PI * k / n;
        idx[i][k] = add(X * Vec3(r * std::sin(th) * std::cos(ph), r * std::sin(th) * std::sin(ph), r * std::cos(th)));
      }
    }
    for (int k = 0; k < n; ++k) {
      const int j = (k + 1) % n;
      tri(north, idx[1][k], idx[1][j]);
      tri(south, idx[rings - 1][j], idx[rings - 1][k]);
      for (int i = 1; i + 1 < rings; ++i) quad(idx[i][k], idx[i + 1][k], idx[i + 1][j], idx[i][j]);
    }
  }
};

Pose pose_of(const Mat3& R, const Vec3& t) {
  Pose X = Pose::Identity();
  X.linear() = R;
  X.translation() = t;
  return X;
}

}  // namespace

cv::Scalar object_colour(size_t k) {
  static const cv::Scalar kPalette[] = {{60, 180, 255}, {255, 160, 40},  {80, 220, 80},
                                        {220, 80, 220}, {40, 220, 220}, {200, 120, 80},
                                        {120, 120, 255}, {180, 255, 120}};
  return kPalette[k % (sizeof(kPalette) / sizeof(kPalette[0]))];
}

TriangleMesh mesh_of(const Primitive& p, int segments) {
  MeshBuilder b;
  b.m.name = p.name;
  const int n = std::max(8, segments);
  std::visit(
      [&](const auto& g) {
        using T = std::decay_t<decltype(g)>;
        if constexpr (std::is_same_v<T, Cuboid>) {
          b.box(g.X_WO, 0.5 * g.size_m);
        } else if constexpr (std::is_same_v<T, Sphere>) {
          b.sphere(g.X_WO, g.radius_m, n);
        } else if constexpr (std::is_same_v<T, Cylinder>) {
          b.frustum(g.X_WO, g.radius_m, g.radius_m, -0.5 * g.height_m, 0.5 * g.height_m, n);
        } else if constexpr (std::is_same_v<T, Cone>) {
          b.frustum(g.X_WO, g.base_radius_m, 0.0, 0.0, g.height_m, n);
        } else if constexpr (std::is_same_v<T, Pyramid>) {
          std::vector<int> idx;
          Vec3 inside = g.apex_W;
          for (const Vec3& v : g.base_W) {
            idx.push_back(b.add(v));
            inside += v;
          }
          inside /= static_cast<double>(g.base_W.size() + 1);
          const int apex = b.add(g.apex_W);
          // Outward orientation: the normal points away from an interior point.
          auto oriented = [&](int i, int j, int k) {
            const Vec3& a = b.m.vertices_W[i];
            const Vec3 nrm = (b.m.vertices_W[j] - a).cross(b.m.vertices_W[k] - a);
            const Vec3 mid = (a + b.m.vertices_W[j] + b.m.vertices_W[k]) / 3;
            if (nrm.dot(mid - inside) >= 0) b.tri(i, j, k);
            else b.tri(i, k, j);
          };
          const int nb = static_cast<int>(idx.size());
          for (int k = 0; k < nb; ++k) oriented(idx[k], idx[(k + 1) % nb], apex);
          for (int k = 1; k + 1 < nb; ++k) oriented(idx[0], idx[k], idx[k + 1]);
        } else if constexpr (std::is_same_v<T, PlanarRect>) {
          const double w = 0.5 * g.width_m, h = 0.5 * g.height_m;
          const int a = b.add(g.X_WO * Vec3(-w, -h, 0)), c = b.add(g.X_WO * Vec3(w, -h, 0)),
                    d = b.add(g.X_WO * Vec3(w, h, 0)), e = b.add(g.X_WO * Vec3(-w, h, 0));
          b.quad(a, c, d, e);  // one face, normal +z of the rectangle; viewers draw both sides
        }
      },
      p.geometry);
  return b.m;
}

std::vector<TriangleMesh> scene_meshes(const Scene& scene, int segments) {
  std::vector<TriangleMesh> out;
  for (size_t k = 0; k < scene.objects.size(); ++k) {
    const ObjectResult& o = scene.objects[k];
    if (!o.ok) continue;
    const cv::Scalar c = object_colour(k);
    for (const Primitive& p : o.primitives) {
      TriangleMesh m = mesh_of(p, segments);
      m.rgb = {c[2] / 255.0, c[1] / 255.0, c[0] / 255.0};
      out.push_back(std::move(m));
    }
  }
  return out;
}

std::vector<TriangleMesh> robot_meshes(const Pose& X_WR, double s) {
  std::vector<TriangleMesh> out;
  auto part = [&](const std::string& name, std::array<double, 3> rgb, auto&& build) {
    MeshBuilder b;
    b.m.name = name;
    b.m.rgb = rgb;
    build(b);
    out.push_back(std::move(b.m));
  };
  const Mat3 I = Mat3::Identity();
  // Base 0.5 × 0.36 × 0.16 m, on wheels of radius 0.08 m.
  part("robot/base", {0.35, 0.38, 0.42}, [&](MeshBuilder& b) {
    b.box(X_WR * pose_of(I, s * Vec3(0, 0, 0.16)), s * Vec3(0.25, 0.18, 0.08));
  });
  part("robot/wheels", {0.1, 0.1, 0.1}, [&](MeshBuilder& b) {
    const Mat3 R = Eigen::AngleAxisd(M_PI / 2, Vec3::UnitX()).toRotationMatrix();
    for (int i = 0; i < 4; ++i) {
      const Vec3 c = s * Vec3(i & 1 ? 0.17 : -0.17, i & 2 ? 0.2 : -0.2, 0.08);
      b.frustum(X_WR * pose_of(R, c), s * 0.08, s * 0.08, -s * 0.025, s * 0.025, 20);
    }
  });
  // Manipulator: turret, upper arm pitched up 40°, forearm down, gripper.
  part("robot/arm", {0.85, 0.55, 0.15}, [&](MeshBuilder& b) {
    const Vec3 shoulder = s * Vec3(0.12, 0, 0.30);
    b.frustum(X_WR * pose_of(I, s * Vec3(0.12, 0, 0.24)), s * 0.05, s * 0.05, 0, s * 0.06, 20);
    const Mat3 R1 = Eigen::AngleAxisd(M_PI / 2 - 0.7, Vec3::UnitY()).toRotationMatrix();
    b.frustum(X_WR * pose_of(R1, shoulder), s * 0.03, s * 0.03, 0, s * 0.3, 16);
    const Vec3 elbow = shoulder + R1 * Vec3(0, 0, s * 0.3);
    const Mat3 R2 = Eigen::AngleAxisd(M_PI / 2 + 0.5, Vec3::UnitY()).toRotationMatrix();
    b.frustum(X_WR * pose_of(R2, elbow), s * 0.025, s * 0.025, 0, s * 0.25, 16);
    const Vec3 wrist = elbow + R2 * Vec3(0, 0, s * 0.25);
    b.box(X_WR * pose_of(R2, wrist + R2 * Vec3(0, 0, s * 0.02)), s * Vec3(0.02, 0.05, 0.02));
    for (int f = -1; f <= 1; f += 2)
      b.box(X_WR * pose_of(R2, wrist + R2 * Vec3(0, f * s * 0.04, s * 0.06)), s * Vec3(0.01, 0.008, 0.035));
  });
  // Stereo head on a mast.
  part("robot/head", {0.2, 0.25, 0.6}, [&](MeshBuilder& b) {
    b.frustum(X_WR * pose_of(I, s * Vec3(-0.15, 0, 0.24)), s * 0.02, s * 0.02, 0, s * 0.4, 12);
    b.box(X_WR * pose_of(I, s * Vec3(-0.13, 0, 0.67)), s * Vec3(0.04, 0.15, 0.03));
  });
  return out;
}

ViewCamera look_at(const Vec3& eye, const Vec3& target, const Vec3& up, double hfov, int w, int h) {
  ViewCamera c;
  c.width = w;
  c.height = h;
  const double f = 0.5 * w / std::tan(0.5 * hfov);
  c.K << f, 0, 0.5 * (w - 1), 0, f, 0.5 * (h - 1), 0, 0, 1;
  Vec3 z = (target - eye).normalized();
  Vec3 x = z.cross(up);
  if (x.norm() < 1e-9) x = z.unitOrthogonal();
  x.normalize();
  const Vec3 y = z.cross(x);
  Mat3 R;
  R.col(0) = x;
  R.col(1) = y;
  R.col(2) = z;
  c.X_WC = pose_of(R, eye);
  return c;
}

Vec3 scene_up_from_cameras(const StereoRig& rig) {
  return -decompose(rig.left.P).R_CW.row(1).transpose().normalized();
}

cv::Mat render_view(const std::vector<TriangleMesh>& meshes, const ViewCamera& cam, double grid_m,
                    const Pose& X_W_floor) {
  cv::Mat img(cam.height, cam.width, CV_8UC3, cv::Scalar(235, 228, 220));
  cv::Mat zbuf(cam.height, cam.width, CV_64F, cv::Scalar(std::numeric_limits<double>::infinity()));
  const Pose X_CW = cam.X_WC.inverse();
  const Vec3 light_C = Vec3(-0.4, -0.6, -1.0).normalized();  // towards the light, camera frame
  constexpr double kNear = 1e-3;
  auto raster = [&](const Vec3 p_C[3], const cv::Vec3b& colour) {
    for (int i = 0; i < 3; ++i)
      if (p_C[i].z() < kNear) return;  // simple near-plane cull
    Vec2 q[3];
    for (int i = 0; i < 3; ++i) q[i] = (cam.K * p_C[i]).hnormalized();
    const double area = (q[1] - q[0]).x() * (q[2] - q[0]).y() - (q[1] - q[0]).y() * (q[2] - q[0]).x();
    if (std::abs(area) < 1e-12) return;
    const int x0 = std::max(0, static_cast<int>(std::floor(std::min({q[0].x(), q[1].x(), q[2].x()}))));
    const int x1 = std::min(cam.width - 1, static_cast<int>(std::ceil(std::max({q[0].x(), q[1].x(), q[2].x()}))));
    const int y0 = std::max(0, static_cast<int>(std::floor(std::min({q[0].y(), q[1].y(), q[2].y()}))));
    const int y1 = std::min(cam.height - 1, static_cast<int>(std::ceil(std::max({q[0].y(), q[1].y(), q[2].y()}))));
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const Vec2 p(x, y);
        auto edge = [&](const Vec2& a, const Vec2& b) {
          return ((b - a).x() * (p - a).y() - (b - a).y() * (p - a).x()) / area;
        };
        const double w0 = edge(q[1], q[2]), w1 = edge(q[2], q[0]), w2 = edge(q[0], q[1]);
        if (w0 < 0 || w1 < 0 || w2 < 0) continue;
        // Perspective-correct depth: interpolate 1/z.
        const double inv_z = w0 / p_C[0].z() + w1 / p_C[1].z() + w2 / p_C[2].z();
        const double z = 1.0 / inv_z;
        double& zb = zbuf.at<double>(y, x);
        if (z >= zb) continue;
        zb = z;
        img.at<cv::Vec3b>(y, x) = colour;
      }
  };
  if (grid_m > 0) {
    // Floor tiles in a checker of two greys, 20 × 20 tiles around the origin.
    for (int i = -10; i < 10; ++i)
      for (int j = -10; j < 10; ++j) {
        const Vec3 a = X_W_floor * Vec3(i * grid_m, j * grid_m, 0), b = X_W_floor * Vec3((i + 1) * grid_m, j * grid_m, 0),
                   c = X_W_floor * Vec3((i + 1) * grid_m, (j + 1) * grid_m, 0), d = X_W_floor * Vec3(i * grid_m, (j + 1) * grid_m, 0);
        const cv::Vec3b col = ((i + j) & 1) ? cv::Vec3b(190, 190, 190) : cv::Vec3b(160, 160, 160);
        const Vec3 t1[3] = {X_CW * a, X_CW * b, X_CW * c}, t2[3] = {X_CW * a, X_CW * c, X_CW * d};
        raster(t1, col);
        raster(t2, col);
      }
  }
  for (const TriangleMesh& m : meshes)
    for (const auto& t : m.triangles) {
      const Vec3 p_C[3] = {X_CW * m.vertices_W[t[0]], X_CW * m.vertices_W[t[1]], X_CW * m.vertices_W[t[2]]};
      Vec3 n = (p_C[1] - p_C[0]).cross(p_C[2] - p_C[0]);
      if (n.norm() < 1e-15) continue;
      n.normalize();
      if (n.dot(p_C[0]) > 0) n = -n;  // shade the side we see
      const double shade = 0.35 + 0.65 * std::max(0.0, n.dot(light_C));
      const cv::Vec3b col(cv::saturate_cast<uchar>(255 * m.rgb[2] * shade),
                          cv::saturate_cast<uchar>(255 * m.rgb[1] * shade),
                          cv::saturate_cast<uchar>(255 * m.rgb[0] * shade));
      raster(p_C, col);
    }
  return img;
}

namespace {


std::vector<Vec3> circle_points_for_overlay(const Pose& X, double radius, int n = 72) {
  std::vector<Vec3> c;
  for (int k = 0; k <= n; ++k) {
    const double a = 2 * M_PI * k / n;
    c.push_back(X * Vec3(radius * std::cos(a), radius * std::sin(a), 0));
  }
  return c;
}

void polyline_px(cv::Mat& img, const std::vector<Vec2>& pts, const cv::Scalar& c, int thickness) {
  constexpr int kShift = 4;  // sub-pixel drawing
  for (size_t i = 1; i < pts.size(); ++i)
    cv::line(img, cv::Point(cvRound(pts[i - 1].x() * 16), cvRound(pts[i - 1].y() * 16)),
             cv::Point(cvRound(pts[i].x() * 16), cvRound(pts[i].y() * 16)), c, thickness, cv::LINE_AA, kShift);
}

}  // namespace

cv::Mat draw_overlay(const cv::Mat& gray, int image_index, const std::vector<ObjectResult>& objects,
                     const StereoRig& rig) {
  cv::Mat img;
  if (gray.channels() == 1) cv::cvtColor(gray, img, cv::COLOR_GRAY2BGR);
  else img = gray.clone();
  const Mat34& P = rig.camera(image_index).P;
  const Pose X_WC = decompose(P).X_WC;
  for (size_t k = 0; k < objects.size(); ++k) {
    const ObjectResult& o = objects[k];
    const cv::Scalar colour = object_colour(k);
    for (const FeatureTrace& t : o.features) {
      if (t.image != image_index) continue;
      const bool ok = t.status == FeatureStatus::kOk;
      cv::rectangle(img, t.rect, ok ? cv::Scalar(0, 200, 0) : cv::Scalar(0, 0, 255), 1);
      for (const Vec2& p : t.edge_points_px)
        if (p.x() >= 0 && p.y() >= 0 && p.x() < img.cols && p.y() < img.rows)
          img.at<cv::Vec3b>(cvRound(p.y()), cvRound(p.x())) = cv::Vec3b(0, 255, 255);
      if (t.line) {  // fitted in ideal pixels: drawn through the distortion, so it follows the edge
        const double half = 0.75 * std::hypot(t.rect.width, t.rect.height);
        std::vector<Vec2> px;
        for (int k = -8; k <= 8; ++k)
          px.push_back(to_measured_pixel(rig, image_index, t.line->point + t.line->direction * (half * k / 8.0)));
        polyline_px(img, px, cv::Scalar(255, 255, 0), 1);
      }
      if (t.ellipse) {  // in ideal pixels too
        const Ellipse2& e = *t.ellipse;
        const Vec2 ax(std::cos(e.angle), std::sin(e.angle)), ay(-ax.y(), ax.x());
        std::vector<Vec2> px;
        for (int k = 0; k <= 72; ++k) {
          const double a = 2 * M_PI * k / 72;
          px.push_back(to_measured_pixel(rig, image_index, e.centre + e.a * std::cos(a) * ax + e.b * std::sin(a) * ay));
        }
        polyline_px(img, px, cv::Scalar(255, 255, 0), 1);
      }
      if (!ok)
        cv::putText(img, t.label + ": " + t.reason, cv::Point(t.rect.x, std::max(12, t.rect.y - 3)),
                    cv::FONT_HERSHEY_SIMPLEX, 0.35, cv::Scalar(0, 0, 255), 1, cv::LINE_AA);
    }
    if (!o.ok) continue;
    // The model re-projected (ideal → measured pixels), then the vertices.
    for (const Primitive& p : o.primitives) {
      std::vector<std::vector<Vec3>> lines = wireframe(p);
      if (const Sphere* s = std::get_if<Sphere>(&p.geometry)) {
        // A sphere is verified by its silhouette: the circle of tangency seen from this camera.
        const Vec3 d = s->centre_W() - X_WC.translation();
        const double dist = d.norm(), r = s->radius_m;
        if (dist > r) {
          Pose X = Pose::Identity();
          const Vec3 z = d / dist;
          Mat3 R;
          R.col(2) = z;
          R.col(0) = z.unitOrthogonal();
          R.col(1) = z.cross(R.col(0));
          X.linear() = R;
          X.translation() = s->centre_W() - z * (r * r / dist);
          lines = {circle_points_for_overlay(X, r * std::sqrt(1 - r * r / (dist * dist)))};
        }
      }
      for (const auto& l : lines) {
        std::vector<Vec2> px;
        for (const Vec3& q : l) {
          if (depth_in_camera(P, q) <= 0) continue;
          px.push_back(to_measured_pixel(rig, image_index, project(P, q)));
        }
        polyline_px(img, px, colour, 1);
      }
    }
    for (const MeasuredPoint& m : o.points) {
      const Vec2 u = m.uv_px[image_index];
      cv::drawMarker(img, cv::Point(cvRound(u.x()), cvRound(u.y())), cv::Scalar(0, 0, 255), cv::MARKER_CROSS, 9, 1);
    }
    if (!o.points.empty()) {
      const Vec2 u = o.points.front().uv_px[image_index];
      cv::putText(img, o.name, cv::Point(cvRound(u.x()) + 6, cvRound(u.y()) - 6), cv::FONT_HERSHEY_SIMPLEX, 0.4,
                  colour, 1, cv::LINE_AA);
    }
  }
  return img;
}

}  // namespace vgrasp::stereo
