// FakeRobot: an RTDE (protocol version 2) controller on a TCP port, for tests and demos. It
// answers V, v, O (recipe id and types, NOT_FOUND for unknown variables), S and P like a UR
// controller and streams a given trace as U data packages at the requested rate. On request it
// drops packages, splits and coalesces packets across writes, interleaves text messages or
// closes the connection. One client at a time, served on a background thread.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>

#include "forceverify/rtde/protocol.h"
#include "forceverify/status.h"
#include "forceverify/trace.h"

namespace forceverify::rtde {

struct FakeRobotOptions {
  std::string host = "127.0.0.1";  // IPv4 listen address
  uint16_t port = 0;               // 0 = an ephemeral port (see FakeRobot::port())
  // Streamed sample by sample, cyclically. fx..mz feed actual_TCP_force and ft_raw_wrench,
  // tcp_x..tcp_rz feed actual_TCP_pose (zeros when absent). Every other output is zero except
  // robot_mode 7, runtime_state 2, safety_mode 1 and the trigger signals below. Trace samples are
  // controller ticks at trace.sample_rate_hz; at a lower requested frequency the fake sends the
  // tick floor(k * rate / frequency) as package k.
  Trace trace;
  ControllerVersion version{5, 12, 2, 0};  // major <= 3 behaves as CB3 (max 125 Hz)
  bool accept_protocol_v2 = true;          // false: refuse V like a controller that cannot
  bool realtime = true;    // false: time-accelerated, sends as fast as the socket takes them
  double start_timestamp_s = 3600.0;  // timestamp of package 0; package k: start + k / frequency
  uint64_t drop_every = 0;   // > 0: never send packages N-1, 2N-1, ... (zero-based)
  bool split = false;        // write the stream in chunks of 1, 5, 17, 64, 3, 150, ... bytes
  uint64_t text_every = 0;   // > 0: a text message before every Nth package and each reply
  uint64_t close_after = 0;  // > 0: close the connection after N packages were generated
  // Trigger signals: high during the first signal_high_samples of every trace cycle (0 = half the
  // trace), low for the rest. High = all actual_digital_output_bits set, every
  // output_bit_register true, every output_int_register = cycle number (1, 2, ...). Low = 0.
  size_t signal_high_samples = 0;
  bool loop = true;  // false: after one pass over the trace close the connection
};

class FakeRobot {
 public:
  // Binds and starts serving. InvalidArgument for an empty trace or a trace without fx..mz.
  static Result<std::unique_ptr<FakeRobot>> Start(FakeRobotOptions options);
  ~FakeRobot();  // Stop()s
  FakeRobot(const FakeRobot&) = delete;
  FakeRobot& operator=(const FakeRobot&) = delete;

  uint16_t port() const { return port_; }
  void Stop();  // closes the listener and any client; returns when the thread has ended
  uint64_t packages_sent() const { return sent_.load(); }
  uint64_t clients_served() const { return clients_.load(); }
  // Error of the last session that ended abnormally (e.g. malformed request), empty otherwise.
  std::string last_error() const;

  struct Impl;  // implementation detail (src/rtde/fake_robot.cc)

 private:
  explicit FakeRobot(std::unique_ptr<Impl> impl);
  void Serve();
  std::unique_ptr<Impl> impl_;
  uint16_t port_ = 0;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<uint64_t> sent_{0};
  std::atomic<uint64_t> clients_{0};
};

}  // namespace forceverify::rtde
