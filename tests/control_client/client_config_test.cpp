// config/control_client.yaml: defaults, the shipped file, and errors that name the key.
#include "vgrasp/control_client/client_config.hpp"

#include <filesystem>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace vgrasp::control_client {
namespace {

using ::testing::HasSubstr;

/// The shipped file, found from this source file's path (the tests run from any directory).
std::string shipped_config() {
  return (std::filesystem::path(__FILE__).parent_path() / "../../config/control_client.yaml").lexically_normal().string();
}

std::string error_of(const std::string& yaml) {
  try {
    parse_client_config(yaml, "config/control_client.yaml");
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(ClientConfig, EmptyFileGivesTheDefaults) {
  const ClientConfig c = parse_client_config("", "x.yaml");
  const ClientConfig d;
  EXPECT_EQ(c.gaze.lambda_per_s, d.gaze.lambda_per_s);
  EXPECT_EQ(c.walk.mode, WalkMode::kSingleStep);
  EXPECT_EQ(c.walk.generator, GeneratorKind::kPreview);
  EXPECT_NO_THROW(d.validate());
}

TEST(ClientConfig, ShippedFileLoadsAndMatchesTheDefaults) {
  const ClientConfig c = load_client_config(shipped_config());
  const ClientConfig d;
  EXPECT_DOUBLE_EQ(c.grasp.stand_x_m, d.grasp.stand_x_m);
  EXPECT_DOUBLE_EQ(c.grasp.stand_y_m, d.grasp.stand_y_m);
  EXPECT_DOUBLE_EQ(c.grasp.options.limit_margin_rad, d.grasp.options.limit_margin_rad);
  EXPECT_DOUBLE_EQ(c.search.pan_amplitude_rad, d.search.pan_amplitude_rad);
  EXPECT_DOUBLE_EQ(c.walk.max_step_m, d.walk.max_step_m);
  EXPECT_DOUBLE_EQ(c.box.width_m, d.box.width_m);
  EXPECT_EQ(c.behaviour.observations_per_decision, d.behaviour.observations_per_decision);
  EXPECT_DOUBLE_EQ(c.walk.max_side_step_m, d.walk.max_side_step_m);
  EXPECT_DOUBLE_EQ(c.walk.max_back_step_m, d.walk.max_back_step_m);
  EXPECT_EQ(c.walk.max_fine_steps, d.walk.max_fine_steps);
  EXPECT_EQ(c.search.survey, d.search.survey);
  EXPECT_DOUBLE_EQ(c.search.survey_tilt_speed_rad_s, d.search.survey_tilt_speed_rad_s);
  EXPECT_DOUBLE_EQ(c.search.survey_return_timeout_s, d.search.survey_return_timeout_s);
  EXPECT_DOUBLE_EQ(c.safety.max_side_step_m, d.safety.max_side_step_m);
  EXPECT_DOUBLE_EQ(c.safety.max_object_speed_m_s, d.safety.max_object_speed_m_s);
  EXPECT_DOUBLE_EQ(c.safety.max_object_turn_rate_rad_s, d.safety.max_object_turn_rate_rad_s);
  EXPECT_DOUBLE_EQ(c.safety.motion_noise_sigmas, d.safety.motion_noise_sigmas);
  EXPECT_DOUBLE_EQ(c.safety.motion_window_s, d.safety.motion_window_s);
  EXPECT_DOUBLE_EQ(c.safety.max_clock_lead_s, d.safety.max_clock_lead_s);
  EXPECT_DOUBLE_EQ(c.safety.min_position_sigma_m, d.safety.min_position_sigma_m);
  EXPECT_DOUBLE_EQ(c.safety.min_rotation_sigma_rad, d.safety.min_rotation_sigma_rad);
  EXPECT_DOUBLE_EQ(c.behaviour.target_min_height_m, d.behaviour.target_min_height_m);
  EXPECT_DOUBLE_EQ(c.behaviour.target_max_height_m, d.behaviour.target_max_height_m);
}

TEST(ClientConfig, ReadsValuesAndConvertsDegrees) {
  const ClientConfig c = parse_client_config(
      "walking: {mode: continuous, generator: fourier, max_step_m: 0.08}\n"
      "search: {pan_amplitude_deg: 90}\nmarker: {p_OF_face_m: [0.01, -0.02, 0]}\n",
      "x.yaml");
  EXPECT_EQ(c.walk.mode, WalkMode::kContinuous);
  EXPECT_EQ(c.walk.generator, GeneratorKind::kFourier);
  EXPECT_DOUBLE_EQ(c.walk.max_step_m, 0.08);
  EXPECT_NEAR(c.search.pan_amplitude_rad, M_PI / 2, 1e-12);
  EXPECT_DOUBLE_EQ(c.p_OF_face.y(), -0.02);
}

TEST(ClientConfig, NegativeGainNamesTheKey) {
  EXPECT_EQ(error_of("gaze:\n  lambda_per_s: -1\n"),
            "config/control_client.yaml: gaze.lambda_per_s: expected a number > 0, got -1");
}

TEST(ClientConfig, UnknownKeysAreErrors) {
  EXPECT_THAT(error_of("gaze: {lamda_per_s: 3}\n"), HasSubstr("gaze.lamda_per_s: unknown key"));
  EXPECT_THAT(error_of("gaez: {}\n"), HasSubstr("config/control_client.yaml: gaez: unknown key"));
}

TEST(ClientConfig, WrongTypesAndChoicesNameTheKey) {
  EXPECT_THAT(error_of("box: {width_m: abc}\n"), HasSubstr("box.width_m: expected a number, got 'abc'"));
  EXPECT_THAT(error_of("walking: {mode: run}\n"), HasSubstr("walking.mode: expected one of single_step | continuous, got 'run'"));
  EXPECT_THAT(error_of("gaze: {feed_forward: maybe}\n"), HasSubstr("gaze.feed_forward: expected true or false"));
  EXPECT_THAT(error_of("behaviour: {observations_per_decision: 0}\n"),
              HasSubstr("behaviour.observations_per_decision: expected an integer >= 1"));
  EXPECT_THAT(error_of("marker: {p_OF_face_m: [1, 2]}\n"), HasSubstr("marker.p_OF_face_m: expected [x, y, z]"));
  EXPECT_THAT(error_of("gaze: 3\n"), HasSubstr("gaze: expected a map of keys"));
}

TEST(ClientConfig, CrossFieldChecksNameTheKey) {
  EXPECT_THAT(error_of("walking: {min_step_m: 0.2, max_step_m: 0.1}\n"), HasSubstr("walking.min_step_m"));
  EXPECT_THAT(error_of("box: {width_m: 0.09}\n"), HasSubstr("box.width_m"));
  EXPECT_THAT(error_of("walking: {step_period_s: 0.5, double_support_s: 0.6}\n"), HasSubstr("walking.double_support_s"));
  EXPECT_THAT(error_of("walking: {max_side_step_m: 0.12}\nsafety: {max_side_step_m: 0.1}\n"),
              HasSubstr("safety.max_side_step_m"));
  EXPECT_THAT(error_of("safety: {max_back_step_m: 0.3}\n"), HasSubstr("safety.max_back_step_m"));
  EXPECT_THAT(error_of("behaviour: {target_min_height_m: 1.0, target_max_height_m: 0.9}\n"),
              HasSubstr("behaviour.target_min_height_m: expected a number below behaviour.target_max_height_m, got 1 "
                        "and 0.9 (both 0 turn the height check off)"));
  EXPECT_THAT(error_of("behaviour: {target_min_height_m: 1.3}\n"), HasSubstr("got 1.3 and 1.2"));
  EXPECT_EQ(error_of("behaviour: {target_min_height_m: 0, target_max_height_m: 0}\n"), "(no error)");
}

TEST(ClientConfig, MissingFileNamesThePath) {
  try {
    load_client_config("/nonexistent/cc.yaml");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("/nonexistent/cc.yaml"));
  }
}

}  // namespace
}  // namespace vgrasp::control_client
