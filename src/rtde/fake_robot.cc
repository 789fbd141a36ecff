#include "forceverify/rtde/fake_robot.h"

#include <array>
#include <chrono>
#include <cmath>
#include <mutex>
#include <fmt/format.h>

#include "rtde/socket.h"

namespace forceverify::rtde {

using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

namespace {

constexpr std::array<size_t, 6> kChunks = {1, 5, 17, 64, 3, 150};

enum class Source {
  kTimestamp, kForce, kPose, kRobotMode, kRuntimeState, kSafetyMode, kDigitalOut, kBitRegister,
  kIntRegister, kZero,
};

Source SourceOf(const std::string& name) {
  if (name == "timestamp") return Source::kTimestamp;
  if (name == "actual_TCP_force" || name == "ft_raw_wrench") return Source::kForce;
  if (name == "actual_TCP_pose") return Source::kPose;
  if (name == "robot_mode") return Source::kRobotMode;
  if (name == "runtime_state") return Source::kRuntimeState;
  if (name == "safety_mode") return Source::kSafetyMode;
  if (name == "actual_digital_output_bits") return Source::kDigitalOut;
  if (name.starts_with("output_bit_register_")) return Source::kBitRegister;
  if (name.starts_with("output_int_register_")) return Source::kIntRegister;
  return Source::kZero;
}

}  // namespace

struct FakeRobot::Impl {
  FakeRobotOptions options;
  internal::Socket listener;
  std::array<std::vector<double>, 6> force;
  std::array<std::vector<double>, 6> pose;
  bool has_pose = false;
  size_t length = 0;
  size_t high_samples = 0;
  mutable std::mutex error_mutex;
  std::string last_error;

  void SetError(std::string e) {
    std::lock_guard lock(error_mutex);
    last_error = std::move(e);
  }
};

namespace {

// One client connection.
class Session {
 public:
  Session(FakeRobot::Impl& robot, internal::Socket socket, std::atomic<bool>& stop,
          std::atomic<uint64_t>& sent)
      : robot_(robot), opt_(robot.options), socket_(std::move(socket)), stop_(stop), sent_(sent) {}

  // Runs until the client leaves, the connection is closed on purpose, or Stop.
  Status Run() {
    std::array<uint8_t, 4096> buf;
    auto next_deadline = Clock::now();
    while (!stop_.load()) {
      milliseconds wait{50};
      if (streaming_) {
        if (!opt_.realtime) {
          wait = milliseconds(0);
        } else {
          const auto now = Clock::now();
          wait = next_deadline > now
                     ? std::chrono::duration_cast<milliseconds>(next_deadline - now)
                     : milliseconds(0);
        }
      }
      auto n = socket_.ReadSome(buf, wait);
      if (n) {
        if (*n == 0) return {};  // client closed
        parser_.Feed(std::span<const uint8_t>(buf.data(), *n));
        while (true) {
          auto p = parser_.Next();
          if (!p) return std::unexpected(p.error());
          if (!p->has_value()) break;
          if (auto s = Handle(**p); !s) return s;
          if (streaming_ && opt_.realtime && !was_streaming_) next_deadline = Clock::now();
          was_streaming_ = streaming_;
        }
        continue;
      } else if (n.error().code != ErrorCode::kUnavailable) {
        return {};  // reset by the client
      }
      if (!streaming_) continue;
      if (opt_.realtime && Clock::now() < next_deadline) continue;
      auto more = SendNextPackage();
      if (!more) return std::unexpected(more.error());
      if (!*more) {
        (void)Flush();
        return {};
      }
      next_deadline += std::chrono::duration_cast<Clock::duration>(
          std::chrono::duration<double>(1.0 / frequency_));
    }
    return {};
  }

 private:
  Status Emit(const std::vector<uint8_t>& bytes, bool flush) {
    if (!opt_.split) return socket_.WriteAll(bytes);
    pending_.insert(pending_.end(), bytes.begin(), bytes.end());
    size_t pos = 0;
    while (true) {
      const size_t chunk = kChunks[chunk_index_ % kChunks.size()];
      const size_t left = pending_.size() - pos;
      if (left == 0 || (left < chunk && !flush)) break;
      const size_t n = std::min(chunk, left);
      if (auto s = socket_.WriteAll(std::span<const uint8_t>(pending_.data() + pos, n)); !s) return s;
      pos += n;
      ++chunk_index_;
    }
    pending_.erase(pending_.begin(), pending_.begin() + static_cast<ptrdiff_t>(pos));
    return {};
  }
  Status Flush() { return Emit({}, true); }

  Status MaybeText(std::string_view what) {
    if (opt_.text_every == 0) return {};
    return Emit(EncodeTextMessage(fmt::format("fake controller: {}", what), "FakeRobot", 3), false);
  }

  Status Reply(const std::vector<uint8_t>& bytes, std::string_view what) {
    if (auto s = MaybeText(what); !s) return s;
    return Emit(bytes, true);
  }

  Status Handle(const Packet& p) {
    switch (static_cast<PackageType>(p.type)) {
      case PackageType::kRequestProtocolVersion: {
        auto v = DecodeRequestProtocolVersion(p);
        if (!v) return std::unexpected(v.error());
        return Reply(EncodeAcceptedReply(PackageType::kRequestProtocolVersion,
                                         opt_.accept_protocol_v2 && *v == kProtocolVersion),
                     "protocol version");
      }
      case PackageType::kGetUrControlVersion:
        return Reply(EncodeControllerVersion(opt_.version), "controller version");
      case PackageType::kSetupOutputs: {
        auto req = DecodeSetupOutputs(p);
        if (!req) return std::unexpected(req.error());
        std::vector<std::string> type_names;
        std::vector<DataType> types;
        bool ok = !req->names.empty();
        for (const std::string& name : req->names) {
          auto t = OutputVariableType(name);
          type_names.emplace_back(t ? DataTypeName(*t) : "NOT_FOUND");
          if (t) types.push_back(*t);
          ok = ok && t.has_value();
        }
        if (!(req->frequency_hz > 0.0) || req->frequency_hz > opt_.version.max_frequency_hz()) {
          ok = false;
          if (auto s = Emit(EncodeTextMessage(
                                fmt::format("RTDE frequency {} Hz is out of range (max {} Hz)",
                                            req->frequency_hz, opt_.version.max_frequency_hz()),
                                "RTDE", 1),
                            false);
              !s) {
            return s;
          }
        }
        uint8_t id = 0;
        if (ok) {
          id = ++recipes_;
          names_ = req->names;
          types_ = std::move(types);
          sources_.clear();
          for (const std::string& n : names_) sources_.push_back(SourceOf(n));
          frequency_ = req->frequency_hz;
          recipe_id_ = id;
        }
        auto reply = EncodeSetupOutputsReply(id, type_names);
        if (!reply) return std::unexpected(reply.error());
        return Reply(*reply, "setup outputs");
      }
      case PackageType::kSetupInputs: {
        std::string names(p.payload.begin(), p.payload.end());
        std::vector<std::string> types;
        size_t start = 0;
        while (start <= names.size()) {
          const size_t comma = names.find(',', start);
          const std::string name = names.substr(start, comma == std::string::npos ? std::string::npos
                                                                                   : comma - start);
          if (!name.empty()) types.emplace_back("NOT_FOUND");
          if (comma == std::string::npos) break;
          start = comma + 1;
        }
        if (types.empty()) types.emplace_back("NOT_FOUND");
        auto reply = EncodeSetupOutputsReply(0, types);
        if (!reply) return std::unexpected(reply.error());
        std::vector<uint8_t> bytes = *reply;
        bytes[2] = static_cast<uint8_t>(PackageType::kSetupInputs);
        return Reply(bytes, "setup inputs");
      }
      case PackageType::kStart: {
        const bool ok = recipe_id_ != 0;
        streaming_ = ok;
        return Reply(EncodeAcceptedReply(PackageType::kStart, ok), "start");
      }
      case PackageType::kPause:
        streaming_ = false;
        if (auto s = Flush(); !s) return s;
        return Reply(EncodeAcceptedReply(PackageType::kPause, true), "pause");
      default:
        return Emit(EncodeTextMessage(fmt::format("unknown RTDE package type {}",
                                                  PackageTypeName(p.type)),
                                      "RTDE", 1),
                    true);
    }
  }

  // Generates package k_ (sending it unless dropped). false when the connection is to close.
  Result<bool> SendNextPackage() {
    if (opt_.close_after > 0 && k_ >= opt_.close_after) return false;
    const double rate = robot_.options.trace.sample_rate_hz;
    // A trace read from timestamps has a rate like 499.99999999999994: the same as 500 Hz.
    const uint64_t tick = std::abs(frequency_ - rate) <= 1e-6 * rate
                              ? k_
                              : static_cast<uint64_t>(static_cast<double>(k_) * rate / frequency_);
    if (!opt_.loop && tick >= robot_.length) return false;
    const size_t i = tick % robot_.length;
    const uint64_t cycle = tick / robot_.length;
    const bool high = i < robot_.high_samples;
    const uint64_t k = k_++;
    if (opt_.text_every > 0 && (k + 1) % opt_.text_every == 0) {
      if (auto s = Emit(EncodeTextMessage(fmt::format("package {}", k), "FakeRobot", 3), false); !s) {
        return std::unexpected(s.error());
      }
    }
    if (opt_.drop_every > 0 && (k + 1) % opt_.drop_every == 0) return true;
    values_.clear();
    for (size_t v = 0; v < sources_.size(); ++v) {
      switch (sources_[v]) {
        case Source::kTimestamp:
          values_.emplace_back(opt_.start_timestamp_s + static_cast<double>(k) / frequency_);
          break;
        case Source::kForce: {
          std::array<double, 6> a;
          for (size_t c = 0; c < 6; ++c) a[c] = robot_.force[c][i];
          values_.emplace_back(a);
          break;
        }
        case Source::kPose: {
          std::array<double, 6> a{};
          if (robot_.has_pose) {
            for (size_t c = 0; c < 6; ++c) a[c] = robot_.pose[c][i];
          }
          values_.emplace_back(a);
          break;
        }
        case Source::kRobotMode: values_.emplace_back(int32_t{7}); break;
        case Source::kRuntimeState: values_.emplace_back(uint32_t{2}); break;
        case Source::kSafetyMode: values_.emplace_back(int32_t{1}); break;
        case Source::kDigitalOut: values_.emplace_back(high ? ~uint64_t{0} : uint64_t{0}); break;
        case Source::kBitRegister: values_.emplace_back(high); break;
        case Source::kIntRegister:
          values_.emplace_back(high ? static_cast<int32_t>(cycle + 1) : int32_t{0});
          break;
        case Source::kZero: values_.push_back(ZeroValue(types_[v])); break;
      }
    }
    auto bytes = EncodeDataPackage(recipe_id_, values_);
    if (!bytes) return std::unexpected(bytes.error());
    if (auto s = Emit(*bytes, false); !s) return false;  // client went away
    sent_.fetch_add(1);
    return true;
  }

  FakeRobot::Impl& robot_;
  const FakeRobotOptions& opt_;
  internal::Socket socket_;
  std::atomic<bool>& stop_;
  std::atomic<uint64_t>& sent_;
  PacketParser parser_;
  std::vector<uint8_t> pending_;
  size_t chunk_index_ = 0;
  bool streaming_ = false;
  bool was_streaming_ = false;
  uint8_t recipes_ = 0;
  uint8_t recipe_id_ = 0;
  double frequency_ = 500.0;
  std::vector<std::string> names_;
  std::vector<DataType> types_;
  std::vector<Source> sources_;
  std::vector<Value> values_;
  uint64_t k_ = 0;
};

}  // namespace

FakeRobot::FakeRobot(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

FakeRobot::~FakeRobot() { Stop(); }

std::string FakeRobot::last_error() const {
  std::lock_guard lock(impl_->error_mutex);
  return impl_->last_error;
}

Result<std::unique_ptr<FakeRobot>> FakeRobot::Start(FakeRobotOptions options) {
  auto impl = std::make_unique<Impl>();
  const Trace& trace = options.trace;
  if (trace.num_samples() == 0) {
    return InvalidArgument(fmt::format("fake robot: trace '{}' has no samples", trace.id));
  }
  if (!(trace.sample_rate_hz > 0.0)) {
    return InvalidArgument(fmt::format("fake robot: trace '{}' has sample rate {} Hz", trace.id,
                                       trace.sample_rate_hz));
  }
  for (size_t c = 0; c < 6; ++c) {
    auto ch = trace.Channel(static_cast<Axis>(c));
    if (!ch) {
      return InvalidArgument(fmt::format("fake robot: {} (it needs fx, fy, fz, mx, my, mz)",
                                         ch.error().message));
    }
    impl->force[c].assign(ch->begin(), ch->end());
  }
  static constexpr std::array<std::string_view, 6> kPose = {"tcp_x", "tcp_y", "tcp_z",
                                                            "tcp_rx", "tcp_ry", "tcp_rz"};
  impl->has_pose = true;
  for (size_t c = 0; c < 6; ++c) {
    auto ch = trace.Channel(kPose[c]);
    if (!ch) {
      impl->has_pose = false;
      break;
    }
    impl->pose[c].assign(ch->begin(), ch->end());
  }
  impl->length = trace.num_samples();
  impl->high_samples = options.signal_high_samples == 0
                           ? std::max<size_t>(1, impl->length / 2)
                           : std::min(options.signal_high_samples, impl->length);
  auto listener = internal::Socket::Listen(options.host, options.port);
  if (!listener) return std::unexpected(listener.error());
  impl->listener = std::move(*listener);
  impl->options = std::move(options);
  std::unique_ptr<FakeRobot> robot(new FakeRobot(std::move(impl)));
  robot->port_ = robot->impl_->listener.bound_port();
  robot->thread_ = std::thread([r = robot.get()] { r->Serve(); });
  return robot;
}

void FakeRobot::Serve() {
  while (!stop_.load()) {
    auto client = impl_->listener.Accept(milliseconds(100));
    if (!client) continue;
    Session session(*impl_, std::move(*client), stop_, sent_);
    if (auto s = session.Run(); !s) impl_->SetError(s.error().ToString());
    clients_.fetch_add(1);
  }
}

void FakeRobot::Stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  impl_->listener.Close();
}

}  // namespace forceverify::rtde
