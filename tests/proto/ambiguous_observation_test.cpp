// An ambiguous pose goes on the wire as AMBIGUOUS with both solutions, never as FOUND.
#include <gtest/gtest.h>

#include "vgrasp/proto/convert.hpp"

namespace vgrasp::proto {
namespace {

vision::MarkerDetection detection(bool ambiguous) {
  vision::MarkerDetection d;
  d.found = true;
  d.corners_px = {Vec2(100, 100), Vec2(200, 102), Vec2(198, 200), Vec2(99, 198)};
  d.centre_px = Vec2(150, 150);
  d.X_CO.translation() = Vec3(0, 0, 1);
  d.covariance = Mat6::Identity() * 1e-6;
  d.pose_ambiguous = ambiguous;
  d.X_CO_alternative = d.X_CO;
  d.X_CO_alternative.linear() = Eigen::AngleAxisd(0.5, Vec3::UnitX()).toRotationMatrix();
  d.alternative_rms_px = 0.08;
  d.alternative_angle_deg = 28.6;
  return d;
}

v1::MarkerObservation on_wire(const vision::MarkerDetection& d) {
  v1::MarkerObservation o;
  to_proto(d, 0.1, o);
  o.set_frame_sequence(1);
  o.set_capture_time_ns(10);
  o.set_publish_time_ns(11);
  return o;
}

TEST(AmbiguousObservation, IsPublishedAsAmbiguousWithBothSolutions) {
  const v1::MarkerObservation o = on_wire(detection(true));
  EXPECT_EQ(o.status(), v1::AMBIGUOUS);
  ASSERT_TRUE(o.has_x_co_alternative());
  EXPECT_NEAR(o.alternative_rms_px(), 0.08, 1e-12);
  EXPECT_EQ(validate(o), "");
  EXPECT_NE(describe(o).find("AMBIGUOUS"), std::string::npos) << describe(o);
}

TEST(AmbiguousObservation, AnUnambiguousOneIsFoundAndCarriesTheOtherSolutionToo) {
  const v1::MarkerObservation o = on_wire(detection(false));
  EXPECT_EQ(o.status(), v1::FOUND);
  EXPECT_TRUE(o.has_x_co_alternative());
  EXPECT_EQ(validate(o), "");
}

TEST(AmbiguousObservation, WithoutItsAlternativeItIsInvalid) {
  v1::MarkerObservation o = on_wire(detection(true));
  o.clear_x_co_alternative();
  EXPECT_NE(validate(o).find("X_CO_alternative"), std::string::npos) << validate(o);
  o = on_wire(detection(true));
  o.mutable_x_co_alternative()->mutable_rotation()->set_w(7);  // not a unit quaternion
  EXPECT_NE(validate(o).find("X_CO_alternative"), std::string::npos) << validate(o);
}

}  // namespace
}  // namespace vgrasp::proto
