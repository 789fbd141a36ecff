#include "forceverify/rtde/protocol.h"

#include <bit>
#include <cstring>
#include <fmt/format.h>

namespace forceverify::rtde {
namespace {

constexpr std::array<std::string_view, 10> kTypeNames = {
    "BOOL",     "UINT8",    "UINT32",       "UINT64",       "INT32",
    "DOUBLE",   "VECTOR3D", "VECTOR6D",     "VECTOR6INT32", "VECTOR6UINT32"};
constexpr std::array<size_t, 10> kTypeSizes = {1, 1, 4, 8, 4, 8, 24, 48, 24, 24};

// Big-endian writer.
class Writer {
 public:
  void U8(uint8_t v) { out_.push_back(v); }
  void U16(uint16_t v) { Be(v); }
  void U32(uint32_t v) { Be(v); }
  void U64(uint64_t v) { Be(v); }
  void I32(int32_t v) { Be(static_cast<uint32_t>(v)); }
  void F64(double v) { Be(std::bit_cast<uint64_t>(v)); }
  void Bytes(std::string_view s) { out_.insert(out_.end(), s.begin(), s.end()); }
  std::vector<uint8_t> Take() { return std::move(out_); }

 private:
  template <typename T>
  void Be(T v) {
    for (int shift = static_cast<int>(sizeof(T) * 8) - 8; shift >= 0; shift -= 8) {
      out_.push_back(static_cast<uint8_t>(v >> shift));
    }
  }
  std::vector<uint8_t> out_;
};

// Big-endian reader over one payload; errors name the package and field.
class Reader {
 public:
  Reader(const Packet& p, std::string_view what) : data_(p.payload), what_(what) {}
  Result<uint8_t> U8(std::string_view field) { return Be<uint8_t>(field); }
  Result<uint16_t> U16(std::string_view field) { return Be<uint16_t>(field); }
  Result<uint32_t> U32(std::string_view field) { return Be<uint32_t>(field); }
  Result<uint64_t> U64(std::string_view field) { return Be<uint64_t>(field); }
  Result<int32_t> I32(std::string_view field) {
    auto v = Be<uint32_t>(field);
    if (!v) return std::unexpected(v.error());
    return static_cast<int32_t>(*v);
  }
  Result<double> F64(std::string_view field) {
    auto v = Be<uint64_t>(field);
    if (!v) return std::unexpected(v.error());
    return std::bit_cast<double>(*v);
  }
  Result<std::string> Str(size_t n, std::string_view field) {
    if (auto s = Need(n, field); !s) return std::unexpected(s.error());
    std::string out(reinterpret_cast<const char*>(data_.data() + pos_), n);
    pos_ += n;
    return out;
  }
  std::string Rest() {
    std::string out(reinterpret_cast<const char*>(data_.data() + pos_), data_.size() - pos_);
    pos_ = data_.size();
    return out;
  }
  Status End() const {
    if (pos_ != data_.size()) {
      return Corruption(fmt::format("{} package: {} trailing bytes after {} expected", what_,
                                    data_.size() - pos_, pos_));
    }
    return {};
  }

 private:
  Status Need(size_t n, std::string_view field) const {
    if (data_.size() - pos_ < n) {
      return Corruption(fmt::format("{} package: field {} needs {} bytes at offset {}, payload has {}",
                                    what_, field, n, pos_, data_.size()));
    }
    return {};
  }
  template <typename T>
  Result<T> Be(std::string_view field) {
    if (auto s = Need(sizeof(T), field); !s) return std::unexpected(s.error());
    T v = 0;
    for (size_t i = 0; i < sizeof(T); ++i) v = static_cast<T>((v << 8) | data_[pos_ + i]);
    pos_ += sizeof(T);
    return v;
  }
  std::span<const uint8_t> data_;
  std::string_view what_;
  size_t pos_ = 0;
};

std::vector<uint8_t> MustPacket(PackageType type, std::span<const uint8_t> payload) {
  // Only called with small fixed payloads.
  return *EncodePacket(type, payload);
}

std::vector<std::string> SplitCommas(const std::string& s) {
  std::vector<std::string> out;
  size_t start = 0;
  while (true) {
    const size_t comma = s.find(',', start);
    out.push_back(s.substr(start, comma == std::string::npos ? std::string::npos : comma - start));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  if (!out.empty() && out.back().empty()) out.pop_back();
  return out;
}

Result<std::string> JoinNames(std::span<const std::string> names, std::string_view what) {
  std::string joined;
  for (size_t i = 0; i < names.size(); ++i) {
    if (names[i].empty() || names[i].find(',') != std::string::npos) {
      return InvalidArgument(fmt::format("{}: name {} '{}' is empty or contains ','", what, i, names[i]));
    }
    if (i) joined += ',';
    joined += names[i];
  }
  if (joined.size() > kMaxVariableListBytes) {
    return InvalidArgument(fmt::format("{}: variable list is {} bytes, the controller accepts at most {}",
                                       what, joined.size(), kMaxVariableListBytes));
  }
  return joined;
}

}  // namespace

std::string PackageTypeName(uint8_t type) {
  switch (type) {
    case 86: case 118: case 77: case 85: case 79: case 73: case 83: case 80:
      return std::string(1, static_cast<char>(type));
    default:
      return fmt::format("0x{:02x}", type);
  }
}

std::string_view DataTypeName(DataType type) { return kTypeNames[static_cast<size_t>(type)]; }

Result<DataType> ParseDataType(std::string_view name) {
  for (size_t i = 0; i < kTypeNames.size(); ++i) {
    if (name == kTypeNames[i]) return static_cast<DataType>(i);
  }
  return InvalidArgument(fmt::format("unknown RTDE data type '{}'", name));
}

size_t DataTypeSize(DataType type) { return kTypeSizes[static_cast<size_t>(type)]; }

Value ZeroValue(DataType type) {
  switch (type) {
    case DataType::kBool: return false;
    case DataType::kUint8: return uint8_t{0};
    case DataType::kUint32: return uint32_t{0};
    case DataType::kUint64: return uint64_t{0};
    case DataType::kInt32: return int32_t{0};
    case DataType::kDouble: return 0.0;
    case DataType::kVector3d: return std::array<double, 3>{};
    case DataType::kVector6d: return std::array<double, 6>{};
    case DataType::kVector6Int32: return std::array<int32_t, 6>{};
    case DataType::kVector6Uint32: return std::array<uint32_t, 6>{};
  }
  return false;
}

std::optional<DataType> OutputVariableType(std::string_view name) {
  struct Entry {
    std::string_view name;
    DataType type;
  };
  static constexpr Entry kTable[] = {
      {"timestamp", DataType::kDouble},
      {"target_q", DataType::kVector6d},
      {"target_qd", DataType::kVector6d},
      {"target_qdd", DataType::kVector6d},
      {"target_current", DataType::kVector6d},
      {"target_moment", DataType::kVector6d},
      {"actual_q", DataType::kVector6d},
      {"actual_qd", DataType::kVector6d},
      {"actual_current", DataType::kVector6d},
      {"joint_control_output", DataType::kVector6d},
      {"actual_TCP_pose", DataType::kVector6d},
      {"actual_TCP_speed", DataType::kVector6d},
      {"actual_TCP_force", DataType::kVector6d},
      {"target_TCP_pose", DataType::kVector6d},
      {"target_TCP_speed", DataType::kVector6d},
      {"ft_raw_wrench", DataType::kVector6d},
      {"actual_digital_input_bits", DataType::kUint64},
      {"actual_digital_output_bits", DataType::kUint64},
      {"joint_temperatures", DataType::kVector6d},
      {"actual_execution_time", DataType::kDouble},
      {"robot_mode", DataType::kInt32},
      {"joint_mode", DataType::kVector6Int32},
      {"safety_mode", DataType::kInt32},
      {"safety_status", DataType::kInt32},
      {"actual_tool_accelerometer", DataType::kVector3d},
      {"speed_scaling", DataType::kDouble},
      {"target_speed_fraction", DataType::kDouble},
      {"actual_momentum", DataType::kDouble},
      {"actual_main_voltage", DataType::kDouble},
      {"actual_robot_voltage", DataType::kDouble},
      {"actual_robot_current", DataType::kDouble},
      {"actual_joint_voltage", DataType::kVector6d},
      {"runtime_state", DataType::kUint32},
      {"elbow_position", DataType::kVector3d},
      {"elbow_velocity", DataType::kVector3d},
      {"robot_status_bits", DataType::kUint32},
      {"safety_status_bits", DataType::kUint32},
      {"analog_io_types", DataType::kUint32},
      {"standard_analog_input0", DataType::kDouble},
      {"standard_analog_input1", DataType::kDouble},
      {"standard_analog_output0", DataType::kDouble},
      {"standard_analog_output1", DataType::kDouble},
      {"io_current", DataType::kDouble},
      {"tool_mode", DataType::kUint32},
      {"tool_analog_input0", DataType::kDouble},
      {"tool_analog_input1", DataType::kDouble},
      {"tool_output_voltage", DataType::kInt32},
      {"tool_output_current", DataType::kDouble},
      {"tool_temperature", DataType::kDouble},
      {"tcp_force_scalar", DataType::kDouble},
      {"output_bit_registers0_to_31", DataType::kUint32},
      {"output_bit_registers32_to_63", DataType::kUint32},
      {"payload", DataType::kDouble},
      {"payload_cog", DataType::kVector3d},
  };
  for (const Entry& e : kTable) {
    if (e.name == name) return e.type;
  }
  auto numbered = [&](std::string_view prefix, int lo, int hi) {
    if (!name.starts_with(prefix)) return false;
    const std::string_view digits = name.substr(prefix.size());
    if (digits.empty() || digits.size() > 3 || (digits.size() > 1 && digits[0] == '0')) return false;
    int n = 0;
    for (char c : digits) {
      if (c < '0' || c > '9') return false;
      n = n * 10 + (c - '0');
    }
    return n >= lo && n <= hi;
  };
  if (numbered("output_int_register_", 0, 47)) return DataType::kInt32;
  if (numbered("output_double_register_", 0, 47)) return DataType::kDouble;
  if (numbered("output_bit_register_", 64, 127)) return DataType::kBool;
  return std::nullopt;
}

Result<std::vector<uint8_t>> EncodePacket(PackageType type, std::span<const uint8_t> payload) {
  if (payload.size() + kHeaderSize > 0xFFFF) {
    return InvalidArgument(fmt::format("RTDE {} package of {} bytes exceeds the 65535-byte limit",
                                       PackageTypeName(static_cast<uint8_t>(type)),
                                       payload.size() + kHeaderSize));
  }
  Writer w;
  w.U16(static_cast<uint16_t>(payload.size() + kHeaderSize));
  w.U8(static_cast<uint8_t>(type));
  std::vector<uint8_t> out = w.Take();
  out.insert(out.end(), payload.begin(), payload.end());
  return out;
}

std::vector<uint8_t> EncodeRequestProtocolVersion(uint16_t version) {
  Writer w;
  w.U16(version);
  return MustPacket(PackageType::kRequestProtocolVersion, w.Take());
}

std::vector<uint8_t> EncodeGetUrControlVersion() {
  return MustPacket(PackageType::kGetUrControlVersion, {});
}

Result<std::vector<uint8_t>> EncodeSetupOutputs(double frequency_hz,
                                                std::span<const std::string> names) {
  if (!(frequency_hz > 0.0)) {
    return InvalidArgument(fmt::format("setup outputs: frequency {} Hz must be > 0", frequency_hz));
  }
  auto joined = JoinNames(names, "setup outputs");
  if (!joined) return std::unexpected(joined.error());
  Writer w;
  w.F64(frequency_hz);
  w.Bytes(*joined);
  return EncodePacket(PackageType::kSetupOutputs, w.Take());
}

std::vector<uint8_t> EncodeStart() { return MustPacket(PackageType::kStart, {}); }
std::vector<uint8_t> EncodePause() { return MustPacket(PackageType::kPause, {}); }

std::vector<uint8_t> EncodeAcceptedReply(PackageType type, bool accepted) {
  const uint8_t b = accepted ? 1 : 0;
  return MustPacket(type, std::span<const uint8_t>(&b, 1));
}

std::string ControllerVersion::ToString() const {
  return fmt::format("{}.{}.{}.{}", major, minor, bugfix, build);
}

std::vector<uint8_t> EncodeControllerVersion(const ControllerVersion& v) {
  Writer w;
  w.U32(v.major);
  w.U32(v.minor);
  w.U32(v.bugfix);
  w.U32(v.build);
  return MustPacket(PackageType::kGetUrControlVersion, w.Take());
}

Result<std::vector<uint8_t>> EncodeSetupOutputsReply(uint8_t recipe_id,
                                                     std::span<const std::string> types) {
  auto joined = JoinNames(types, "setup outputs reply");
  if (!joined) return std::unexpected(joined.error());
  Writer w;
  w.U8(recipe_id);
  w.Bytes(*joined);
  return EncodePacket(PackageType::kSetupOutputs, w.Take());
}

std::vector<uint8_t> EncodeTextMessage(std::string_view message, std::string_view source,
                                       uint8_t level) {
  message = message.substr(0, 255);
  source = source.substr(0, 255);
  Writer w;
  w.U8(static_cast<uint8_t>(message.size()));
  w.Bytes(message);
  w.U8(static_cast<uint8_t>(source.size()));
  w.Bytes(source);
  w.U8(level);
  return MustPacket(PackageType::kTextMessage, w.Take());
}

Result<std::vector<uint8_t>> EncodeDataPackage(uint8_t recipe_id, std::span<const Value> values) {
  Writer w;
  w.U8(recipe_id);
  for (const Value& value : values) {
    std::visit(
        [&w](const auto& v) {
          using T = std::decay_t<decltype(v)>;
          if constexpr (std::is_same_v<T, bool>) w.U8(v ? 1 : 0);
          else if constexpr (std::is_same_v<T, uint8_t>) w.U8(v);
          else if constexpr (std::is_same_v<T, uint32_t>) w.U32(v);
          else if constexpr (std::is_same_v<T, uint64_t>) w.U64(v);
          else if constexpr (std::is_same_v<T, int32_t>) w.I32(v);
          else if constexpr (std::is_same_v<T, double>) w.F64(v);
          else if constexpr (std::is_same_v<T, std::array<double, 3>> ||
                             std::is_same_v<T, std::array<double, 6>>) {
            for (double d : v) w.F64(d);
          } else if constexpr (std::is_same_v<T, std::array<int32_t, 6>>) {
            for (int32_t d : v) w.I32(d);
          } else {
            for (uint32_t d : v) w.U32(d);
          }
        },
        value);
  }
  return EncodePacket(PackageType::kDataPackage, w.Take());
}

Result<bool> DecodeAccepted(const Packet& packet) {
  Reader r(packet, PackageTypeName(packet.type));
  auto b = r.U8("accepted");
  if (!b) return std::unexpected(b.error());
  if (auto e = r.End(); !e) return std::unexpected(e.error());
  return *b != 0;
}

Result<uint16_t> DecodeRequestProtocolVersion(const Packet& packet) {
  Reader r(packet, "V");
  auto v = r.U16("protocol_version");
  if (!v) return std::unexpected(v.error());
  if (auto e = r.End(); !e) return std::unexpected(e.error());
  return *v;
}

Result<ControllerVersion> DecodeControllerVersion(const Packet& packet) {
  Reader r(packet, "v");
  ControllerVersion v;
  for (auto [field, name] : {std::pair{&v.major, "major"}, std::pair{&v.minor, "minor"},
                             std::pair{&v.bugfix, "bugfix"}, std::pair{&v.build, "build"}}) {
    auto x = r.U32(name);
    if (!x) return std::unexpected(x.error());
    *field = *x;
  }
  if (auto e = r.End(); !e) return std::unexpected(e.error());
  return v;
}

Result<SetupOutputsRequest> DecodeSetupOutputs(const Packet& packet) {
  Reader r(packet, "O");
  auto f = r.F64("frequency");
  if (!f) return std::unexpected(f.error());
  return SetupOutputsRequest{*f, SplitCommas(r.Rest())};
}

Result<SetupOutputsReply> DecodeSetupOutputsReply(const Packet& packet) {
  Reader r(packet, "O");
  auto id = r.U8("recipe_id");
  if (!id) return std::unexpected(id.error());
  return SetupOutputsReply{*id, SplitCommas(r.Rest())};
}

Result<TextMessage> DecodeTextMessage(const Packet& packet) {
  Reader r(packet, "M");
  TextMessage m;
  auto n = r.U8("message_length");
  if (!n) return std::unexpected(n.error());
  auto msg = r.Str(*n, "message");
  if (!msg) return std::unexpected(msg.error());
  auto sn = r.U8("source_length");
  if (!sn) return std::unexpected(sn.error());
  auto src = r.Str(*sn, "source");
  if (!src) return std::unexpected(src.error());
  auto level = r.U8("warning_level");
  if (!level) return std::unexpected(level.error());
  if (auto e = r.End(); !e) return std::unexpected(e.error());
  m.message = std::move(*msg);
  m.source = std::move(*src);
  m.level = *level;
  return m;
}

Result<DataPackage> DecodeDataPackage(const Packet& packet, std::span<const DataType> types) {
  Reader r(packet, "U");
  DataPackage out;
  auto id = r.U8("recipe_id");
  if (!id) return std::unexpected(id.error());
  out.recipe_id = *id;
  out.values.reserve(types.size());
  for (size_t i = 0; i < types.size(); ++i) {
    const std::string field = fmt::format("#{} ({})", i, DataTypeName(types[i]));
    Result<Value> v = [&]() -> Result<Value> {
      auto wrap = [](auto x) -> Result<Value> {
        if (!x) return std::unexpected(x.error());
        return Value(*x);
      };
      auto arr = [&]<typename E, size_t N>(auto read) -> Result<Value> {
        std::array<E, N> a{};
        for (size_t k = 0; k < N; ++k) {
          auto x = read();
          if (!x) return std::unexpected(x.error());
          a[k] = *x;
        }
        return Value(a);
      };
      switch (types[i]) {
        case DataType::kBool: {
          auto x = r.U8(field);
          if (!x) return std::unexpected(x.error());
          return Value(*x != 0);
        }
        case DataType::kUint8: return wrap(r.U8(field));
        case DataType::kUint32: return wrap(r.U32(field));
        case DataType::kUint64: return wrap(r.U64(field));
        case DataType::kInt32: return wrap(r.I32(field));
        case DataType::kDouble: return wrap(r.F64(field));
        case DataType::kVector3d:
          return arr.template operator()<double, 3>([&] { return r.F64(field); });
        case DataType::kVector6d:
          return arr.template operator()<double, 6>([&] { return r.F64(field); });
        case DataType::kVector6Int32:
          return arr.template operator()<int32_t, 6>([&] { return r.I32(field); });
        case DataType::kVector6Uint32:
          return arr.template operator()<uint32_t, 6>([&] { return r.U32(field); });
      }
      return Internal("unknown data type");
    }();
    if (!v) return std::unexpected(v.error());
    out.values.push_back(std::move(*v));
  }
  if (auto e = r.End(); !e) return std::unexpected(e.error());
  return out;
}

void PacketParser::Feed(std::span<const uint8_t> bytes) {
  if (read_pos_ > 0 && read_pos_ == buffer_.size()) {
    buffer_.clear();
    read_pos_ = 0;
  } else if (read_pos_ > 65536) {
    buffer_.erase(buffer_.begin(), buffer_.begin() + static_cast<ptrdiff_t>(read_pos_));
    read_pos_ = 0;
  }
  buffer_.insert(buffer_.end(), bytes.begin(), bytes.end());
}

Result<std::optional<Packet>> PacketParser::Next() {
  const size_t available = buffer_.size() - read_pos_;
  if (available < kHeaderSize) return std::optional<Packet>();
  const uint8_t* p = buffer_.data() + read_pos_;
  const size_t size = (static_cast<size_t>(p[0]) << 8) | p[1];
  if (size < kHeaderSize) {
    return Corruption(fmt::format("RTDE stream offset {}: packet header announces {} bytes (< 3)",
                                  consumed_, size));
  }
  if (available < size) return std::optional<Packet>();
  Packet packet;
  packet.type = p[2];
  packet.payload.assign(p + kHeaderSize, p + size);
  read_pos_ += size;
  consumed_ += size;
  return std::optional<Packet>(std::move(packet));
}

}  // namespace forceverify::rtde
