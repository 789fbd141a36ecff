// RTDE wire format: golden bytes from /work/shared/docs/RTDE.md, (de)serialisation round trips,
// and the stream parser on split and coalesced byte streams.
#include "forceverify/rtde/protocol.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <random>

namespace forceverify::rtde {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

std::vector<uint8_t> Bytes(std::initializer_list<int> b) {
  std::vector<uint8_t> out;
  for (int x : b) out.push_back(static_cast<uint8_t>(x));
  return out;
}

std::vector<uint8_t> Concat(std::vector<std::vector<uint8_t>> parts) {
  std::vector<uint8_t> out;
  for (auto& p : parts) out.insert(out.end(), p.begin(), p.end());
  return out;
}

Packet ParseOne(const std::vector<uint8_t>& bytes) {
  PacketParser parser;
  parser.Feed(bytes);
  auto p = parser.Next();
  EXPECT_TRUE(p.has_value());
  EXPECT_TRUE(p->has_value());
  EXPECT_EQ(parser.buffered_bytes(), 0u);
  return **p;
}

TEST(RtdeProtocolTest, HandshakeGoldenBytes) {
  EXPECT_EQ(EncodeRequestProtocolVersion(2), Bytes({0x00, 0x05, 0x56, 0x00, 0x02}));
  EXPECT_EQ(EncodeAcceptedReply(PackageType::kRequestProtocolVersion, true),
            Bytes({0x00, 0x04, 0x56, 0x01}));
  EXPECT_EQ(EncodeGetUrControlVersion(), Bytes({0x00, 0x03, 0x76}));
  EXPECT_EQ(EncodeControllerVersion({5, 12, 2, 0}),
            Bytes({0x00, 0x13, 0x76, 0, 0, 0, 5, 0, 0, 0, 0x0C, 0, 0, 0, 2, 0, 0, 0, 0}));
  EXPECT_EQ(EncodeStart(), Bytes({0x00, 0x03, 0x53}));
  EXPECT_EQ(EncodeAcceptedReply(PackageType::kStart, true), Bytes({0x00, 0x04, 0x53, 0x01}));
  EXPECT_EQ(EncodePause(), Bytes({0x00, 0x03, 0x50}));
}

TEST(RtdeProtocolTest, SetupOutputsGoldenBytes) {
  const std::vector<std::string> names = {"timestamp", "actual_TCP_force"};
  auto o = EncodeSetupOutputs(500.0, names);
  ASSERT_TRUE(o.has_value()) << o.error().ToString();
  ASSERT_EQ(o->size(), 37u);
  EXPECT_EQ(std::vector<uint8_t>(o->begin(), o->begin() + 14),
            Bytes({0x00, 0x25, 0x4F, 0x40, 0x7F, 0x40, 0, 0, 0, 0, 0, 0x74, 0x69, 0x6D}));
  EXPECT_EQ(std::string(o->begin() + 11, o->end()), "timestamp,actual_TCP_force");
  auto o125 = EncodeSetupOutputs(125.0, names);
  EXPECT_EQ(std::vector<uint8_t>(o125->begin() + 3, o125->begin() + 11),
            Bytes({0x40, 0x5F, 0x40, 0, 0, 0, 0, 0}));

  const std::vector<std::string> types = {"DOUBLE", "VECTOR6D"};
  auto reply = EncodeSetupOutputsReply(1, types);
  ASSERT_TRUE(reply.has_value());
  EXPECT_EQ(reply->size(), 0x13u);
  EXPECT_EQ(std::vector<uint8_t>(reply->begin(), reply->begin() + 4), Bytes({0x00, 0x13, 0x4F, 0x01}));
  auto decoded = DecodeSetupOutputsReply(ParseOne(*reply));
  ASSERT_TRUE(decoded.has_value());
  EXPECT_EQ(decoded->recipe_id, 1);
  EXPECT_THAT(decoded->types, ElementsAre("DOUBLE", "VECTOR6D"));
}

TEST(RtdeProtocolTest, SetupOutputsRejectsBadNames) {
  const std::vector<std::string> comma = {"timestamp", "a,b"};
  auto e = EncodeSetupOutputs(500.0, comma);
  ASSERT_FALSE(e.has_value());
  EXPECT_EQ(e.error().code, ErrorCode::kInvalidArgument);
  EXPECT_THAT(e.error().message, HasSubstr("name 1 'a,b'"));
  std::vector<std::string> many(300, "actual_TCP_force");
  auto big = EncodeSetupOutputs(500.0, many);
  ASSERT_FALSE(big.has_value());
  EXPECT_THAT(big.error().message, HasSubstr("at most 2048"));
  const std::vector<std::string> one = {"timestamp"};
  EXPECT_FALSE(EncodeSetupOutputs(0.0, one).has_value());
}

TEST(RtdeProtocolTest, SetupOutputsRequestIgnoresTrailingComma) {
  Packet p;
  p.type = static_cast<uint8_t>(PackageType::kSetupOutputs);
  p.payload = Bytes({0x40, 0x7F, 0x40, 0, 0, 0, 0, 0});
  const std::string names = "timestamp,actual_TCP_force,";
  p.payload.insert(p.payload.end(), names.begin(), names.end());
  auto req = DecodeSetupOutputs(p);
  ASSERT_TRUE(req.has_value());
  EXPECT_EQ(req->frequency_hz, 500.0);
  EXPECT_THAT(req->names, ElementsAre("timestamp", "actual_TCP_force"));
}

TEST(RtdeProtocolTest, DataPackageGoldenBytes) {
  std::array<double, 6> force{};
  force[2] = -12.5;
  const std::vector<Value> values = {1234.5, force};
  auto bytes = EncodeDataPackage(1, values);
  ASSERT_TRUE(bytes.has_value());
  std::vector<uint8_t> expected = Bytes({0x00, 0x3C, 0x55, 0x01, 0x40, 0x93, 0x4A, 0, 0, 0, 0, 0});
  expected.resize(expected.size() + 16, 0);
  const auto fz = Bytes({0xC0, 0x29, 0, 0, 0, 0, 0, 0});
  expected.insert(expected.end(), fz.begin(), fz.end());
  expected.resize(expected.size() + 24, 0);
  EXPECT_EQ(*bytes, expected);
  EXPECT_EQ(bytes->size(), 60u);
}

TEST(RtdeProtocolTest, EveryTypeRoundTripsBitForBit) {
  const std::vector<Value> values = {
      true,
      uint8_t{200},
      uint32_t{0xDEADBEEF},
      uint64_t{0x0123456789ABCDEFull},
      int32_t{-7},
      -0.0,
      std::array<double, 3>{4.9406564584124654e-324, -1e300, 0.1},
      std::array<double, 6>{1.0 / 3.0, -2.5, std::numeric_limits<double>::infinity(), 0, 1e-10, 7},
      std::array<int32_t, 6>{-1, 2, -3, 4, INT32_MIN, INT32_MAX},
      std::array<uint32_t, 6>{0, 1, 2, 3, 4, UINT32_MAX},
  };
  std::vector<DataType> types;
  size_t payload = 1;
  for (const Value& v : values) {
    types.push_back(TypeOf(v));
    payload += DataTypeSize(TypeOf(v));
  }
  auto bytes = EncodeDataPackage(9, values);
  ASSERT_TRUE(bytes.has_value());
  EXPECT_EQ(bytes->size(), payload + kHeaderSize);
  auto decoded = DecodeDataPackage(ParseOne(*bytes), types);
  ASSERT_TRUE(decoded.has_value()) << decoded.error().ToString();
  EXPECT_EQ(decoded->recipe_id, 9);
  ASSERT_EQ(decoded->values.size(), values.size());
  for (size_t i = 0; i < values.size(); ++i) EXPECT_EQ(decoded->values[i], values[i]) << i;
  EXPECT_TRUE(std::signbit(std::get<double>(decoded->values[5])));
}

TEST(RtdeProtocolTest, DataPackageSizeMismatchIsCorruption) {
  const std::vector<Value> values = {1.0, std::array<double, 6>{}};
  auto bytes = *EncodeDataPackage(1, values);
  const std::vector<DataType> more = {DataType::kDouble, DataType::kVector6d, DataType::kInt32};
  auto shortp = DecodeDataPackage(ParseOne(bytes), more);
  ASSERT_FALSE(shortp.has_value());
  EXPECT_EQ(shortp.error().code, ErrorCode::kCorruption);
  EXPECT_THAT(shortp.error().message, HasSubstr("field #2 (INT32) needs 4 bytes at offset 57"));
  const std::vector<DataType> fewer = {DataType::kDouble};
  auto trailing = DecodeDataPackage(ParseOne(bytes), fewer);
  ASSERT_FALSE(trailing.has_value());
  EXPECT_THAT(trailing.error().message, HasSubstr("48 trailing bytes"));
}

TEST(RtdeProtocolTest, TextMessageRoundTrip) {
  auto bytes = EncodeTextMessage("Protective stop", "Controller", 1);
  auto m = DecodeTextMessage(ParseOne(bytes));
  ASSERT_TRUE(m.has_value());
  EXPECT_EQ(m->message, "Protective stop");
  EXPECT_EQ(m->source, "Controller");
  EXPECT_EQ(m->level, 1);
  Packet truncated = ParseOne(bytes);
  truncated.payload.pop_back();
  auto bad = DecodeTextMessage(truncated);
  ASSERT_FALSE(bad.has_value());
  EXPECT_THAT(bad.error().message, HasSubstr("warning_level"));
}

TEST(RtdeProtocolTest, OutputVariableTable) {
  EXPECT_EQ(OutputVariableType("timestamp"), DataType::kDouble);
  EXPECT_EQ(OutputVariableType("actual_TCP_force"), DataType::kVector6d);
  EXPECT_EQ(OutputVariableType("ft_raw_wrench"), DataType::kVector6d);
  EXPECT_EQ(OutputVariableType("robot_mode"), DataType::kInt32);
  EXPECT_EQ(OutputVariableType("runtime_state"), DataType::kUint32);
  EXPECT_EQ(OutputVariableType("actual_digital_output_bits"), DataType::kUint64);
  EXPECT_EQ(OutputVariableType("output_int_register_0"), DataType::kInt32);
  EXPECT_EQ(OutputVariableType("output_int_register_47"), DataType::kInt32);
  EXPECT_EQ(OutputVariableType("output_int_register_48"), std::nullopt);
  EXPECT_EQ(OutputVariableType("output_int_register_07"), std::nullopt);
  EXPECT_EQ(OutputVariableType("output_bit_register_63"), std::nullopt);
  EXPECT_EQ(OutputVariableType("output_bit_register_64"), DataType::kBool);
  EXPECT_EQ(OutputVariableType("actual_TCP_forse"), std::nullopt);
  for (int t = 0; t < 10; ++t) {
    auto type = static_cast<DataType>(t);
    EXPECT_EQ(ParseDataType(DataTypeName(type)), type);
    EXPECT_EQ(TypeOf(ZeroValue(type)), type);
  }
  EXPECT_FALSE(ParseDataType("NOT_FOUND").has_value());
}

// A stream mixing every server-side package kind, framed by the parser.
std::vector<std::vector<uint8_t>> ServerPackets() {
  std::vector<std::vector<uint8_t>> packets;
  packets.push_back(EncodeAcceptedReply(PackageType::kRequestProtocolVersion, true));
  packets.push_back(EncodeTextMessage("hello", "src", 3));
  packets.push_back(EncodeControllerVersion({5, 12, 2, 0}));
  for (int i = 0; i < 40; ++i) {
    const std::vector<Value> v = {1000.0 + 0.002 * i, std::array<double, 6>{1.0 * i, -2, 3, 4, 5, 6}};
    packets.push_back(*EncodeDataPackage(1, v));
    if (i % 7 == 3) packets.push_back(EncodeTextMessage(std::string(i, 'x'), "", 2));
  }
  return packets;
}

void ExpectFramed(const std::vector<std::vector<uint8_t>>& packets,
                  const std::vector<size_t>& chunk_sizes) {
  const std::vector<uint8_t> stream = Concat(packets);
  PacketParser parser;
  std::vector<std::vector<uint8_t>> got;
  size_t pos = 0, c = 0;
  while (pos < stream.size()) {
    const size_t n = std::min(chunk_sizes[c++ % chunk_sizes.size()], stream.size() - pos);
    parser.Feed(std::span<const uint8_t>(stream.data() + pos, n));
    pos += n;
    while (true) {
      auto p = parser.Next();
      ASSERT_TRUE(p.has_value()) << p.error().ToString();
      if (!p->has_value()) break;
      std::vector<uint8_t> whole = *EncodePacket(static_cast<PackageType>((*p)->type), (*p)->payload);
      got.push_back(std::move(whole));
    }
  }
  EXPECT_EQ(parser.buffered_bytes(), 0u);
  EXPECT_EQ(parser.stream_offset(), stream.size());
  ASSERT_EQ(got.size(), packets.size());
  for (size_t i = 0; i < packets.size(); ++i) EXPECT_EQ(got[i], packets[i]) << "packet " << i;
}

TEST(RtdePacketParserTest, ByteByByte) { ExpectFramed(ServerPackets(), {1}); }
TEST(RtdePacketParserTest, AllCoalesced) { ExpectFramed(ServerPackets(), {1u << 20}); }
TEST(RtdePacketParserTest, OddChunks) { ExpectFramed(ServerPackets(), {2, 1, 61, 3, 120, 59, 4}); }
TEST(RtdePacketParserTest, RandomChunks) {
  std::mt19937 rng(42);
  std::vector<size_t> sizes;
  for (int i = 0; i < 500; ++i) sizes.push_back(1 + rng() % 97);
  ExpectFramed(ServerPackets(), sizes);
}

TEST(RtdePacketParserTest, HeaderTooSmallIsCorruption) {
  PacketParser parser;
  parser.Feed(EncodeStart());
  parser.Feed(Bytes({0x00, 0x02, 0x53}));
  auto first = parser.Next();
  ASSERT_TRUE(first.has_value() && first->has_value());
  auto second = parser.Next();
  ASSERT_FALSE(second.has_value());
  EXPECT_EQ(second.error().code, ErrorCode::kCorruption);
  EXPECT_THAT(second.error().message, HasSubstr("offset 3: packet header announces 2 bytes"));
}

TEST(RtdePacketParserTest, IncompleteHeaderWaits) {
  PacketParser parser;
  parser.Feed(Bytes({0x00}));
  auto p = parser.Next();
  ASSERT_TRUE(p.has_value());
  EXPECT_FALSE(p->has_value());
  parser.Feed(Bytes({0x04, 0x53}));
  EXPECT_FALSE(parser.Next()->has_value());
  parser.Feed(Bytes({0x01}));
  auto done = parser.Next();
  ASSERT_TRUE(done->has_value());
  EXPECT_EQ((*done)->type, 0x53);
  EXPECT_EQ(DecodeAccepted(**done), true);
}

}  // namespace
}  // namespace forceverify::rtde
