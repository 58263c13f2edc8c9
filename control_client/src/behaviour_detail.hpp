#pragma once
// Helpers shared by the behaviour's source files (behaviour*.cpp); not part of the API.
#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "vgrasp/geometry/pose.hpp"

namespace vgrasp::control_client::detail {

inline nlohmann::json vec(const Eigen::Ref<const Eigen::VectorXd>& v) {
  nlohmann::json a = nlohmann::json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(v[i]);
  return a;
}

inline nlohmann::json pose_json(const Pose& X) {
  const Vec3 p = X.translation();
  const Vec3 r = rotation_log(X.linear());
  return nlohmann::json{{"p_m", {p.x(), p.y(), p.z()}}, {"rvec_rad", {r.x(), r.y(), r.z()}}};
}

inline double inf_norm(const Vec6d& v) { return v.cwiseAbs().maxCoeff(); }

}  // namespace vgrasp::control_client::detail
