// The vision server's modelling service over the wire: a ModelRequest with the
// operator script and its files gets a ModelResult with the primitives; bad
// requests get an Error with the request_id naming the field, partial failures
// are per object, the stream keeps flowing, and without the token nothing runs.
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "../support/raw_client.hpp"
#include "../support/server_fixture.hpp"
#include "vgrasp/io/operator_script_yaml.hpp"
#include "vgrasp/proto/convert.hpp"
#include "vgrasp/io/stereo_calibration_yaml.hpp"
#include "vgrasp/stereo/example_scene.hpp"

namespace vgrasp::testing {
namespace {

using ::testing::HasSubstr;
using Case = v1::Envelope::PayloadCase;

v1::Envelope request_for(const stereo::ExampleScene& ex, bool with_calibration, std::uint64_t id) {
  v1::Envelope e;
  auto* r = e.mutable_model_request();
  r->set_request_id(id);
  r->set_operator_script_yaml(io::operator_script_to_yaml(ex.script));
  for (size_t k = 0; k < ex.script.views.size(); ++k)
    for (int i = 0; i < 2; ++i) {
      std::vector<uchar> png;
      cv::imencode(".png", ex.images[k].image[i], png);
      auto* f = r->add_files();
      f->set_name(ex.script.views[k].image[i]);
      f->set_content(std::string(png.begin(), png.end()));
    }
  if (with_calibration) {
    const auto path = std::filesystem::temp_directory_path() / ("vgrasp_mr_" + std::to_string(::getpid()) + ".yaml");
    io::save_stereo_calibration(path.string(), ex.rig);
    std::ifstream f(path);
    auto* c = r->add_files();
    c->set_name(ex.script.calibration);
    c->set_content(std::string(std::istreambuf_iterator<char>(f), {}));
    std::filesystem::remove(path);
  }
  return e;
}

std::optional<v1::Envelope> reply_to(RawClient& c, std::uint64_t id) {
  for (int i = 0; i < 2000; ++i) {
    auto e = c.next(std::chrono::milliseconds(5000));
    if (!e) return std::nullopt;
    if (e->has_model_result() && e->model_result().request_id() == id) return e;
    if (e->has_error() && e->error().request_id() == id) return e;
  }
  return std::nullopt;
}

TEST(ModellingService, ModelRequestGetsThePrimitives) {
  LiveServer server;
  const stereo::ExampleScene ex = stereo::make_example_scene({});
  RawClient c(server.port());
  c.send_hello();
  c.send(request_for(ex, true, 77));
  const auto r = reply_to(c, 77);
  ASSERT_TRUE(r && r->has_model_result()) << (r && r->has_error() ? r->error().message() : "no reply");
  const auto& m = r->model_result();
  EXPECT_TRUE(proto::validate(m).empty());
  ASSERT_EQ(m.objects_size(), 3);
  for (const auto& o : m.objects()) EXPECT_TRUE(o.ok()) << o.name() << ": " << o.error();
  EXPECT_EQ(m.objects(0).primitives(0).kind(), "cuboid");
  double length = 0;
  for (const auto& d : m.objects(0).primitives(0).dimensions_m())
    if (d.name() == "length") length = d.value();
  EXPECT_NEAR(length, ex.truth.box.size_m.x(), 0.6e-3);
  EXPECT_THAT(m.scene_json(), HasSubstr("\"format\":\"vgrasp.scene/1\""));
  EXPECT_TRUE(c.next_of(Case::kMarkerObservation)) << "the stream goes on";
}

TEST(ModellingService, UnusableRequestsGetAnErrorNamingTheField) {
  LiveServer server;
  const stereo::ExampleScene ex = stereo::make_example_scene({});
  RawClient c(server.port());
  c.send_hello();
  v1::Envelope bad = request_for(ex, true, 5);
  bad.mutable_model_request()->set_operator_script_yaml("format: vgrasp.operator_script/1\ncalibration: c\nviews: 3\n");
  c.send(bad);
  auto r = reply_to(c, 5);
  ASSERT_TRUE(r && r->has_error());
  EXPECT_EQ(r->error().code(), v1::INVALID_ARGUMENT);
  EXPECT_THAT(r->error().message(), HasSubstr("operator_script_yaml: views: expected a non-empty list"));
  v1::Envelope dup = request_for(ex, true, 6);
  *dup.mutable_model_request()->add_files() = dup.model_request().files(0);
  c.send(dup);
  r = reply_to(c, 6);
  ASSERT_TRUE(r && r->has_error());
  EXPECT_THAT(r->error().message(), HasSubstr("files[5].name: 'front_left.png' given twice"));
  c.send(request_for(ex, false, 7));  // no calibration, none on the server
  r = reply_to(c, 7);
  ASSERT_TRUE(r && r->has_error());
  EXPECT_EQ(r->error().code(), v1::NOT_AVAILABLE);
  EXPECT_TRUE(c.next_of(Case::kMarkerObservation)) << "the server is still streaming";
}

TEST(ModellingService, AMissingImageFailsOnlyItsView) {
  LiveServer server;
  const stereo::ExampleScene ex = stereo::make_example_scene({});
  RawClient c(server.port());
  c.send_hello();
  v1::Envelope req = request_for(ex, true, 9);
  req.mutable_model_request()->mutable_files()->DeleteSubrange(3, 1);  // turned_right.png
  c.send(req);
  const auto r = reply_to(c, 9);
  ASSERT_TRUE(r && r->has_model_result());
  int ok = 0;
  for (const auto& o : r->model_result().objects()) ok += o.ok();
  EXPECT_EQ(ok, 3);
  bool named = false;
  for (const auto& e : r->model_result().errors()) named = named || e.find("turned_right.png: not included in the request") != std::string::npos;
  EXPECT_TRUE(named);
}

TEST(ModellingService, WithATokenAnUnauthenticatedRequestNeverRuns) {
  auto o = LiveServer::defaults(60);
  o.server.session.required_token = "correct-horse-battery-staple-42";
  LiveServer server(o);
  const stereo::ExampleScene ex = stereo::make_example_scene({});
  RawClient c(server.port());
  c.send_hello(proto::kProtocolMajor, "wrong-token-wrong-token");
  try {
    c.send(request_for(ex, true, 11));
  } catch (const std::exception&) {
    // The server may close before the (large) request is even written: fine.
  }
  std::vector<v1::Envelope> got;
  while (auto e = c.next(std::chrono::milliseconds(1500))) got.push_back(*e);
  ASSERT_EQ(got.size(), 2u) << "only the server's Hello and the Error: no ModelResult";
  EXPECT_EQ(got[1].error().code(), v1::UNAUTHENTICATED);
}

}  // namespace
}  // namespace vgrasp::testing
