#include "forceverify/rtde/client.h"

#include <array>
#include <charconv>
#include <fmt/format.h>

#include "rtde/socket.h"

namespace forceverify::rtde {

using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

std::string Endpoint::ToString() const { return fmt::format("{}:{}", host, port); }

Result<Endpoint> ParseEndpoint(std::string_view text) {
  Endpoint ep;
  const size_t colon = text.rfind(':');
  if (colon == std::string_view::npos) {
    ep.host = std::string(text);
  } else {
    ep.host = std::string(text.substr(0, colon));
    const std::string_view port_text = text.substr(colon + 1);
    unsigned value = 0;
    auto [ptr, ec] = std::from_chars(port_text.data(), port_text.data() + port_text.size(), value);
    if (ec != std::errc() || ptr != port_text.data() + port_text.size() || value == 0 ||
        value > 65535) {
      return InvalidArgument(fmt::format("robot address '{}': port '{}' is not in 1..65535", text,
                                         port_text));
    }
    ep.port = static_cast<uint16_t>(value);
  }
  if (ep.host.empty()) {
    return InvalidArgument(fmt::format("robot address '{}': empty host (expected HOST[:PORT])", text));
  }
  return ep;
}

struct RtdeClient::Impl {
  Endpoint endpoint;
  ClientOptions options;
  internal::Socket socket;
  PacketParser parser;
  ControllerVersion version;
  std::vector<std::string> names;
  std::vector<DataType> types;
  uint8_t recipe_id = 0;
  double frequency_hz = 0.0;
  std::vector<TextMessage> texts;
  uint64_t packages = 0;
  bool closed = false;

  std::string Where() const { return "robot " + endpoint.ToString(); }

  Status Send(const std::vector<uint8_t>& bytes) {
    if (!socket.is_open()) return IOError(Where() + ": connection is closed");
    if (auto s = socket.WriteAll(bytes); !s) {
      return IOError(fmt::format("{}: {}", Where(), s.error().message));
    }
    return {};
  }

  // The next packet that is not a text message, waiting until deadline.
  Result<Packet> NextPacket(Clock::time_point deadline, std::string_view waiting_for) {
    std::array<uint8_t, 65536> buf;
    while (true) {
      auto next = parser.Next();
      if (!next) return Corruption(fmt::format("{}: {}", Where(), next.error().message));
      if (next->has_value()) {
        Packet p = std::move(**next);
        if (p.type == static_cast<uint8_t>(PackageType::kTextMessage)) {
          auto text = DecodeTextMessage(p);
          if (!text) return Corruption(fmt::format("{}: {}", Where(), text.error().message));
          if (options.on_text) options.on_text(*text);
          texts.push_back(std::move(*text));
          continue;
        }
        return p;
      }
      if (!socket.is_open()) return IOError(Where() + ": connection is closed");
      const auto now = Clock::now();
      const auto left = std::max(milliseconds(0),
                                 std::chrono::duration_cast<milliseconds>(deadline - now));
      auto n = socket.ReadSome(buf, left);
      if (!n) {
        if (n.error().code == ErrorCode::kUnavailable) {
          return Unavailable(fmt::format("{}: no {} in time", Where(), waiting_for));
        }
        return IOError(fmt::format("{}: {}", Where(), n.error().message));
      }
      if (*n == 0) {
        socket.Close();
        return IOError(fmt::format("{}: connection closed by the controller while waiting for {}"
                                   " ({} data packages received)",
                                   Where(), waiting_for, packages));
      }
      parser.Feed(std::span<const uint8_t>(buf.data(), *n));
    }
  }

  // Waits for the reply of the given type, skipping data packages (which may still be in
  // flight after a pause). Any other type is a protocol error.
  Result<Packet> Reply(PackageType type) {
    const std::string what = fmt::format("reply to '{}'", PackageTypeName(static_cast<uint8_t>(type)));
    const auto deadline = Clock::now() + options.reply_timeout;
    while (true) {
      auto p = NextPacket(deadline, what);
      if (!p) {
        if (p.error().code == ErrorCode::kUnavailable) {
          return Unavailable(fmt::format("{}: no {} within {} ms", Where(), what,
                                         options.reply_timeout.count()));
        }
        return std::unexpected(p.error());
      }
      if (p->type == static_cast<uint8_t>(type)) return p;
      if (p->type == static_cast<uint8_t>(PackageType::kDataPackage)) continue;
      return Corruption(fmt::format("{}: expected {}, got a '{}' package of {} bytes", Where(),
                                    what, PackageTypeName(p->type), p->payload.size() + 3));
    }
  }
};

RtdeClient::RtdeClient(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
RtdeClient::RtdeClient(RtdeClient&&) noexcept = default;
RtdeClient& RtdeClient::operator=(RtdeClient&&) noexcept = default;
RtdeClient::~RtdeClient() = default;

Result<RtdeClient> RtdeClient::Connect(const Endpoint& endpoint, ClientOptions options) {
  auto impl = std::make_unique<Impl>();
  impl->endpoint = endpoint;
  impl->options = std::move(options);
  auto socket = internal::Socket::Connect(endpoint.host, endpoint.port, impl->options.connect_timeout);
  if (!socket) return std::unexpected(socket.error());
  impl->socket = std::move(*socket);

  if (auto s = impl->Send(EncodeRequestProtocolVersion(kProtocolVersion)); !s) {
    return std::unexpected(s.error());
  }
  auto v = impl->Reply(PackageType::kRequestProtocolVersion);
  if (!v) return std::unexpected(v.error());
  auto accepted = DecodeAccepted(*v);
  if (!accepted) return Corruption(impl->Where() + ": " + accepted.error().message);
  if (!*accepted) {
    return InvalidArgument(fmt::format("{}: controller refused RTDE protocol version {} (this "
                                       "client speaks only version 2; PolyScope >= 3.4 / 5.0 needed)",
                                       impl->Where(), kProtocolVersion));
  }
  if (auto s = impl->Send(EncodeGetUrControlVersion()); !s) return std::unexpected(s.error());
  auto cv = impl->Reply(PackageType::kGetUrControlVersion);
  if (!cv) return std::unexpected(cv.error());
  auto version = DecodeControllerVersion(*cv);
  if (!version) return Corruption(impl->Where() + ": " + version.error().message);
  impl->version = *version;
  return RtdeClient(std::move(impl));
}

const ControllerVersion& RtdeClient::controller_version() const { return impl_->version; }
const Endpoint& RtdeClient::endpoint() const { return impl_->endpoint; }
const std::vector<std::string>& RtdeClient::output_names() const { return impl_->names; }
const std::vector<DataType>& RtdeClient::output_types() const { return impl_->types; }
uint8_t RtdeClient::recipe_id() const { return impl_->recipe_id; }
double RtdeClient::frequency_hz() const { return impl_->frequency_hz; }
const std::vector<TextMessage>& RtdeClient::text_messages() const { return impl_->texts; }
uint64_t RtdeClient::packages_received() const { return impl_->packages; }

Status RtdeClient::SetupOutputs(double frequency_hz, std::vector<std::string> names) {
  Impl& m = *impl_;
  const double limit = m.version.max_frequency_hz();
  if (!(frequency_hz > 0.0) || frequency_hz > limit) {
    return InvalidArgument(fmt::format(
        "{}: frequency {} Hz is not supported by controller {} ({}), which streams at most {} Hz",
        m.Where(), frequency_hz, m.version.ToString(), m.version.is_cb3() ? "CB3" : "e-series",
        limit));
  }
  auto request = EncodeSetupOutputs(frequency_hz, names);
  if (!request) return std::unexpected(request.error());
  if (auto s = m.Send(*request); !s) return s;
  auto p = m.Reply(PackageType::kSetupOutputs);
  if (!p) return std::unexpected(p.error());
  auto reply = DecodeSetupOutputsReply(*p);
  if (!reply) return Corruption(m.Where() + ": " + reply.error().message);
  if (reply->types.size() != names.size()) {
    return Corruption(fmt::format("{}: setup outputs reply lists {} types for {} variables",
                                  m.Where(), reply->types.size(), names.size()));
  }
  std::vector<std::string> unknown;
  std::vector<DataType> types;
  for (size_t i = 0; i < names.size(); ++i) {
    if (reply->types[i] == "NOT_FOUND") {
      unknown.push_back("'" + names[i] + "'");
      continue;
    }
    auto t = ParseDataType(reply->types[i]);
    if (!t) {
      return Corruption(fmt::format("{}: variable '{}' has unknown type '{}'", m.Where(), names[i],
                                    reply->types[i]));
    }
    types.push_back(*t);
  }
  if (!unknown.empty()) {
    return InvalidArgument(fmt::format("{}: controller {} does not know output variable(s) {} "
                                       "(NOT_FOUND)",
                                       m.Where(), m.version.ToString(), fmt::join(unknown, ", ")));
  }
  if (reply->recipe_id == 0) {
    return InvalidArgument(fmt::format("{}: controller rejected the output recipe ({} at {} Hz)",
                                       m.Where(), fmt::join(names, ","), frequency_hz));
  }
  m.names = std::move(names);
  m.types = std::move(types);
  m.recipe_id = reply->recipe_id;
  m.frequency_hz = frequency_hz;
  return {};
}

Status RtdeClient::Start() {
  Impl& m = *impl_;
  if (m.recipe_id == 0) return InvalidArgument(m.Where() + ": start before an output recipe was set up");
  if (auto s = m.Send(EncodeStart()); !s) return s;
  auto p = m.Reply(PackageType::kStart);
  if (!p) return std::unexpected(p.error());
  auto accepted = DecodeAccepted(*p);
  if (!accepted) return Corruption(m.Where() + ": " + accepted.error().message);
  if (!*accepted) return Unavailable(m.Where() + ": controller refused to start the data stream");
  return {};
}

Status RtdeClient::Pause() {
  Impl& m = *impl_;
  if (auto s = m.Send(EncodePause()); !s) return s;
  auto p = m.Reply(PackageType::kPause);
  if (!p) return std::unexpected(p.error());
  auto accepted = DecodeAccepted(*p);
  if (!accepted) return Corruption(m.Where() + ": " + accepted.error().message);
  if (!*accepted) return Unavailable(m.Where() + ": controller refused to pause the data stream");
  return {};
}

Result<DataPackage> RtdeClient::Receive() { return Receive(impl_->options.data_timeout); }

Result<DataPackage> RtdeClient::Receive(milliseconds timeout) {
  Impl& m = *impl_;
  auto p = m.NextPacket(Clock::now() + timeout, "data package");
  if (!p) {
    if (p.error().code == ErrorCode::kUnavailable) {
      return Unavailable(fmt::format("{}: no data package within {} ms ({} received so far)",
                                     m.Where(), timeout.count(), m.packages));
    }
    return std::unexpected(p.error());
  }
  if (p->type != static_cast<uint8_t>(PackageType::kDataPackage)) {
    return Corruption(fmt::format("{}: expected a data package, got a '{}' package", m.Where(),
                                  PackageTypeName(p->type)));
  }
  auto data = DecodeDataPackage(*p, m.types);
  if (!data) {
    return Corruption(fmt::format("{}: data package {}: {}", m.Where(), m.packages + 1,
                                  data.error().message));
  }
  if (data->recipe_id != m.recipe_id) {
    return Corruption(fmt::format("{}: data package {} has recipe id {}, expected {}", m.Where(),
                                  m.packages + 1, data->recipe_id, m.recipe_id));
  }
  ++m.packages;
  return data;
}

void RtdeClient::Close() {
  if (impl_) impl_->socket.Close();
}

}  // namespace forceverify::rtde
