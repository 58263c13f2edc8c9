#include "vgrasp/proto/convert.hpp"

#include <cmath>
#include <cstdio>
#include <set>
#include <sstream>

#include "vgrasp/vision/pose_lm.hpp"

namespace vgrasp::proto {

void to_proto(const Pose& X, v1::Pose& out) {
  const Eigen::Quaterniond q(X.linear());
  auto* t = out.mutable_translation_m();
  t->set_x(X.translation().x());
  t->set_y(X.translation().y());
  t->set_z(X.translation().z());
  auto* r = out.mutable_rotation();
  r->set_w(q.w());
  r->set_x(q.x());
  r->set_y(q.y());
  r->set_z(q.z());
}

Pose from_proto(const v1::Pose& p) {
  const auto& t = p.translation_m();
  const auto& r = p.rotation();
  return make_pose(Vec3(t.x(), t.y(), t.z()), Eigen::Quaterniond(r.w(), r.x(), r.y(), r.z()));
}

void to_proto(const vision::CameraIntrinsics& c, std::uint64_t revision, v1::CameraInfo& out) {
  out.set_width_px(static_cast<std::uint32_t>(c.width));
  out.set_height_px(static_cast<std::uint32_t>(c.height));
  out.set_fx_px(c.fx);
  out.set_fy_px(c.fy);
  out.set_cx_px(c.cx);
  out.set_cy_px(c.cy);
  out.set_skew_px(c.skew);
  out.clear_distortion();
  for (double d : c.distortion) out.add_distortion(d);
  out.set_frame_id(c.frame_id);
  out.set_revision(revision);
}

vision::CameraIntrinsics from_proto(const v1::CameraInfo& info) {
  vision::CameraIntrinsics c;
  c.width = static_cast<int>(info.width_px());
  c.height = static_cast<int>(info.height_px());
  c.fx = info.fx_px();
  c.fy = info.fy_px();
  c.cx = info.cx_px();
  c.cy = info.cy_px();
  c.skew = info.skew_px();
  c.distortion.assign(info.distortion().begin(), info.distortion().end());
  c.frame_id = info.frame_id();
  return c;
}

void to_proto(const vision::HsvRange& r, v1::HsvRange& out) {
  out.set_hue_min(static_cast<std::uint32_t>(r.hue_min));
  out.set_hue_max(static_cast<std::uint32_t>(r.hue_max));
  out.set_sat_min(static_cast<std::uint32_t>(r.sat_min));
  out.set_sat_max(static_cast<std::uint32_t>(r.sat_max));
  out.set_val_min(static_cast<std::uint32_t>(r.val_min));
  out.set_val_max(static_cast<std::uint32_t>(r.val_max));
}

vision::HsvRange from_proto(const v1::HsvRange& r) {
  auto clamp = [](std::uint32_t v) { return static_cast<int>(std::min<std::uint32_t>(v, 100000)); };
  return {clamp(r.hue_min()), clamp(r.hue_max()), clamp(r.sat_min()),
          clamp(r.sat_max()), clamp(r.val_min()), clamp(r.val_max())};
}

void to_proto(const vision::MarkerDetection& d, double marker_side_m, v1::MarkerObservation& out) {
  out.clear_corners();
  out.clear_stage_times();
  out.clear_pose_covariance();
  for (const auto& [stage, us] : d.stage_times) {
    auto* st = out.add_stage_times();
    st->set_stage(stage);
    st->set_duration_us(us);
  }
  if (!d.found) {
    out.set_status(v1::LOST);
    out.set_lost_reason(d.lost_reason);
    out.clear_centre();
    out.clear_x_co();
    return;
  }
  out.set_status(d.pose_ambiguous ? v1::AMBIGUOUS : v1::FOUND);
  out.clear_lost_reason();
  for (int i = 0; i < 4; ++i) {
    auto* c = out.add_corners();
    c->set_label(static_cast<std::uint32_t>(i + 1));
    c->mutable_position()->set_u_px(d.corners_px[static_cast<size_t>(i)].x());
    c->mutable_position()->set_v_px(d.corners_px[static_cast<size_t>(i)].y());
  }
  out.mutable_centre()->set_u_px(d.centre_px.x());
  out.mutable_centre()->set_v_px(d.centre_px.y());
  to_proto(d.X_CO, *out.mutable_x_co());
  out.set_reprojection_rms_px(d.reprojection_rms_px);
  for (int r = 0; r < 6; ++r)
    for (int c = 0; c < 6; ++c) out.add_pose_covariance(d.covariance(r, c));
  out.set_ambiguity_ratio(d.ambiguity_ratio);
  out.set_marker_side_m(marker_side_m);
  if (d.alternative_angle_deg > 1.0) {
    to_proto(d.X_CO_alternative, *out.mutable_x_co_alternative());
    out.set_alternative_rms_px(d.alternative_rms_px);
  } else {
    out.clear_x_co_alternative();
    out.set_alternative_rms_px(0);
  }
}

std::string payload_name(const v1::Envelope& e) {
  if (e.payload_case() == v1::Envelope::PAYLOAD_NOT_SET) return "(none)";
  const auto* field = v1::Envelope::descriptor()->FindFieldByNumber(static_cast<int>(e.payload_case()));
  return field ? field->name() : "(unknown)";
}

namespace {

bool finite(double v) { return std::isfinite(v); }

std::string join(const std::ostringstream& s) {
  std::string out = s.str();
  if (out.size() >= 2) out.resize(out.size() - 2);
  return out;
}

}  // namespace

std::string validate_pose(const v1::Pose& p) {
  std::ostringstream err;
  const auto& t = p.translation_m();
  const auto& r = p.rotation();
  if (!p.has_translation_m()) err << "translation_m: missing; ";
  if (!p.has_rotation()) err << "rotation: missing; ";
  if (!finite(t.x()) || !finite(t.y()) || !finite(t.z())) err << "translation_m: not finite; ";
  if (!finite(r.w()) || !finite(r.x()) || !finite(r.y()) || !finite(r.z())) {
    err << "rotation: not finite; ";
  } else {
    const double n = std::sqrt(r.w() * r.w() + r.x() * r.x() + r.y() * r.y() + r.z() * r.z());
    if (std::abs(n - 1.0) > 1e-3) err << "rotation: expected a unit quaternion, norm is " << n << "; ";
  }
  return join(err);
}

std::string validate(const v1::CameraInfo& info) {
  return from_proto(info).validate();
}

std::string validate(const v1::HsvRange& r) { return from_proto(r).validate(); }

std::string validate(const v1::SetTarget& t) {
  switch (t.selector_case()) {
    case v1::SetTarget::kPick: {
      const auto& p = t.pick().pixel();
      if (!t.pick().has_pixel()) return "pick.pixel: missing";
      if (!finite(p.u_px()) || !finite(p.v_px())) return "pick.pixel: not finite";
      if (t.pick().patch_radius_px() > 50) return "pick.patch_radius_px: expected 0..50";
      if (t.pick().hue_offset() > 90) return "pick.hue_offset: expected 0..90";
      if (t.pick().sat_offset() > 255 || t.pick().val_offset() > 255) return "pick.sat_offset/val_offset: expected 0..255";
      return {};
    }
    case v1::SetTarget::kHsv: {
      const std::string e = validate(t.hsv());
      return e.empty() ? e : "hsv: " + e;
    }
    case v1::SetTarget::SELECTOR_NOT_SET: return "selector: expected pick or hsv";
  }
  return "selector: unknown";
}

std::string validate(const v1::ModelRequest& r) {
  if (r.operator_script_yaml().empty()) return "operator_script_yaml: empty";
  if (r.operator_script_yaml().size() > (1u << 20)) return "operator_script_yaml: larger than 1 MiB";
  if (r.files_size() > 64) return "files: more than 64";
  std::set<std::string> names;
  for (int i = 0; i < r.files_size(); ++i) {
    const auto& f = r.files(i);
    const std::string key = "files[" + std::to_string(i) + "]";
    if (f.name().empty() || f.name().size() > 200) return key + ".name: expected 1..200 characters";
    if (!names.insert(f.name()).second) return key + ".name: '" + f.name() + "' given twice";
    if (f.content().empty()) return key + ".content: empty";
    if (f.content().size() > (8u << 20)) return key + ".content: larger than 8 MiB";
  }
  return {};
}

std::string validate(const v1::ModelResult& r) {
  for (int i = 0; i < r.objects_size(); ++i) {
    const auto& o = r.objects(i);
    for (int k = 0; k < o.primitives_size(); ++k) {
      const auto& p = o.primitives(k);
      const std::string key = "objects[" + std::to_string(i) + "].primitives[" + std::to_string(k) + "]";
      if (const std::string e = validate_pose(p.x_scene_object()); !e.empty()) return key + ".X_scene_object: " + e;
      for (const auto& v : p.dimensions_m())
        if (!finite(v.value()) || v.value() < 0) return key + ".dimensions_m." + v.name() + ": expected a finite length >= 0";
      for (const auto& v : p.residuals())
        if (!finite(v.value())) return key + ".residuals." + v.name() + ": not finite";
    }
  }
  if (!finite(r.compute_time_s()) || r.compute_time_s() < 0) return "compute_time_s: expected finite >= 0";
  return {};
}

double position_sigma_m(const v1::MarkerObservation& obs) {
  if (obs.pose_covariance_size() != 36) return 0.0;
  return std::sqrt(std::max(0.0, obs.pose_covariance(0) + obs.pose_covariance(7) + obs.pose_covariance(14)));
}

double rotation_sigma_rad(const v1::MarkerObservation& obs) {
  if (obs.pose_covariance_size() != 36) return 0.0;
  return std::sqrt(std::max(0.0, obs.pose_covariance(21) + obs.pose_covariance(28) + obs.pose_covariance(35)));
}

control::PoseSigma observation_sigma(const v1::MarkerObservation& obs, double fx_px, double fy_px) {
  control::PoseSigma s{position_sigma_m(obs), rotation_sigma_rad(obs)};
  if (fx_px > 0 && fy_px > 0 && obs.marker_side_m() > 0 && obs.has_x_co()) {
    const Mat6 floor = vision::square_pose_covariance_floor(from_proto(obs.x_co()), obs.marker_side_m(), fx_px, fy_px);
    s.position_m = std::max(s.position_m, std::sqrt(std::max(0.0, floor.topLeftCorner<3, 3>().trace())));
    s.rotation_rad = std::max(s.rotation_rad, std::sqrt(std::max(0.0, floor.bottomRightCorner<3, 3>().trace())));
  }
  return s;
}

std::string validate(const v1::MarkerObservation& obs) {
  std::ostringstream err;
  if (obs.frame_sequence() == 0) err << "frame_sequence: expected > 0; ";
  if (obs.capture_time_ns() <= 0) err << "capture_time_ns: expected > 0; ";
  if (obs.publish_time_ns() < obs.capture_time_ns()) err << "publish_time_ns: before capture_time_ns; ";
  if (obs.status() == v1::LOST) return join(err);
  if (obs.status() != v1::FOUND && obs.status() != v1::AMBIGUOUS) {
    err << "status: expected FOUND, AMBIGUOUS or LOST; ";
    return join(err);
  }
  if (obs.status() == v1::AMBIGUOUS && !obs.has_x_co_alternative()) err << "X_CO_alternative: missing (AMBIGUOUS); ";
  if (obs.has_x_co_alternative()) {
    const std::string p = validate_pose(obs.x_co_alternative());
    if (!p.empty()) err << "X_CO_alternative: " << p << "; ";
    if (!finite(obs.alternative_rms_px()) || obs.alternative_rms_px() < 0)
      err << "alternative_rms_px: expected finite >= 0; ";
  }
  if (obs.corners_size() != 4) {
    err << "corners: expected 4, got " << obs.corners_size() << "; ";
  } else {
    Eigen::Vector2d c[4];
    bool ok = true;
    for (int i = 0; i < 4; ++i) {
      const auto& k = obs.corners(i);
      if (k.label() != static_cast<std::uint32_t>(i + 1)) {
        err << "corners[" << i << "].label: expected " << i + 1 << ", got " << k.label() << "; ";
        ok = false;
      }
      if (!finite(k.position().u_px()) || !finite(k.position().v_px())) {
        err << "corners[" << i << "].position: not finite; ";
        ok = false;
      }
      c[i] = {k.position().u_px(), k.position().v_px()};
    }
    if (ok) {
      // Convex, consistently oriented quadrilateral.
      int sign = 0;
      for (int i = 0; i < 4; ++i) {
        const Eigen::Vector2d a = c[(i + 1) % 4] - c[i], b = c[(i + 2) % 4] - c[(i + 1) % 4];
        const double cross = a.x() * b.y() - a.y() * b.x();
        const int s = cross > 0 ? 1 : (cross < 0 ? -1 : 0);
        if (s == 0 || (sign != 0 && s != sign)) {
          err << "corners: not a convex quadrilateral in label order; ";
          break;
        }
        sign = s;
      }
    }
  }
  const std::string pose_err = validate_pose(obs.x_co());
  if (!pose_err.empty()) {
    err << "X_CO." << pose_err << "; ";
  } else {
    const double z = obs.x_co().translation_m().z();
    const double d = std::sqrt(z * z + obs.x_co().translation_m().x() * obs.x_co().translation_m().x() +
                               obs.x_co().translation_m().y() * obs.x_co().translation_m().y());
    if (z <= 0) err << "X_CO.translation_m.z: expected in front of the camera (> 0), got " << z << "; ";
    if (d < 0.05 || d > 20.0) err << "X_CO.translation_m: distance " << d << " m outside 0.05..20 m; ";
  }
  if (!finite(obs.reprojection_rms_px()) || obs.reprojection_rms_px() < 0)
    err << "reprojection_rms_px: expected finite >= 0; ";
  if (obs.pose_covariance_size() != 36) {
    err << "pose_covariance: expected 36 values, got " << obs.pose_covariance_size() << "; ";
  } else {
    for (int r = 0; r < 6; ++r) {
      for (int c = 0; c < 6; ++c) {
        const double v = obs.pose_covariance(r * 6 + c);
        if (!finite(v)) {
          err << "pose_covariance[" << r * 6 + c << "]: not finite; ";
          r = 6;
          break;
        }
        if (std::abs(v - obs.pose_covariance(c * 6 + r)) > 1e-9 * (1 + std::abs(v))) {
          err << "pose_covariance: not symmetric; ";
          r = 6;
          break;
        }
      }
    }
    for (int i = 0; i < 6; ++i)
      if (obs.pose_covariance(i * 7) < 0) {
        err << "pose_covariance: negative variance at " << i << "; ";
        break;
      }
  }
  if (!finite(obs.centre().u_px()) || !finite(obs.centre().v_px())) err << "centre: not finite; ";
  return join(err);
}

std::string describe(const v1::MarkerObservation& obs) {
  char buf[512];
  if (obs.status() != v1::FOUND && obs.status() != v1::AMBIGUOUS) {
    std::snprintf(buf, sizeof buf, "frame %llu LOST (%s)", static_cast<unsigned long long>(obs.frame_sequence()),
                  obs.lost_reason().c_str());
    return buf;
  }
  const auto& t = obs.x_co().translation_m();
  const auto& q = obs.x_co().rotation();
  const Eigen::AngleAxisd aa(Eigen::Quaterniond(q.w(), q.x(), q.y(), q.z()));
  std::snprintf(buf, sizeof buf,
                "frame %llu %s centre (%.1f, %.1f) px  X_CO t = (%+.3f, %+.3f, %+.3f) m  "
                "rot %.1f deg  rms %.2f px%s",
                static_cast<unsigned long long>(obs.frame_sequence()), obs.status() == v1::FOUND ? "FOUND" : "AMBIGUOUS",
                obs.centre().u_px(), obs.centre().v_px(), t.x(), t.y(), t.z(), aa.angle() * 180.0 / M_PI,
                obs.reprojection_rms_px(), obs.status() == v1::FOUND ? "" : " (flip as likely)");
  return buf;
}

}  // namespace vgrasp::proto
