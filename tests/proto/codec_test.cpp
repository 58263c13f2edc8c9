#include "vgrasp/proto/codec.hpp"

#include <random>

#include <google/protobuf/io/coded_stream.h>
#include <google/protobuf/io/zero_copy_stream_impl_lite.h>
#include <google/protobuf/util/delimited_message_util.h>
#include <gtest/gtest.h>

namespace vgrasp::proto {
namespace {

v1::Envelope observation(std::uint64_t seq) {
  v1::Envelope e;
  auto* o = e.mutable_marker_observation();
  o->set_frame_sequence(seq);
  o->set_capture_time_ns(1'000'000 * static_cast<std::int64_t>(seq));
  o->set_status(v1::FOUND);
  for (int i = 0; i < 4; ++i) o->add_corners()->set_label(static_cast<std::uint32_t>(i + 1));
  o->set_lost_reason(std::string(seq % 300, 'x'));  // varied sizes, some with 2-byte prefixes
  return e;
}

std::vector<v1::Envelope> decode_all(FrameDecoder& d) {
  std::vector<v1::Envelope> out;
  v1::Envelope e;
  while (d.next(e) == FrameDecoder::Status::kFrame) out.push_back(e);
  return out;
}

TEST(FrameCodec, MatchesProtobufDelimitedFormat) {
  const v1::Envelope e = observation(200);
  std::string ours = encode_delimited(e);
  std::string theirs;
  {
    google::protobuf::io::StringOutputStream os(&theirs);
    ASSERT_TRUE(google::protobuf::util::SerializeDelimitedToZeroCopyStream(e, &os));
  }
  EXPECT_EQ(ours, theirs);
  google::protobuf::io::ArrayInputStream is(ours.data(), static_cast<int>(ours.size()));
  v1::Envelope back;
  bool clean_eof = false;
  ASSERT_TRUE(google::protobuf::util::ParseDelimitedFromZeroCopyStream(&back, &is, &clean_eof));
  EXPECT_EQ(back.marker_observation().frame_sequence(), 200u);
}

TEST(FrameCodec, DecodesWhenSplitAtEveryByteBoundary) {
  std::string stream;
  for (std::uint64_t s = 1; s <= 3; ++s) append_delimited(observation(s * 100), stream);
  for (std::size_t cut = 0; cut <= stream.size(); ++cut) {
    FrameDecoder d;
    d.feed(stream.data(), cut);
    auto first = decode_all(d);
    d.feed(stream.data() + cut, stream.size() - cut);
    auto rest = decode_all(d);
    ASSERT_EQ(first.size() + rest.size(), 3u) << "cut at " << cut;
    first.insert(first.end(), rest.begin(), rest.end());
    for (std::size_t i = 0; i < 3; ++i)
      EXPECT_EQ(first[i].marker_observation().frame_sequence(), (i + 1) * 100);
    EXPECT_EQ(d.buffered_bytes(), 0u);
    EXPECT_EQ(d.finish(), FrameDecoder::Status::kNeedMore);
  }
}

TEST(FrameCodec, DecodesOneByteAtATime) {
  std::string stream;
  for (std::uint64_t s = 1; s <= 50; ++s) append_delimited(observation(s), stream);
  FrameDecoder d;
  std::vector<v1::Envelope> got;
  for (char c : stream) {
    d.feed(&c, 1);
    auto part = decode_all(d);
    got.insert(got.end(), part.begin(), part.end());
  }
  ASSERT_EQ(got.size(), 50u);
  for (std::size_t i = 0; i < got.size(); ++i) EXPECT_EQ(got[i].marker_observation().frame_sequence(), i + 1);
  EXPECT_EQ(d.consumed_bytes(), stream.size());
}

TEST(FrameCodec, DecodesSeveralMessagesInOneRead) {
  std::string stream;
  for (std::uint64_t s = 1; s <= 10; ++s) append_delimited(observation(s), stream);
  FrameDecoder d;
  d.feed(stream);
  EXPECT_EQ(decode_all(d).size(), 10u);
}

TEST(FrameCodec, EmptyEnvelopeIsAZeroLengthFrame) {
  FrameDecoder d;
  d.feed(encode_delimited(v1::Envelope{}));
  v1::Envelope e;
  ASSERT_EQ(d.next(e), FrameDecoder::Status::kFrame);
  EXPECT_EQ(e.payload_case(), v1::Envelope::PAYLOAD_NOT_SET);
}

TEST(FrameCodec, TruncatedVarintAtEndOfStreamIsAnError) {
  FrameDecoder d;
  const char partial[] = {'\x80', '\x80'};
  d.feed(partial, sizeof partial);
  v1::Envelope e;
  EXPECT_EQ(d.next(e), FrameDecoder::Status::kNeedMore);
  EXPECT_EQ(d.finish(), FrameDecoder::Status::kError);
  EXPECT_EQ(d.failure().code, DecodeError::kTruncated);
}

TEST(FrameCodec, TruncatedBodyAtEndOfStreamIsAnError) {
  std::string s = encode_delimited(observation(42));
  s.resize(s.size() - 3);
  FrameDecoder d;
  d.feed(s);
  v1::Envelope e;
  EXPECT_EQ(d.next(e), FrameDecoder::Status::kNeedMore);
  EXPECT_EQ(d.finish(), FrameDecoder::Status::kError);
  EXPECT_EQ(d.failure().code, DecodeError::kTruncated);
  EXPECT_NE(d.failure().message.find("offset 0"), std::string::npos) << d.failure().message;
}

TEST(FrameCodec, OverLongLengthIsRejectedBeforeTheBodyArrives) {
  FrameDecoder d(1024);
  std::string s;
  // 1 GiB declared: varint 0x80 0x80 0x80 0x80 0x04.
  s += "\x80\x80\x80\x80\x04";
  d.feed(s);
  v1::Envelope e;
  ASSERT_EQ(d.next(e), FrameDecoder::Status::kError);
  EXPECT_EQ(d.failure().code, DecodeError::kMessageTooLarge);
  EXPECT_EQ(d.failure().declared_length, 1ull << 30);
  EXPECT_LT(d.buffered_bytes(), 16u);
}

TEST(FrameCodec, PartialPrefixAlreadyAboveMaximumIsRejected) {
  FrameDecoder d(100);
  d.feed("\xff\xff", 2);  // at least 16383 bytes, more to come
  v1::Envelope e;
  EXPECT_EQ(d.next(e), FrameDecoder::Status::kError);
  EXPECT_EQ(d.failure().code, DecodeError::kMessageTooLarge);
}

TEST(FrameCodec, ElevenByteVarintIsRejected) {
  FrameDecoder d(std::numeric_limits<std::size_t>::max());
  d.feed(std::string(11, '\x80'));
  v1::Envelope e;
  ASSERT_EQ(d.next(e), FrameDecoder::Status::kError);
  EXPECT_EQ(d.failure().code, DecodeError::kVarintTooLong);
}

TEST(FrameCodec, TenByteVarintWithBitsAbove63IsRejected) {
  // 10 bytes, the last one 0x02: bit 64 of the length. Read modulo 2^64 it is a 5-byte
  // frame, and protobuf 3.21's C++ reader does read it so (checked here, so that a
  // change there shows); a length that does not fit 64 bits is malformed, and we refuse it.
  const std::string prefix("\x85\x80\x80\x80\x80\x80\x80\x80\x80\x02", 10);
  {
    google::protobuf::io::ArrayInputStream raw(prefix.data(), static_cast<int>(prefix.size()));
    google::protobuf::io::CodedInputStream in(&raw);
    std::uint64_t v = 0;
    EXPECT_TRUE(in.ReadVarint64(&v) && v == 5) << "protobuf's reading changed: " << v;
  }
  FrameDecoder d(std::numeric_limits<std::size_t>::max());
  d.feed(prefix + "\x08\x01\x10\x02\x18");
  v1::Envelope e;
  ASSERT_EQ(d.next(e), FrameDecoder::Status::kError);
  EXPECT_EQ(d.failure().code, DecodeError::kVarintTooLong);
  EXPECT_NE(d.failure().message.find("overflows 64 bits"), std::string::npos) << d.failure().message;
  // The largest 10-byte varint that fits (last byte 0x01) is a length, and too large.
  FrameDecoder big(1u << 20);
  big.feed(std::string("\xff\xff\xff\xff\xff\xff\xff\xff\xff\x01", 10));
  ASSERT_EQ(big.next(e), FrameDecoder::Status::kError);
  EXPECT_EQ(big.failure().code, DecodeError::kMessageTooLarge);
}

TEST(FrameCodec, GarbageBodyIsMalformedAndNamesTheOffset) {
  std::string s = encode_delimited(observation(1));
  const std::uint64_t second = s.size();
  s += "\x05\xff\xff\xff\xff\xff";  // 5-byte body that is not a valid message
  FrameDecoder d;
  d.feed(s);
  v1::Envelope e;
  ASSERT_EQ(d.next(e), FrameDecoder::Status::kFrame);
  ASSERT_EQ(d.next(e), FrameDecoder::Status::kError);
  EXPECT_EQ(d.failure().code, DecodeError::kMalformedMessage);
  EXPECT_EQ(d.failure().stream_offset, second);
  // An errored decoder stays errored.
  d.feed(encode_delimited(observation(2)));
  EXPECT_EQ(d.next(e), FrameDecoder::Status::kError);
}

TEST(FrameCodec, RandomGarbageNeverCrashesAndEndsInErrorOrNeedMore) {
  std::mt19937 rng(1234);
  for (int trial = 0; trial < 2000; ++trial) {
    std::string junk(1 + rng() % 200, '\0');
    for (char& c : junk) c = static_cast<char>(rng());
    FrameDecoder d(4096);
    d.feed(junk);
    v1::Envelope e;
    int frames = 0;
    FrameDecoder::Status s;
    while ((s = d.next(e)) == FrameDecoder::Status::kFrame) ++frames;
    EXPECT_LE(static_cast<std::size_t>(frames), junk.size());
    EXPECT_TRUE(s == FrameDecoder::Status::kNeedMore || s == FrameDecoder::Status::kError);
  }
}

TEST(FrameCodec, RawFramesReframeByteForByte) {
  std::string stream;
  for (std::uint64_t s = 1; s <= 5; ++s) append_delimited(observation(s * 37), stream);
  FrameDecoder d;
  d.feed(stream);
  std::string body, again;
  while (d.next_raw(body) == FrameDecoder::Status::kFrame) append_frame(body, again);
  EXPECT_EQ(again, stream);
}

}  // namespace
}  // namespace vgrasp::proto
