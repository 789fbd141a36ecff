#include "forceverify/rtde/netft.h"

#include <arpa/inet.h>
#include <netdb.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fmt/format.h>

namespace forceverify::rtde {
namespace {

void PutU16(std::vector<uint8_t>& out, uint16_t v) {
  out.push_back(static_cast<uint8_t>(v >> 8));
  out.push_back(static_cast<uint8_t>(v));
}
void PutU32(std::vector<uint8_t>& out, uint32_t v) {
  for (int s = 24; s >= 0; s -= 8) out.push_back(static_cast<uint8_t>(v >> s));
}
uint32_t GetU32(std::span<const uint8_t> b, size_t at) {
  return (static_cast<uint32_t>(b[at]) << 24) | (static_cast<uint32_t>(b[at + 1]) << 16) |
         (static_cast<uint32_t>(b[at + 2]) << 8) | b[at + 3];
}

// A connected UDP socket (closed on destruction).
class UdpSocket {
 public:
  ~UdpSocket() {
    if (fd_ >= 0) ::close(fd_);
  }
  Status Connect(const std::string& host, uint16_t port) {
    addrinfo hints{};
    hints.ai_family = AF_UNSPEC;
    hints.ai_socktype = SOCK_DGRAM;
    addrinfo* res = nullptr;
    if (int rc = ::getaddrinfo(host.c_str(), std::to_string(port).c_str(), &hints, &res); rc != 0) {
      return Unavailable(fmt::format("cannot resolve Net F/T address {}:{}: {}", host, port,
                                     ::gai_strerror(rc)));
    }
    fd_ = ::socket(res->ai_family, res->ai_socktype | SOCK_CLOEXEC, res->ai_protocol);
    const int rc = fd_ < 0 ? -1 : ::connect(fd_, res->ai_addr, res->ai_addrlen);
    const int err = errno;
    ::freeaddrinfo(res);
    if (rc < 0) {
      return Unavailable(fmt::format("Net F/T {}:{}: {}", host, port, std::strerror(err)));
    }
    return {};
  }
  Status Send(const std::vector<uint8_t>& bytes) {
    if (::send(fd_, bytes.data(), bytes.size(), 0) < 0) {
      return IOError(fmt::format("send(): {}", std::strerror(errno)));
    }
    return {};
  }
  // One datagram, Unavailable on timeout.
  Result<std::vector<uint8_t>> Receive(std::chrono::milliseconds timeout) {
    pollfd pfd{fd_, POLLIN, 0};
    int rc;
    do {
      rc = ::poll(&pfd, 1, static_cast<int>(timeout.count()));
    } while (rc < 0 && errno == EINTR);
    if (rc == 0) return Unavailable("timeout");
    std::vector<uint8_t> buf(2048);
    const ssize_t n = ::recv(fd_, buf.data(), buf.size(), 0);
    if (n < 0) return IOError(fmt::format("recv(): {}", std::strerror(errno)));
    buf.resize(static_cast<size_t>(n));
    return buf;
  }

 private:
  int fd_ = -1;
};

}  // namespace

std::vector<uint8_t> EncodeNetFtRequest(NetFtCommand command, uint32_t sample_count) {
  std::vector<uint8_t> out;
  PutU16(out, kNetFtHeader);
  PutU16(out, static_cast<uint16_t>(command));
  PutU32(out, sample_count);
  return out;
}

Result<NetFtRequest> DecodeNetFtRequest(std::span<const uint8_t> b) {
  if (b.size() != 8) return Corruption(fmt::format("Net F/T request of {} bytes, expected 8", b.size()));
  const uint16_t header = static_cast<uint16_t>((b[0] << 8) | b[1]);
  if (header != kNetFtHeader) {
    return Corruption(fmt::format("Net F/T request header 0x{:04x}, expected 0x1234", header));
  }
  return NetFtRequest{static_cast<uint16_t>((b[2] << 8) | b[3]), GetU32(b, 4)};
}

std::vector<uint8_t> EncodeNetFtRecord(const NetFtRecord& r) {
  std::vector<uint8_t> out;
  PutU32(out, r.rdt_sequence);
  PutU32(out, r.ft_sequence);
  PutU32(out, r.status);
  for (int32_t c : r.counts) PutU32(out, static_cast<uint32_t>(c));
  return out;
}

Result<NetFtRecord> DecodeNetFtRecord(std::span<const uint8_t> b) {
  if (b.size() != kNetFtRecordSize) {
    return Corruption(fmt::format("Net F/T record of {} bytes, expected 36", b.size()));
  }
  NetFtRecord r;
  r.rdt_sequence = GetU32(b, 0);
  r.ft_sequence = GetU32(b, 4);
  r.status = GetU32(b, 8);
  for (size_t k = 0; k < 6; ++k) r.counts[k] = static_cast<int32_t>(GetU32(b, 12 + 4 * k));
  return r;
}

Sample NetFtSample(const NetFtRecord& record, const NetFtCalibration& cal, double rate_hz) {
  Sample s;
  s.timestamp_s = static_cast<double>(record.rdt_sequence) / rate_hz;
  for (size_t k = 0; k < 6; ++k) {
    s.tcp_force[k] = static_cast<double>(record.counts[k]) /
                     (k < 3 ? cal.counts_per_force : cal.counts_per_torque);
  }
  return s;
}

Result<Capture> CaptureNetFtTrial(const NetFtCaptureOptions& options) {
  const Trigger::Kind kind = options.recorder.trigger.kind;
  if (kind != Trigger::Kind::kCall && kind != Trigger::Kind::kForce) {
    return InvalidArgument(fmt::format("Net F/T: trigger {} needs a robot output; use call or force",
                                       options.recorder.trigger.ToString()));
  }
  if (!(options.calibration.counts_per_force > 0) || !(options.calibration.counts_per_torque > 0)) {
    return InvalidArgument(fmt::format("Net F/T: counts per force {} / torque {} must be > 0",
                                       options.calibration.counts_per_force,
                                       options.calibration.counts_per_torque));
  }
  auto recorder = Recorder::Create(options.recorder);
  if (!recorder) return std::unexpected(recorder.error());
  const std::string where = fmt::format("Net F/T {}:{}", options.host, options.port);
  UdpSocket socket;
  if (auto s = socket.Connect(options.host, options.port); !s) return std::unexpected(s.error());
  if (options.bias_first) {
    if (auto s = socket.Send(EncodeNetFtRequest(NetFtCommand::kSoftwareBias, 0)); !s) {
      return std::unexpected(s.error());
    }
  }
  if (auto s = socket.Send(EncodeNetFtRequest(NetFtCommand::kStartRealTime, 0)); !s) {
    return std::unexpected(s.error());
  }
  auto stop = [&] { (void)socket.Send(EncodeNetFtRequest(NetFtCommand::kStop, 0)); };
  uint64_t records = 0;
  while (true) {
    auto datagram = socket.Receive(options.data_timeout);
    if (!datagram) {
      stop();
      if (datagram.error().code == ErrorCode::kUnavailable) {
        return Unavailable(fmt::format("{}: no record within {} ms ({} received)", where,
                                       options.data_timeout.count(), records));
      }
      return MakeError(datagram.error().code, where + ": " + datagram.error().message);
    }
    if (datagram->empty() || datagram->size() % kNetFtRecordSize != 0) {
      stop();
      return Corruption(fmt::format("{}: datagram of {} bytes is not a whole number of 36-byte "
                                    "records", where, datagram->size()));
    }
    bool done = false;
    for (size_t at = 0; at < datagram->size() && !done; at += kNetFtRecordSize) {
      auto record = DecodeNetFtRecord(std::span<const uint8_t>(datagram->data() + at, kNetFtRecordSize));
      if (!record) return std::unexpected(record.error());
      ++records;
      if (record->status != 0) {
        stop();
        return Corruption(fmt::format("{}: record {} (rdt_sequence {}) has status 0x{:08x}", where,
                                      records, record->rdt_sequence, record->status));
      }
      auto pushed = recorder->Push(
          NetFtSample(*record, options.calibration, options.recorder.frequency_hz));
      if (!pushed) {
        stop();
        return MakeError(pushed.error().code, where + ": " + pushed.error().message);
      }
      done = *pushed;
    }
    if (done) break;
  }
  stop();
  Capture c;
  auto trace = recorder->TakeTrace();
  if (!trace) return std::unexpected(trace.error());
  c.trace = std::move(*trace);
  c.report = recorder->report();
  if (!options.allow_gaps && c.report.missing > 0) {
    return Corruption(fmt::format("{}: trial has gaps (lost datagrams): {}", where, c.report.Summary()));
  }
  return c;
}

}  // namespace forceverify::rtde
