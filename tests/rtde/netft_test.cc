// ATI Net F/T (UDP RDT) through the Recorder, against a UDP fake device on loopback.
#include "forceverify/rtde/netft.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <atomic>
#include <set>
#include <thread>

namespace forceverify::rtde {
namespace {

using ::testing::HasSubstr;

std::array<int32_t, 6> Counts(uint32_t i) {
  std::array<int32_t, 6> c;
  for (size_t k = 0; k < 6; ++k) c[k] = static_cast<int32_t>((i * 7919u + 131u * k) % 40000000u) - 20000000;
  return c;
}

// Answers a start request with records rdt_sequence = first, first + 1, ... (skipping `lost`),
// `per_datagram` records per datagram, until a stop request or `limit` records.
class FakeNetFt {
 public:
  FakeNetFt(uint32_t first, std::set<uint32_t> lost, size_t per_datagram, uint32_t status_at = 0)
      : first_(first), lost_(std::move(lost)), per_datagram_(per_datagram), status_at_(status_at) {
    fd_ = ::socket(AF_INET, SOCK_DGRAM, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ::bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof(addr));
    socklen_t len = sizeof(addr);
    ::getsockname(fd_, reinterpret_cast<sockaddr*>(&addr), &len);
    port_ = ntohs(addr.sin_port);
    thread_ = std::thread([this] { Serve(); });
  }
  ~FakeNetFt() {
    done_ = true;
    thread_.join();
    ::close(fd_);
  }
  uint16_t port() const { return port_; }
  std::vector<uint16_t> commands() const { return commands_; }

 private:
  void Serve() {
    sockaddr_in peer{};
    socklen_t plen = sizeof(peer);
    bool streaming = false;
    uint32_t seq = first_;
    while (!done_) {
      pollfd pfd{fd_, POLLIN, 0};
      if (::poll(&pfd, 1, streaming ? 0 : 20) > 0) {
        uint8_t buf[64];
        const ssize_t n = ::recvfrom(fd_, buf, sizeof(buf), 0, reinterpret_cast<sockaddr*>(&peer), &plen);
        auto req = DecodeNetFtRequest(std::span<const uint8_t>(buf, static_cast<size_t>(n)));
        if (req) {
          commands_.push_back(req->command);
          streaming = req->command == static_cast<uint16_t>(NetFtCommand::kStartRealTime);
        }
        continue;
      }
      // 1100 records in few datagrams fit the default socket buffer even if the client stalls.
      if (!streaming || seq - first_ > 1100) continue;
      std::vector<uint8_t> datagram;
      for (size_t r = 0; r < per_datagram_; ++r, ++seq) {
        if (lost_.contains(seq - first_)) continue;
        NetFtRecord rec{seq, 10 * seq, seq - first_ == status_at_ && status_at_ ? 0x80000000u : 0u, Counts(seq)};
        auto b = EncodeNetFtRecord(rec);
        datagram.insert(datagram.end(), b.begin(), b.end());
      }
      if (!datagram.empty()) {
        ::sendto(fd_, datagram.data(), datagram.size(), 0, reinterpret_cast<sockaddr*>(&peer), plen);
      }
      std::this_thread::sleep_for(std::chrono::microseconds(50));
    }
  }
  int fd_ = -1;
  uint16_t port_ = 0;
  uint32_t first_;
  std::set<uint32_t> lost_;
  size_t per_datagram_;
  uint32_t status_at_;
  std::atomic<bool> done_{false};
  std::vector<uint16_t> commands_;
  std::thread thread_;
};

TEST(RtdeNetFtTest, WireFormat) {
  EXPECT_EQ(EncodeNetFtRequest(NetFtCommand::kStartRealTime, 0),
            (std::vector<uint8_t>{0x12, 0x34, 0x00, 0x02, 0, 0, 0, 0}));
  NetFtRecord r{1, 2, 0, {-1, 2, -3, 4, INT32_MIN, INT32_MAX}};
  auto bytes = EncodeNetFtRecord(r);
  ASSERT_EQ(bytes.size(), 36u);
  auto back = DecodeNetFtRecord(bytes);
  ASSERT_TRUE(back.has_value());
  EXPECT_EQ(back->counts, r.counts);
  bytes.pop_back();
  EXPECT_THAT(DecodeNetFtRecord(bytes).error().message, HasSubstr("35 bytes, expected 36"));
  const std::vector<uint8_t> bad = {0x12, 0x35, 0, 2, 0, 0, 0, 0};
  EXPECT_THAT(DecodeNetFtRequest(bad).error().message, HasSubstr("header 0x1235"));
}

NetFtCaptureOptions Options(uint16_t port) {
  NetFtCaptureOptions o;
  o.host = "127.0.0.1";
  o.port = port;
  o.recorder.frequency_hz = 1000.0;  // RDT rate configured on the device
  o.recorder.duration_s = 1.0;       // 1000 records
  return o;
}

TEST(RtdeNetFtTest, CaptureThroughTheRecorderIsExact) {
  FakeNetFt device(4000000000u, {}, 40);  // rdt_sequence wraps no earlier than 4.29e9
  auto c = CaptureNetFtTrial(Options(device.port()));
  ASSERT_TRUE(c.has_value()) << c.error().ToString();
  ASSERT_EQ(c->trace.num_samples(), 1000u);
  // The first record the recorder saw starts the trial (call trigger).
  const uint32_t first = static_cast<uint32_t>(std::llround(c->trace.start_time_s * 1000.0));
  for (size_t i = 0; i < 1000; ++i) {
    const auto counts = Counts(first + static_cast<uint32_t>(i));
    for (size_t k = 0; k < 6; ++k) {
      ASSERT_EQ(c->trace.channels[k][i], static_cast<double>(counts[k]) / 1000000.0) << i << "," << k;
    }
  }
  EXPECT_EQ(device.commands().front(), static_cast<uint16_t>(NetFtCommand::kStartRealTime));
}

TEST(RtdeNetFtTest, LostDatagramsAndBadStatusAreReported) {
  FakeNetFt lossy(0, {100, 101, 102, 500}, 25);
  auto c = CaptureNetFtTrial(Options(lossy.port()));
  ASSERT_FALSE(c.has_value());
  EXPECT_EQ(c.error().code, ErrorCode::kCorruption);
  EXPECT_THAT(c.error().message, HasSubstr("trial has gaps (lost datagrams): 996 of 1000 samples, "
                                           "4 missing in 2 gap(s): 3@100 1@500"));
  FakeNetFt faulty(0, {}, 1, 20);
  auto f = CaptureNetFtTrial(Options(faulty.port()));
  ASSERT_FALSE(f.has_value());
  EXPECT_THAT(f.error().message, HasSubstr("(rdt_sequence 20) has status 0x80000000"));
  NetFtCaptureOptions bit = Options(faulty.port());
  bit.recorder.trigger = *ParseTrigger("bit:1");
  EXPECT_THAT(CaptureNetFtTrial(bit).error().message, HasSubstr("needs a robot output"));
}

}  // namespace
}  // namespace forceverify::rtde
