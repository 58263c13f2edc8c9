#include "vgrasp/experiments/example_scene.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>

#include "vgrasp/experiments/paper_constants.hpp"
#include "vgrasp/vision/projection.hpp"

namespace vgrasp::stereo {
namespace {

constexpr int kPad = 4;  // px around each operator rectangle

Pose pose_of(const Mat3& R, const Vec3& t) {
  Pose X = Pose::Identity();
  X.linear() = R;
  X.translation() = t;
  return X;
}

Eigen::Matrix4d as_matrix(const Pose& X) { return X.matrix(); }

cv::Rect bbox_px(const std::vector<Vec2>& pts, int pad) {
  double x0 = 1e18, y0 = 1e18, x1 = -1e18, y1 = -1e18;
  for (const Vec2& p : pts) {
    x0 = std::min(x0, p.x());
    y0 = std::min(y0, p.y());
    x1 = std::max(x1, p.x());
    y1 = std::max(y1, p.y());
  }
  const int ix0 = static_cast<int>(std::floor(x0)) - pad, iy0 = static_cast<int>(std::floor(y0)) - pad;
  const int ix1 = static_cast<int>(std::ceil(x1)) + pad, iy1 = static_cast<int>(std::ceil(y1)) + pad;
  return {ix0, iy0, ix1 - ix0, iy1 - iy0};
}

StereoRig opencv_rig() {
  vision::CameraIntrinsics L = vision::default_synthetic_camera(), R = L;
  R.cx = 322.0;
  R.cy = 238.0;
  R.fx = 603.0;
  R.fy = 602.0;
  R.distortion = {-0.10, 0.06, -0.0004, 0.0002, 0.0};
  // Right camera 12 cm to the right, toed in by 12° about y (axes cross ≈ 0.56 m
  // ahead): p_R = R·p_L + T.
  const Mat3 R_RL = Eigen::AngleAxisd(12.0 * M_PI / 180, Vec3::UnitY()).toRotationMatrix();
  const Vec3 c_R_in_L(0.12, 0, 0);
  return rig_from_opencv(L, R, R_RL, -R_RL * c_R_in_L);
}

StereoRig paper_rig() {
  StereoRig rig;
  rig.left.P = paper::H_L_m();
  rig.right.P = paper::H_R_m();
  rig.width = paper::kImageWidth;
  rig.height = paper::kImageHeight;
  rig.world_frame = "calibration_plate";
  return rig;
}

// Distorted image D from the ideal image I: D(u_d) = I(ideal(u_d)).
cv::Mat apply_distortion(const cv::Mat& ideal, const StereoRig& rig, int i) {
  const StereoCamera& c = rig.camera(i);
  if (!c.intrinsics || c.intrinsics->distortion.empty()) return ideal;
  cv::Mat mx(ideal.size(), CV_32F), my(ideal.size(), CV_32F);
  for (int y = 0; y < ideal.rows; ++y)
    for (int x = 0; x < ideal.cols; ++x) {
      const Vec2 u = to_ideal_pixel(rig, i, Vec2(x, y));
      mx.at<float>(y, x) = static_cast<float>(u.x());
      my.at<float>(y, x) = static_cast<float>(u.y());
    }
  cv::Mat out;
  cv::remap(ideal, out, mx, my, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  return out;
}

struct Drawn {
  double depth;
  int kind;  // 0 box, 1 sphere, 2 cylinder, 3 support
};

}  // namespace

Mat34 camera_in_view(const StereoRig& rig, int i, const Pose& X_W_view) {
  return rig.camera(i).P * as_matrix(X_W_view.inverse());
}

ExampleScene make_example_scene(const ExampleOptions& opt) {
  ExampleScene ex;
  ex.rig = opt.rig == ExampleRig::kPaper ? paper_rig() : opencv_rig();
  const StereoRig& rig = ex.rig;
  const double s = opt.rig == ExampleRig::kPaper ? 1.0 : 5.0;  // object scale
  const CameraDecomposition dL = decompose(rig.left.P), dR = decompose(rig.right.P);
  const auto cross = paper::optical_axes_crossing(rig.left.P, rig.right.P);
  const Vec3 c = cross.p_W;
  // Scene frame F at c: cameras look down at it by 35°; y_F horizontal away from them.
  const Vec3 view = (dL.optical_axis_W() + dR.optical_axis_W()).normalized();
  const Vec3 cam_down = (dL.R_CW.row(1).transpose() + dR.R_CW.row(1).transpose()).normalized();
  const double tilt = 35.0 * M_PI / 180;
  const Vec3 up = (-std::cos(tilt) * cam_down - std::sin(tilt) * view).normalized();
  // x_F: image right, horizontal; y_F: away from the cameras.
  const Vec3 cam_right = (dL.R_CW.row(0).transpose() + dR.R_CW.row(0).transpose()).normalized();
  const Vec3 x_F = (cam_right - cam_right.dot(up) * up).normalized();
  const Vec3 y_F = up.cross(x_F);
  Mat3 R_WF;
  R_WF << x_F, y_F, up;
  const Pose X_WF = pose_of(R_WF, c - up * 0.012 * s);  // the support plane a little below c
  ExampleTruth& t = ex.truth;
  t.up_W = up;
  t.box.size_m = Vec3(0.024, 0.018, 0.014) * s;
  // Upside down (box z along −up), so that vertices 1, 2, 3 are on the top face
  // (always visible from above) and 6 is below 2, on the side facing the cameras.
  t.box.X_WO = X_WF * pose_of((Eigen::AngleAxisd(-2.2, Vec3::UnitZ()) * Eigen::AngleAxisd(M_PI, Vec3::UnitX())).toRotationMatrix(),
                              Vec3(-0.024, 0.0, 0.007) * s);
  t.sphere_radius_m = opt.rig == ExampleRig::kPaper ? paper::kSphereRadius_m * 0.5 : 0.010 * s;
  t.sphere_centre_W = X_WF * (Vec3(0.030, -0.012, 0) * s + Vec3(0, 0, t.sphere_radius_m));
  t.cylinder_radius_m = 0.0065 * s;
  t.cylinder_height_m = 0.016 * s;
  t.cylinder_base_W = X_WF * (Vec3(0.012, 0.030, 0) * s);
  t.cylinder_axis_W = up;
  // Views 2, 3: the rig turned about the vertical through c (the scene turns the other way).
  auto turned = [&](double angle) {
    Pose turn = Pose::Identity(), back = Pose::Identity();
    turn.translation() = c;
    back.translation() = -c;
    return Pose(turn * pose_of(Eigen::AngleAxisd(angle, up).toRotationMatrix(), Vec3::Zero()) * back).inverse();
  };
  t.X_W_view2 = turned(opt.view2_rotation_rad);
  t.X_W_view3 = turned(opt.view3_rotation_rad);

  OperatorScript& sc = ex.script;
  sc.scene = opt.rig == ExampleRig::kPaper ? "paper_rig_example" : "opencv_rig_example";
  sc.calibration = "stereo_calibration.yaml";
  sc.registration = RegistrationChoice::kCayley;
  const int n_views = !opt.two_views ? 1 : opt.view3_rotation_rad != 0 ? 3 : 2;
  const char* view_names[3] = {"front", "turned", "turned_more"};
  const auto corners = box_corners(t.box);  // bit index (x, y, z)
  const int fig[4] = {0, 1, 3, 5};          // figure vertices 1, 2, 3, 6
  const char* fig_names[4] = {"1", "2", "3", "6"};
  const Vec3 cyl_top = t.cylinder_base_W + t.cylinder_axis_W * t.cylinder_height_m;

  for (int v = 0; v < n_views; ++v) {
    const Pose X_W_view = v == 0 ? Pose::Identity() : v == 1 ? t.X_W_view2 : t.X_W_view3;
    ViewSpec vs;
    vs.name = view_names[v];
    vs.image[0] = std::string(vs.name) + "_left.png";
    vs.image[1] = std::string(vs.name) + "_right.png";
    sc.views.push_back(vs);
    ObjectSpec box{"box", PrimitiveType::kCuboid, "", vs.name, EdgeOptions{opt.op, opt.threshold, true}, {}, {}};
    ObjectSpec ball{"ball", PrimitiveType::kSphere, "", vs.name, box.edges, {}, {}};
    ObjectSpec can{"can", PrimitiveType::kCylinder, "", vs.name, box.edges, {}, {}};
    for (int k = 0; k < 4; ++k) box.vertices.push_back(VertexSpec{fig_names[k], {}});
    ball.ellipses.push_back(EllipseSpec{"outline", {}});
    can.ellipses.push_back(EllipseSpec{"base", {}});
    can.ellipses.push_back(EllipseSpec{"top", {}});
    ViewImages images;
    for (int i = 0; i < 2; ++i) {
      const Mat34 P = camera_in_view(rig, i, X_W_view);
      const Vec3 eye = X_W_view * decompose(rig.camera(i).P).p_WC;  // camera centre in W
      cv::Mat img(rig.height, rig.width, CV_8U, cv::Scalar(40));
      // The support: a large quad on the plane, lighter than the background.
      {
        std::vector<Vec2> q;
        for (int k = 0; k < 4; ++k)
          q.push_back(project(P, X_WF * (Vec3((k == 1 || k == 2) ? 0.09 : -0.09, k >= 2 ? 0.09 : -0.06, 0) * s)));
        fill_polygon_aa(img, q, 75);
      }
      // Painter's order: farthest first.
      std::vector<Drawn> order = {{(t.box.X_WO.translation() - eye).norm(), 0},
                                  {(t.sphere_centre_W - eye).norm(), 1},
                                  {(0.5 * (t.cylinder_base_W + cyl_top) - eye).norm(), 2}};
      std::sort(order.begin(), order.end(), [](const Drawn& a, const Drawn& b) { return a.depth > b.depth; });
      for (const Drawn& d : order) {
        if (d.kind == 0) {
          render_box(img, P, t.box, {120, 160, 205, 140, 230, 185});
        } else if (d.kind == 1) {
          fill_ellipse_aa(img, sphere_image_conic(P, t.sphere_centre_W, t.sphere_radius_m), 215);
        } else {
          std::vector<cv::Point2f> rim;
          for (int k = 0; k < 96; ++k) {
            const double a = 2 * M_PI * k / 96;
            const Vec3 r = t.cylinder_radius_m * (std::cos(a) * x_F + std::sin(a) * y_F);
            for (const Vec3& e : {t.cylinder_base_W, cyl_top}) {
              const Vec2 p = project(P, e + r);
              rim.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
            }
          }
          std::vector<cv::Point2f> hull;
          cv::convexHull(rim, hull);
          std::vector<Vec2> poly;
          for (const auto& h : hull) poly.emplace_back(h.x, h.y);
          fill_polygon_aa(img, poly, 165);
          const bool top_visible = t.cylinder_axis_W.dot(eye - cyl_top) > 0;
          const Vec3 cap = top_visible ? cyl_top : t.cylinder_base_W;
          fill_ellipse_aa(img, circle_image_conic(P, cap, t.cylinder_axis_W, t.cylinder_radius_m), 100);
        }
      }
      blur_and_noise(img, opt.blur_sigma_px, 0.0, 0);
      img = apply_distortion(img, rig, i);
      blur_and_noise(img, 0.0, opt.noise_sigma, opt.seed * 17 + static_cast<unsigned>(v * 2 + i));
      images.image[i] = img;

      // The operator's rectangles (in measured, i.e. distorted, pixels).
      auto measured = [&](const Vec3& p_W) { return to_measured_pixel(rig, i, project(P, p_W)); };
      auto face_visible = [&](int axis, int side) {
        const Vec3 n = t.box.X_WO.linear().col(axis) * (side ? 1.0 : -1.0);
        const Vec3 fc = t.box.X_WO.translation() + 0.5 * t.box.size_m(axis) * n;
        return n.dot(eye - fc) > 0;
      };
      for (int k = 0; k < 4; ++k) {
        const int a = fig[k];
        for (int axis = 0; axis < 3; ++axis) {
          const int b = a ^ (1 << axis);
          bool vis = false;
          for (int other = 0; other < 3; ++other)
            if (other != axis) vis = vis || face_visible(other, (a >> other) & 1);
          if (!vis) continue;
          const Vec3 e0 = corners[a] + 0.4 * (corners[b] - corners[a]), e1 = corners[a] + 0.6 * (corners[b] - corners[a]);
          box.vertices[k].rects[i].push_back(RectSpec{bbox_px({measured(e0), measured(e1)}, kPad), {}, {}});
        }
        if (box.vertices[k].rects[i].size() < 2)
          throw std::logic_error("make_example_scene: box vertex " + std::string(fig_names[k]) + " hidden in view " +
                                 vs.name + (i ? " right" : " left"));
      }
      // The sphere's outline.
      {
        const auto E = ellipse_from_conic(sphere_image_conic(P, t.sphere_centre_W, t.sphere_radius_m));
        std::vector<Vec2> pts;
        for (int k = 0; k < 64; ++k) {
          const double a = 2 * M_PI * k / 64;
          const Vec2 u = E->centre + E->a * std::cos(a) * Vec2(std::cos(E->angle), std::sin(E->angle)) +
                         E->b * std::sin(a) * Vec2(-std::sin(E->angle), std::cos(E->angle));
          pts.push_back(to_measured_pixel(rig, i, u));
        }
        ball.ellipses[0].rect[i] = RectSpec{bbox_px(pts, kPad + 2), {}, {}};
      }
      // The cylinder's ends: the visible cap whole, the other end's near half.
      {
        const bool top_visible = t.cylinder_axis_W.dot(eye - cyl_top) > 0;
        for (int e = 0; e < 2; ++e) {
          const Vec3 centre = e == 0 ? t.cylinder_base_W : cyl_top;
          const bool whole = (e == 1) == top_visible;
          const Vec3 towards = eye - centre;
          const Vec3 near = (towards - towards.dot(up) * up).normalized();
          std::vector<Vec2> pts;
          for (int k = 0; k < 96; ++k) {
            const double a = 2 * M_PI * k / 96;
            const Vec3 r = std::cos(a) * x_F + std::sin(a) * y_F;
            if (!whole && r.dot(near) < 0.25) continue;
            pts.push_back(measured(centre + t.cylinder_radius_m * r));
          }
          can.ellipses[e].rect[i] = RectSpec{bbox_px(pts, whole ? kPad : 2), {}, {}};
        }
      }
    }
    sc.objects.push_back(box);
    sc.objects.push_back(ball);
    sc.objects.push_back(can);
    ex.images.push_back(images);
  }
  sc.known_sizes = {{"box", "length", t.box.size_m.x()}, {"box", "width", t.box.size_m.y()},
                    {"box", "height", t.box.size_m.z()}, {"ball", "radius", t.sphere_radius_m},
                    {"can", "radius", t.cylinder_radius_m}, {"can", "height", t.cylinder_height_m}};
  return ex;
}

}  // namespace vgrasp::stereo
