// UR RTDE wire protocol, version 2: package types, data types, big-endian (de)serialisation
// and a stream parser that survives packets split or coalesced across reads.
// Byte layout: /work/shared/docs/RTDE.md. Everything here is pure (no I/O) and thread-compatible
// (distinct objects may be used from distinct threads; one object from one thread at a time).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "forceverify/status.h"

namespace forceverify::rtde {

inline constexpr uint16_t kProtocolVersion = 2;
inline constexpr uint16_t kDefaultPort = 30004;
inline constexpr size_t kHeaderSize = 3;           // uint16 size, uint8 type
inline constexpr size_t kMaxVariableListBytes = 2048;  // limit of the O request's name list

// Package types; the value is the byte on the wire.
enum class PackageType : uint8_t {
  kRequestProtocolVersion = 86,  // 'V'
  kGetUrControlVersion = 118,    // 'v'
  kTextMessage = 77,             // 'M'
  kDataPackage = 85,             // 'U'
  kSetupOutputs = 79,            // 'O'
  kSetupInputs = 73,             // 'I'
  kStart = 83,                   // 'S'
  kPause = 80,                   // 'P'
};

// "V", "v", ... or "0x12" for an unknown byte.
std::string PackageTypeName(uint8_t type);

// RTDE data types. The order equals the alternatives of Value (Value::index() == DataType).
enum class DataType {
  kBool = 0,       // u8, 0 or 1
  kUint8,          // u8
  kUint32,         // u32
  kUint64,         // u64
  kInt32,          // i32
  kDouble,         // IEEE-754 binary64
  kVector3d,       // 3 x f64
  kVector6d,       // 6 x f64
  kVector6Int32,   // 6 x i32
  kVector6Uint32,  // 6 x u32
};

// One value of a data package. Doubles travel bit for bit (no conversion).
using Value = std::variant<bool, uint8_t, uint32_t, uint64_t, int32_t, double, std::array<double, 3>,
                           std::array<double, 6>, std::array<int32_t, 6>, std::array<uint32_t, 6>>;

std::string_view DataTypeName(DataType type);  // "BOOL", "VECTOR6D", ...
Result<DataType> ParseDataType(std::string_view name);  // inverse; InvalidArgument otherwise
size_t DataTypeSize(DataType type);                // bytes on the wire
inline DataType TypeOf(const Value& value) { return static_cast<DataType>(value.index()); }
Value ZeroValue(DataType type);                    // a value of that type, all zeros / false

// The type of a controller output variable by name (the e-series output table: timestamp,
// actual_TCP_force, ft_raw_wrench, actual_TCP_pose, robot_mode, runtime_state, safety_mode,
// actual_digital_output_bits, output_int_register_0..47, output_bit_register_64..127, ...);
// nullopt for a name the controller would answer with NOT_FOUND.
std::optional<DataType> OutputVariableType(std::string_view name);

// One framed package: type byte and the payload after the 3-byte header.
struct Packet {
  uint8_t type = 0;
  std::vector<uint8_t> payload;
};

// Whole packet bytes (header included) for a type and payload. InvalidArgument when the
// packet would not fit the uint16 size field.
Result<std::vector<uint8_t>> EncodePacket(PackageType type, std::span<const uint8_t> payload);

// --- Client -> controller ---
std::vector<uint8_t> EncodeRequestProtocolVersion(uint16_t version);  // 00 05 56 00 02
std::vector<uint8_t> EncodeGetUrControlVersion();                     // 00 03 76
// frequency in Hz (> 0), names joined by ','. InvalidArgument when the list exceeds 2048 bytes
// or a name is empty or contains ','.
Result<std::vector<uint8_t>> EncodeSetupOutputs(double frequency_hz,
                                                std::span<const std::string> names);
std::vector<uint8_t> EncodeStart();  // 00 03 53
std::vector<uint8_t> EncodePause();  // 00 03 50

// --- Controller -> client ---
std::vector<uint8_t> EncodeAcceptedReply(PackageType type, bool accepted);  // V, S, P replies
struct ControllerVersion {
  uint32_t major = 0, minor = 0, bugfix = 0, build = 0;
  bool is_cb3() const { return major <= 3; }
  double max_frequency_hz() const { return is_cb3() ? 125.0 : 500.0; }
  std::string ToString() const;  // "5.12.2.0"
};
std::vector<uint8_t> EncodeControllerVersion(const ControllerVersion& version);
// recipe_id 0 = unusable recipe; types are DataTypeName()s or "NOT_FOUND", joined by ','.
Result<std::vector<uint8_t>> EncodeSetupOutputsReply(uint8_t recipe_id,
                                                     std::span<const std::string> types);
// level: 0 exception, 1 error, 2 warning, 3 info. Message and source are cut at 255 bytes.
std::vector<uint8_t> EncodeTextMessage(std::string_view message, std::string_view source,
                                       uint8_t level);
// Values in recipe order.
Result<std::vector<uint8_t>> EncodeDataPackage(uint8_t recipe_id, std::span<const Value> values);

// --- Decoding payloads (Packet::payload) ---
// Every decoder returns Corruption naming the package type, the field and the byte count when
// the payload is short or has trailing bytes.
Result<bool> DecodeAccepted(const Packet& packet);
Result<uint16_t> DecodeRequestProtocolVersion(const Packet& packet);
Result<ControllerVersion> DecodeControllerVersion(const Packet& packet);
struct SetupOutputsRequest {
  double frequency_hz = 0.0;
  std::vector<std::string> names;  // an empty last name (trailing comma) is dropped
};
Result<SetupOutputsRequest> DecodeSetupOutputs(const Packet& packet);
struct SetupOutputsReply {
  uint8_t recipe_id = 0;
  std::vector<std::string> types;  // "DOUBLE", "VECTOR6D", "NOT_FOUND", ...
};
Result<SetupOutputsReply> DecodeSetupOutputsReply(const Packet& packet);
struct TextMessage {
  std::string message;
  std::string source;
  uint8_t level = 3;  // 0 exception, 1 error, 2 warning, 3 info
};
Result<TextMessage> DecodeTextMessage(const Packet& packet);
struct DataPackage {
  uint8_t recipe_id = 0;
  std::vector<Value> values;  // in recipe order
};
// types: the recipe's types in order; the payload must hold exactly those.
Result<DataPackage> DecodeDataPackage(const Packet& packet, std::span<const DataType> types);

// Frames packets out of a byte stream. Feed() any number of bytes (a packet may be split over
// many calls, or many packets arrive in one), then call Next() until it yields nullopt.
class PacketParser {
 public:
  void Feed(std::span<const uint8_t> bytes);
  // The next complete packet, nullopt if more bytes are needed, or Corruption when a header
  // announces fewer than 3 bytes (the stream cannot be re-synchronised after that).
  Result<std::optional<Packet>> Next();
  size_t buffered_bytes() const { return buffer_.size() - read_pos_; }
  uint64_t stream_offset() const { return consumed_; }  // bytes consumed by whole packets

 private:
  std::vector<uint8_t> buffer_;
  size_t read_pos_ = 0;
  uint64_t consumed_ = 0;
};

}  // namespace forceverify::rtde
