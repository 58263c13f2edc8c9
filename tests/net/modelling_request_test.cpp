// The vision server's modelling service over the wire: a ModelRequest with the
// operator script and its files gets a ModelResult with the primitives; bad
// requests get an Error with the request_id naming the field, partial failures
// are per object, the stream keeps flowing, and without the token nothing runs.
// Decompression bombs and floods are refused by limits named in the Error, with the
// server's memory measured.
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "../support/raw_client.hpp"
#include "../support/server_fixture.hpp"
#include "vgrasp/io/image_header.hpp"
#include "vgrasp/io/operator_script_yaml.hpp"
#include "vgrasp/proto/convert.hpp"
#include "vgrasp/io/stereo_calibration_yaml.hpp"
#include "vgrasp/experiments/example_scene.hpp"

namespace vgrasp::testing {
namespace {

using ::testing::HasSubstr;
using Case = v1::Envelope::PayloadCase;

std::string calibration_yaml(const stereo::StereoRig& rig) {
  const auto path = std::filesystem::temp_directory_path() / ("vgrasp_mr_" + std::to_string(::getpid()) + ".yaml");
  io::save_stereo_calibration(path.string(), rig);
  std::ifstream f(path);
  std::string text(std::istreambuf_iterator<char>(f), {});
  std::filesystem::remove(path);
  return text;
}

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
    auto* c = r->add_files();
    c->set_name(ex.script.calibration);
    c->set_content(calibration_yaml(ex.rig));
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
  c.send_operator_hello();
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
  c.send_operator_hello();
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
  // A calibration OpenCV's YAML parser would never return from (fuzzer finding): refused
  // with the file named, and the modelling worker is free for the next request.
  v1::Envelope hang = request_for(ex, true, 8);
  hang.mutable_model_request()->mutable_files(hang.model_request().files_size() - 1)->set_content("%YAML:1.\n s:1\nM%\n-");
  c.send(hang);
  r = reply_to(c, 8);
  ASSERT_TRUE(r && r->has_error());
  EXPECT_EQ(r->error().code(), v1::INVALID_ARGUMENT);
  EXPECT_THAT(r->error().message(), HasSubstr("files['" + ex.script.calibration + "']: line 1: expected the OpenCV FileStorage YAML header"));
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
  c.send_operator_hello();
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
  o.server.session.tokens = {{"correct-horse-battery-staple-42", std::nullopt, "test"}};
  LiveServer server(o);
  const stereo::ExampleScene ex = stereo::make_example_scene({});
  RawClient c(server.port());
  c.send_hello(proto::kProtocolMajor, "wrong-token-wrong-token", v1::ROLE_OPERATOR);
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

// Peak resident memory of this process (the server runs in it) since the last reset.
std::size_t peak_rss_kib() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::stoul(line.substr(6));
  return 0;
}
std::size_t rss_kib() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmRSS:", 0) == 0) return std::stoul(line.substr(6));
  return 0;
}
void reset_peak_rss() { std::ofstream("/proc/self/clear_refs") << "5"; }
// ASan keeps freed memory in quarantine and adds shadow memory: the bound is not
// meaningful under it (the limits themselves are still checked).
#if defined(__SANITIZE_ADDRESS__)
constexpr bool kMeasureRss = false;
#else
constexpr bool kMeasureRss = true;
#endif

// An 8000 x 8000 grey PNG of zeros: 64 MB decoded, well under 100 kB encoded.
std::string zero_png(int side) {
  std::vector<uchar> png;
  cv::imencode(".png", cv::Mat::zeros(side, side, CV_8U), png, {cv::IMWRITE_PNG_COMPRESSION, 9});
  return {png.begin(), png.end()};
}

v1::Envelope bomb(std::uint64_t id, int views, const std::string& image) {
  v1::Envelope e;
  auto* r = e.mutable_model_request();
  r->set_request_id(id);
  std::string yaml = "format: vgrasp.operator_script/1\ncalibration: c.yaml\nviews:\n";
  for (int k = 0; k < views; ++k) yaml += "  - {name: v" + std::to_string(k) + ", left: z.png, right: z.png}\n";
  yaml += "objects: []\n";
  r->set_operator_script_yaml(yaml);
  auto* f = r->add_files();
  f->set_name("z.png");
  f->set_content(image);
  auto* c = r->add_files();  // a real calibration: everything but the images is in order
  c->set_name("c.yaml");
  c->set_content(calibration_yaml(stereo::make_example_scene({}).rig));
  return e;
}

// Sends `request` to a steadily running server (its pipeline's buffers allocated) and
// returns the reply and how far this process's peak RSS rose above its RSS meanwhile.
struct Measured {
  std::optional<v1::Envelope> reply;
  double peak_growth_mib = 0;
};
Measured send_measured(RawClient& c, const v1::Envelope& request) {
  for (int i = 0; i < 30; ++i) EXPECT_TRUE(c.next_of(Case::kMarkerObservation));
  const std::size_t rss_before = rss_kib();
  reset_peak_rss();
  c.send(request);
  Measured m;
  m.reply = reply_to(c, request.model_request().request_id());
  m.peak_growth_mib = (static_cast<double>(peak_rss_kib()) - static_cast<double>(rss_before)) / 1024.0;
  return m;
}

TEST(ModelRequestLimits, OneSmallImageNamedByAThousandViewsIsRefusedAndTheServerStaysSmall) {
  LiveServer server;
  const std::string png = zero_png(8000);
  ASSERT_LT(png.size(), 200u * 1024) << "a bomb: tiny on the wire";
  RawClient c(server.port());
  c.send_operator_hello();
  const Measured m = send_measured(c, bomb(51, 1000, png));
  ASSERT_TRUE(m.reply && m.reply->has_error()) << "a reply, and not a result";
  EXPECT_EQ(m.reply->error().code(), v1::RESOURCE_EXHAUSTED);
  EXPECT_THAT(m.reply->error().message(), HasSubstr("1000 views, more than the limit of 16"));
  if (kMeasureRss) {
    EXPECT_LT(m.peak_growth_mib, 32.0) << "decoded once per view, it would need 2000 x 64 MB";
  }
  std::printf("bomb: %zu-byte PNG of 8000x8000 named by 1000 views: refused, peak RSS grew %.1f MiB\n", png.size(),
              m.peak_growth_mib);
  EXPECT_TRUE(c.next_of(Case::kMarkerObservation)) << "the stream goes on";
}

TEST(ModelRequestLimits, AnImageOfTooManyPixelsIsRefusedFromItsHeaderBeforeDecoding) {
  LiveServer server;
  RawClient c(server.port());
  c.send_operator_hello();
  const Measured m = send_measured(c, bomb(52, 1, zero_png(8000)));
  ASSERT_TRUE(m.reply && m.reply->has_error());
  EXPECT_EQ(m.reply->error().code(), v1::RESOURCE_EXHAUSTED);
  EXPECT_THAT(m.reply->error().message(), HasSubstr("z.png: png of 8000x8000 pixels, more than the limit of 5000000"));
  if (kMeasureRss) {
    EXPECT_LT(m.peak_growth_mib, 32.0) << "the 64 MB image was never decoded";
  }
  std::printf("8000x8000 PNG in one view: refused from its header, peak RSS grew %.1f MiB\n", m.peak_growth_mib);
}

TEST(ModelRequestLimits, OnlyPngAndJpegAreDecoded) {
  LiveServer server;
  const stereo::ExampleScene ex = stereo::make_example_scene({});
  std::vector<uchar> bmp;
  cv::imencode(".bmp", ex.images[1].image[1], bmp);
  v1::Envelope req = request_for(ex, true, 53);
  req.mutable_model_request()->mutable_files(3)->set_content(std::string(bmp.begin(), bmp.end()));  // turned_right
  RawClient c(server.port());
  c.send_operator_hello();
  c.send(req);
  const auto r = reply_to(c, 53);
  ASSERT_TRUE(r && r->has_model_result());
  bool named = false;
  for (const auto& e : r->model_result().errors())
    named = named || e.find("turned_right.png: not a decodable image (not a PNG or JPEG image") != std::string::npos;
  EXPECT_TRUE(named) << "the BMP fails its view, named";
}

TEST(ModelRequestLimits, OneRequestAtATimePerClient) {
  LiveServer server;
  const stereo::ExampleScene ex = stereo::make_example_scene({});
  RawClient c(server.port());
  c.send_operator_hello();
  c.send(request_for(ex, true, 61));
  c.send(request_for(ex, true, 62));
  const auto second = reply_to(c, 62);
  ASSERT_TRUE(second && second->has_error());
  EXPECT_EQ(second->error().code(), v1::RESOURCE_EXHAUSTED);
  EXPECT_THAT(second->error().message(), HasSubstr("one request at a time per client"));
  const auto first = reply_to(c, 61);
  ASSERT_TRUE(first && first->has_model_result()) << "the first one is answered";
  // Once answered, the client may ask again.
  c.send(request_for(ex, true, 63));
  const auto third = reply_to(c, 63);
  ASSERT_TRUE(third && third->has_model_result());
}

}  // namespace
}  // namespace vgrasp::testing
