#include "forceverify/rtde/capture.h"

#include <cmath>
#include <fmt/format.h>

namespace forceverify::rtde {
namespace {

using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

// Maps a data package of the capture recipe to a Sample.
class SampleMapper {
 public:
  SampleMapper(const std::vector<std::string>& names, const Trigger& trigger) : trigger_(trigger) {
    const std::string trigger_var = trigger.Variable();
    for (size_t i = 0; i < names.size(); ++i) {
      const std::string& n = names[i];
      if (n == "timestamp") timestamp_ = i;
      else if (n == "actual_TCP_force") force_ = i;
      else if (n == "actual_TCP_pose") pose_ = i;
      else if (n == "ft_raw_wrench") raw_ = i;
      else if (n == "robot_mode") robot_mode_ = i;
      else if (n == "runtime_state") runtime_state_ = i;
      if (!trigger_var.empty() && n == trigger_var) trigger_ix_ = i;
    }
  }

  Result<Sample> Map(const DataPackage& p) const {
    Sample s;
    auto get6 = [&](size_t i) -> Result<std::array<double, 6>> {
      if (auto* v = std::get_if<std::array<double, 6>>(&p.values[i])) return *v;
      return Corruption(fmt::format("value {} is {}, expected VECTOR6D", i,
                                    DataTypeName(TypeOf(p.values[i]))));
    };
    if (auto* t = std::get_if<double>(&p.values[timestamp_])) {
      s.timestamp_s = *t;
    } else {
      return Corruption("timestamp is not a DOUBLE");
    }
    auto f = get6(force_);
    if (!f) return std::unexpected(f.error());
    s.tcp_force = *f;
    if (pose_) {
      auto v = get6(*pose_);
      if (!v) return std::unexpected(v.error());
      s.tcp_pose = *v;
    }
    if (raw_) {
      auto v = get6(*raw_);
      if (!v) return std::unexpected(v.error());
      s.raw_wrench = *v;
    }
    if (robot_mode_) {
      if (auto* v = std::get_if<int32_t>(&p.values[*robot_mode_])) s.robot_mode = *v;
    }
    if (runtime_state_) {
      if (auto* v = std::get_if<uint32_t>(&p.values[*runtime_state_])) s.runtime_state = *v;
    }
    if (trigger_ix_) {
      const Value& v = p.values[*trigger_ix_];
      if (auto* bits = std::get_if<uint64_t>(&v)) {
        s.trigger_signal = static_cast<int64_t>((*bits >> trigger_.index) & 1u);
      } else if (auto* b = std::get_if<bool>(&v)) {
        s.trigger_signal = *b ? 1 : 0;
      } else if (auto* r = std::get_if<int32_t>(&v)) {
        s.trigger_signal = *r;
      } else {
        return Corruption(fmt::format("trigger variable '{}' has unexpected type {}",
                                      trigger_.Variable(), DataTypeName(TypeOf(v))));
      }
    }
    return s;
  }

 private:
  Trigger trigger_;
  size_t timestamp_ = 0, force_ = 1;
  std::optional<size_t> pose_, raw_, robot_mode_, runtime_state_, trigger_ix_;
};

Result<RtdeClient> ConnectAndStart(const CaptureOptions& options) {
  auto client = RtdeClient::Connect(options.robot, options.client);
  if (!client) return std::unexpected(client.error());
  if (auto s = client->SetupOutputs(options.recorder.frequency_hz, CaptureVariables(options)); !s) {
    return std::unexpected(s.error());
  }
  if (auto s = client->Start(); !s) return std::unexpected(s.error());
  return client;
}

Status CheckSample(const CaptureOptions& options, const Sample& s) {
  if (options.record_modes && options.require_running && s.robot_mode && *s.robot_mode != 7) {
    return Unavailable(fmt::format("robot {}: robot_mode {} (not 7 = RUNNING) at {:.6f} s during the "
                                   "trial",
                                   options.robot.ToString(), *s.robot_mode, s.timestamp_s));
  }
  return {};
}

Result<Capture> Finalize(const CaptureOptions& options, Recorder& recorder, RtdeClient& client) {
  Capture c;
  auto trace = recorder.TakeTrace();
  if (!trace) return std::unexpected(trace.error());
  c.trace = std::move(*trace);
  c.report = recorder.report();
  c.controller = client.controller_version();
  c.messages = client.text_messages();
  if (!options.allow_gaps && c.report.missing > 0) {
    return Corruption(fmt::format("robot {}: trial has gaps (dropped packages): {}",
                                  options.robot.ToString(), c.report.Summary()));
  }
  return c;
}

}  // namespace

std::vector<std::string> CaptureVariables(const CaptureOptions& options) {
  std::vector<std::string> v = {"timestamp", "actual_TCP_force"};
  if (options.record_pose) v.emplace_back("actual_TCP_pose");
  if (options.record_raw_wrench) v.emplace_back("ft_raw_wrench");
  if (options.record_modes) {
    v.emplace_back("robot_mode");
    v.emplace_back("runtime_state");
  }
  const std::string t = options.recorder.trigger.Variable();
  if (!t.empty()) v.push_back(t);
  return v;
}

Result<Capture> CaptureTrial(const CaptureOptions& options) {
  auto recorder = Recorder::Create(options.recorder);
  if (!recorder) return std::unexpected(recorder.error());
  Result<RtdeClient> client = Unavailable("not connected");
  for (int attempt = 0; attempt <= std::max(0, options.max_reconnects); ++attempt) {
    if (attempt > 0) std::this_thread::sleep_for(options.reconnect_delay);
    client = ConnectAndStart(options);
    if (client || client.error().code != ErrorCode::kUnavailable) break;
  }
  if (!client) return std::unexpected(client.error());
  const SampleMapper mapper(client->output_names(), options.recorder.trigger);
  const auto trigger_deadline = Clock::now() + options.trigger_timeout;
  while (true) {
    milliseconds wait = options.client.data_timeout;
    bool trigger_wait = false;
    if (!recorder->triggered()) {
      const auto left = std::chrono::duration_cast<milliseconds>(trigger_deadline - Clock::now());
      if (left <= milliseconds(0)) {
        return Unavailable(fmt::format("robot {}: trigger {} did not fire within {} ms ({} packages)",
                                       options.robot.ToString(), options.recorder.trigger.ToString(),
                                       options.trigger_timeout.count(), client->packages_received()));
      }
      if (left < wait) {
        wait = left;
        trigger_wait = true;
      }
    }
    auto package = client->Receive(wait);
    if (!package) {
      if (trigger_wait && package.error().code == ErrorCode::kUnavailable) continue;
      if (recorder->triggered()) {
        return MakeError(package.error().code,
                         fmt::format("{}; the trial was cut after {} of {} samples",
                                     package.error().message, recorder->report().packages_seen,
                                     recorder->report().expected_samples));
      }
      return std::unexpected(package.error());
    }
    auto sample = mapper.Map(*package);
    if (!sample) {
      return Corruption(fmt::format("robot {}: {}", options.robot.ToString(), sample.error().message));
    }
    auto done = recorder->Push(*sample);
    if (!done) {
      return MakeError(done.error().code,
                       fmt::format("robot {}: {}", options.robot.ToString(), done.error().message));
    }
    if (recorder->triggered() && !*done) {
      if (auto s = CheckSample(options, *sample); !s) return std::unexpected(s.error());
    }
    if (*done) break;
  }
  (void)client->Pause();  // best effort: the trial is complete whatever the reply
  auto capture = Finalize(options, *recorder, *client);
  client->Close();
  return capture;
}

CaptureLoop::CaptureLoop(CaptureOptions options, Callback on_trial)
    : options_(std::move(options)), on_trial_(std::move(on_trial)) {}

CaptureLoop::~CaptureLoop() { Stop(); }

Status CaptureLoop::Start() {
  if (running_.load()) return Conflict("capture loop is already running");
  if (auto r = Recorder::Create(options_.recorder); !r) return std::unexpected(r.error());
  if (thread_.joinable()) thread_.join();
  stop_ = false;
  running_ = true;
  thread_ = std::thread([this] { Run(); });
  return {};
}

void CaptureLoop::RequestTrial() { requests_.fetch_add(1); }

void CaptureLoop::Stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  running_ = false;
}

void CaptureLoop::Run() {
  constexpr milliseconds kPoll{100};
  constexpr uint64_t kHealthyPackages = 30000;
  int failures = 0;
  uint64_t handled_requests = 0;
  const bool on_call = options_.recorder.trigger.kind == Trigger::Kind::kCall;
  while (!stop_.load()) {
    auto client = ConnectAndStart(options_);
    if (!client) {
      if (client.error().code != ErrorCode::kUnavailable || ++failures > options_.max_reconnects) {
        on_trial_(std::unexpected(client.error()));
        break;
      }
      std::this_thread::sleep_for(options_.reconnect_delay);
      continue;
    }
    const SampleMapper mapper(client->output_names(), options_.recorder.trigger);
    auto recorder = Recorder::Create(options_.recorder);
    milliseconds silence{0};
    uint64_t streamed = 0;
    std::optional<Error> lost;
    bool armed = !on_call;
    while (!stop_.load()) {
      if (on_call && !armed && requests_.load() > handled_requests) {
        ++handled_requests;
        armed = true;
      }
      auto package = client->Receive(kPoll);
      if (!package) {
        if (package.error().code == ErrorCode::kUnavailable) {
          silence += kPoll;
          if (silence < options_.client.data_timeout) continue;
          lost = Error{ErrorCode::kUnavailable,
                       fmt::format("robot {}: no data package for {} ms", options_.robot.ToString(),
                                   silence.count())};
        } else {
          lost = package.error();
        }
        break;
      }
      silence = milliseconds(0);
      // A connection that streamed for a minute (at 500 Hz) counts as healthy again.
      if (++streamed == kHealthyPackages) failures = 0;
      if (!armed) continue;
      auto sample = mapper.Map(*package);
      if (!sample) {
        lost = sample.error();
        break;
      }
      auto done = recorder->Push(*sample);
      if (!done) {
        lost = done.error();
        break;
      }
      if (recorder->triggered() && !*done) {
        if (auto s = CheckSample(options_, *sample); !s) {
          on_trial_(std::unexpected(s.error()));
          recorder = Recorder::Create(options_.recorder);
          armed = !on_call;
          continue;
        }
      }
      if (*done) {
        on_trial_(Finalize(options_, *recorder, *client));
        trials_.fetch_add(1);
        failures = 0;
        recorder = Recorder::Create(options_.recorder);
        armed = !on_call;
      }
    }
    if (stop_.load()) break;
    if (lost) {
      if (++failures > options_.max_reconnects) {
        on_trial_(MakeError(lost->code, fmt::format("{} (gave up after {} reconnects)", lost->message,
                                                    options_.max_reconnects)));
        break;
      }
      std::this_thread::sleep_for(options_.reconnect_delay);
    }
  }
  running_ = false;
}

}  // namespace forceverify::rtde
