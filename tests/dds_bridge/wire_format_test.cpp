// What dds_bridge's samples look like on the wire, byte for byte, against the CDR that a
// ROS 2 node's rmw_cyclonedds writes and reads: XCDR1 little endian (encapsulation
// CDR_LE, 00 01 00 00), primitives aligned to their size from the start of the payload,
// strings as a uint32 length including the terminating NUL. The expected bytes are built
// here by hand from the ROS 2 .msg layouts, not by Cyclone.
#include <cstring>
#include <string>
#include <vector>

#include <dds/ddsi/ddsi_serdata.h>
#include <gtest/gtest.h>

#include "vgrasp/dds_bridge/dds.hpp"
#include "vgrasp/dds_bridge/ros_messages.hpp"

namespace vgrasp::dds_bridge {
namespace {

/// A little-endian CDR (XCDR1) writer: the reference the samples are compared with.
struct Cdr {
  std::vector<unsigned char> bytes{0x00, 0x01, 0x00, 0x00};  // encapsulation: CDR_LE, options 0
  void align(std::size_t n) {
    while ((bytes.size() - 4) % n != 0) bytes.push_back(0);
  }
  template <class T>
  void put(T v) {
    align(sizeof(T));
    unsigned char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    bytes.insert(bytes.end(), b, b + sizeof(T));
  }
  void put_string(const std::string& s) {
    put<std::uint32_t>(static_cast<std::uint32_t>(s.size() + 1));
    bytes.insert(bytes.end(), s.begin(), s.end());
    bytes.push_back(0);
  }
};

/// An in-process writer/reader pair on a loopback-only domain; returns the sample's bytes.
template <class T>
std::vector<unsigned char> serialised(const dds_topic_descriptor_t* desc, const T& sample, const QosProfile& qos) {
  static const std::string config =
      "<CycloneDDS><Domain id=\"any\"><General><Interfaces><NetworkInterface address=\"127.0.0.1\"/></Interfaces>"
      "<AllowMulticast>false</AllowMulticast></General></Domain></CycloneDDS>";
  Entity participant = make_participant(217, config);
  Entity topic(dds_create_topic(participant.get(), desc, "rt/wire_test", nullptr, nullptr), "topic");
  Qos q;
  fill_qos(qos, q.get());
  Entity writer(dds_create_writer(participant.get(), topic.get(), q.get(), nullptr), "writer");
  Entity reader(dds_create_reader(participant.get(), topic.get(), q.get(), nullptr), "reader");
  check(dds_write(writer.get(), &sample), "write");
  struct ddsi_serdata* data = nullptr;
  dds_sample_info_t info;
  for (int i = 0; i < 200; ++i) {
    if (dds_takecdr(reader.get(), &data, 1, &info, DDS_ANY_STATE) == 1) break;
    dds_sleepfor(DDS_MSECS(5));
  }
  EXPECT_NE(data, nullptr) << "no sample read back";
  if (!data) return {};
  std::vector<unsigned char> out(ddsi_serdata_size(data));
  ddsi_serdata_to_ser(data, 0, out.size(), out.data());
  ddsi_serdata_unref(data);
  return out;
}

/// The payload is padded to a multiple of 4 on the wire, and the encapsulation options'
/// last two bits count that padding (XTypes 1.3, 7.6.3.1.2; readers ignore them).
void expect_bytes(const std::vector<unsigned char>& got, const std::vector<unsigned char>& want) {
  ASSERT_GE(got.size(), want.size());
  const std::size_t padding = got.size() - want.size();
  EXPECT_LE(padding, 3u) << "more than alignment padding at the end";
  EXPECT_EQ((got.size() - 4) % 4, 0u);
  EXPECT_EQ(got[3], padding) << "encapsulation options: the padding count";
  for (std::size_t i = 0; i < want.size(); ++i) {
    if (i == 3) continue;
    ASSERT_EQ(got[i], want[i]) << "byte " << i;
  }
}

TEST(WireFormat, PoseStampedIsRos2sXcdr1Layout) {
  geometry_msgs_msg_dds__PoseStamped_ m{};
  m.header.stamp = {1797729484, 844595135};
  std::string frame = "suralp/head_camera_optical_frame";
  m.header.frame_id = frame.data();
  m.pose.position = {0.08, 0.06, 1.09};
  m.pose.orientation = {0.99, 0.027, -0.06, -0.12};
  Cdr want;
  want.put<std::int32_t>(1797729484);
  want.put<std::uint32_t>(844595135);
  want.put_string(frame);
  for (double v : {0.08, 0.06, 1.09, 0.99, 0.027, -0.06, -0.12}) want.put<double>(v);  // doubles aligned to 8
  expect_bytes(serialised(&geometry_msgs_msg_dds__PoseStamped__desc, m, sensor_qos(0, 0)), want.bytes);
}

TEST(WireFormat, CameraInfoIsRos2sXcdr1Layout) {
  v1::CameraInfo info;
  info.set_width_px(640);
  info.set_height_px(480);
  info.set_fx_px(600);
  info.set_fy_px(600);
  info.set_cx_px(319.5);
  info.set_cy_px(239.5);
  for (double d : {-0.12, 0.08, 0.0005, -0.0003, 0.0}) info.add_distortion(d);
  RosCameraInfo c;
  to_ros(info, "cam", 3000000001, c);
  Cdr want;
  want.put<std::int32_t>(3);
  want.put<std::uint32_t>(1);
  want.put_string("cam");
  want.put<std::uint32_t>(480);  // height before width, as in sensor_msgs/CameraInfo
  want.put<std::uint32_t>(640);
  want.put_string("plumb_bob");
  want.put<std::uint32_t>(5);
  for (double d : {-0.12, 0.08, 0.0005, -0.0003, 0.0}) want.put<double>(d);
  for (double k : {600.0, 0.0, 319.5, 0.0, 600.0, 239.5, 0.0, 0.0, 1.0}) want.put<double>(k);
  for (int i = 0; i < 9; ++i) want.put<double>(i % 4 == 0 ? 1.0 : 0.0);
  for (double p : {600.0, 0.0, 319.5, 0.0, 0.0, 600.0, 239.5, 0.0, 0.0, 0.0, 1.0, 0.0}) want.put<double>(p);
  want.put<std::uint32_t>(0);  // binning
  want.put<std::uint32_t>(0);
  for (int i = 0; i < 4; ++i) want.put<std::uint32_t>(0);  // roi
  want.bytes.push_back(0);                                 // roi.do_rectify
  expect_bytes(serialised(&sensor_msgs_msg_dds__CameraInfo__desc, c.msg, latched_qos()), want.bytes);
}

TEST(WireFormat, JointStateSequencesOfStringsAndDoubles) {
  v1::RobotState s;
  s.add_q_neck_rad(0.25);
  s.add_q_neck_rad(-0.5);
  s.set_gripper_opening_m(0.07);
  RosJointState j;
  to_ros(s, control::suralp_description(), 0, j);
  Cdr want;
  want.put<std::int32_t>(0);
  want.put<std::uint32_t>(0);
  want.put_string("");
  want.put<std::uint32_t>(3);
  want.put_string("neck_pan");
  want.put_string("neck_tilt");
  want.put_string(j.names[2]);
  want.put<std::uint32_t>(3);
  for (double v : {0.25, -0.5, 0.07}) want.put<double>(v);
  want.put<std::uint32_t>(0);  // velocity
  want.put<std::uint32_t>(0);  // effort
  expect_bytes(serialised(&sensor_msgs_msg_dds__JointState__desc, j.msg, sensor_qos(0, 0)), want.bytes);
}

}  // namespace
}  // namespace vgrasp::dds_bridge
