#include "forceverify/rtde/recorder.h"

#include <charconv>
#include <cmath>
#include <limits>
#include <fmt/format.h>

namespace forceverify::rtde {
namespace {

Result<double> ParseNumber(std::string_view text, std::string_view what) {
  double v = 0.0;
  auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || ptr != text.data() + text.size() || !std::isfinite(v)) {
    return InvalidArgument(fmt::format("trigger '{}': '{}' is not a number", what, text));
  }
  return v;
}

Result<int> ParseIndex(std::string_view text, std::string_view what, int lo, int hi) {
  int v = 0;
  auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || ptr != text.data() + text.size() || v < lo || v > hi) {
    return InvalidArgument(fmt::format("trigger '{}': index '{}' is not in {}..{}", what, text, lo, hi));
  }
  return v;
}

constexpr std::array<std::string_view, 6> kPoseNames = {"tcp_x", "tcp_y", "tcp_z",
                                                         "tcp_rx", "tcp_ry", "tcp_rz"};
constexpr std::array<std::string_view, 6> kRawNames = {"raw_fx", "raw_fy", "raw_fz",
                                                        "raw_mx", "raw_my", "raw_mz"};

}  // namespace

std::string Trigger::Variable() const {
  switch (kind) {
    case Kind::kBit:
      return index < 64 ? "actual_digital_output_bits" : fmt::format("output_bit_register_{}", index);
    case Kind::kRegister:
      return fmt::format("output_int_register_{}", index);
    default:
      return "";
  }
}

std::string Trigger::ToString() const {
  switch (kind) {
    case Kind::kCall: return "call";
    case Kind::kForce:
      return axis == Axis::kFz ? fmt::format("force:{}", threshold_n)
                               : fmt::format("force:{}:{}", AxisName(axis), threshold_n);
    case Kind::kBit: return fmt::format("bit:{}", index);
    case Kind::kRegister: return fmt::format("register:{}", index);
  }
  return "call";
}

Result<Trigger> ParseTrigger(std::string_view text) {
  Trigger t;
  if (text == "call") return t;
  const size_t colon = text.find(':');
  const std::string_view kind = text.substr(0, colon);
  const std::string_view arg = colon == std::string_view::npos ? "" : text.substr(colon + 1);
  if (kind == "force" && !arg.empty()) {
    t.kind = Trigger::Kind::kForce;
    std::string_view value = arg;
    if (const size_t c2 = arg.find(':'); c2 != std::string_view::npos) {
      auto axis = ParseAxis(arg.substr(0, c2));
      if (!axis) return InvalidArgument(fmt::format("trigger '{}': {}", text, axis.error().message));
      t.axis = *axis;
      value = arg.substr(c2 + 1);
    }
    auto v = ParseNumber(value, text);
    if (!v) return std::unexpected(v.error());
    if (!(*v > 0.0)) {
      return InvalidArgument(fmt::format("trigger '{}': threshold {} N must be > 0", text, *v));
    }
    t.threshold_n = *v;
    return t;
  }
  if (kind == "bit" && !arg.empty()) {
    auto i = ParseIndex(arg, text, 0, 127);
    if (!i) return std::unexpected(i.error());
    t.kind = Trigger::Kind::kBit;
    t.index = *i;
    return t;
  }
  if (kind == "register" && !arg.empty()) {
    auto i = ParseIndex(arg, text, 0, 47);
    if (!i) return std::unexpected(i.error());
    t.kind = Trigger::Kind::kRegister;
    t.index = *i;
    return t;
  }
  return InvalidArgument(fmt::format(
      "unknown trigger '{}' (expected call, force:THRESH_N, bit:N or register:N)", text));
}

std::string RecordReport::Summary() const {
  if (missing == 0) return fmt::format("{} samples, 0 missing", recorded_samples);
  std::string out = fmt::format("{} of {} samples, {} missing in {} gap(s):", recorded_samples,
                                expected_samples, missing, gaps.size());
  for (size_t i = 0; i < gaps.size() && i < 20; ++i) {
    out += fmt::format(" {}@{}", gaps[i].missing, gaps[i].trial_index);
  }
  if (gaps.size() > 20) out += " ...";
  return out;
}

Recorder::Recorder(RecorderOptions options) : options_(std::move(options)) {}

Result<Recorder> Recorder::Create(RecorderOptions options) {
  if (!(options.frequency_hz > 0.0) || !std::isfinite(options.frequency_hz)) {
    return InvalidArgument(fmt::format("recorder: frequency {} Hz must be > 0", options.frequency_hz));
  }
  if (!(options.duration_s > 0.0) || !std::isfinite(options.duration_s)) {
    return InvalidArgument(fmt::format("recorder: duration {} s must be > 0", options.duration_s));
  }
  const double n = std::round(options.duration_s * options.frequency_hz);
  if (n < 1 || n > 1e8) {
    return InvalidArgument(fmt::format("recorder: duration {} s at {} Hz gives {} samples (1..1e8)",
                                       options.duration_s, options.frequency_hz, n));
  }
  const bool force = options.trigger.kind == Trigger::Kind::kForce;
  if (force && (!(options.pre_trigger_s >= 0.0) || options.pre_trigger_s >= options.duration_s)) {
    return InvalidArgument(fmt::format("recorder: pre-trigger {} s must be in [0, duration {} s)",
                                       options.pre_trigger_s, options.duration_s));
  }
  if (force && !(options.trigger.threshold_n > 0.0)) {
    return InvalidArgument(fmt::format("recorder: force threshold {} must be > 0",
                                       options.trigger.threshold_n));
  }
  if (options.tare && !(options.tare_window_s > 0.0)) {
    return InvalidArgument(fmt::format("recorder: tare window {} s must be > 0", options.tare_window_s));
  }
  Recorder r(std::move(options));
  const RecorderOptions& o = r.options_;
  r.trial_samples_ = static_cast<size_t>(n);
  r.pre_samples_ = force ? static_cast<size_t>(std::llround(o.pre_trigger_s * o.frequency_hz)) : 0;
  r.tare_samples_ = o.tare ? std::max<size_t>(1, std::llround(o.tare_window_s * o.frequency_hz)) : 0;
  r.ring_capacity_ = std::max(r.pre_samples_, r.tare_samples_);
  r.report_.expected_samples = r.trial_samples_;
  return r;
}

void Recorder::StartTrial(int64_t trigger_tick) {
  trigger_tick_ = trigger_tick;
  start_tick_ = std::max<int64_t>(0, trigger_tick - static_cast<int64_t>(pre_samples_));
  for (Entry& e : ring_) {
    if (e.tick >= start_tick_) trial_.push_back(std::move(e));
  }
  ring_.clear();
}

Result<bool> Recorder::Push(const Sample& sample) {
  if (done_) return true;
  const double f = options_.frequency_hz;
  if (!std::isfinite(sample.timestamp_s)) {
    return Corruption(fmt::format("package {}: timestamp {} is not finite", report_.packages_seen + 1,
                                  sample.timestamp_s));
  }
  if (!first_timestamp_) first_timestamp_ = sample.timestamp_s;
  const double periods = (sample.timestamp_s - *first_timestamp_) * f;
  const int64_t tick = std::llround(periods);
  if (std::abs(periods - static_cast<double>(tick)) > 0.25) {
    return Corruption(fmt::format(
        "package {}: timestamp {:.6f} s is {:.3f} periods of {:.6f} s after the first ({:.6f} s), "
        "not a whole number (is the frequency {} Hz right?)",
        report_.packages_seen + 1, sample.timestamp_s, periods, 1.0 / f, *first_timestamp_, f));
  }
  if (tick <= last_tick_) {
    return Corruption(fmt::format("package {}: timestamp {:.6f} s does not advance past the previous "
                                  "package's",
                                  report_.packages_seen + 1, sample.timestamp_s));
  }
  if (last_tick_ >= 0) report_.stream_missing += static_cast<uint64_t>(tick - last_tick_ - 1);
  last_tick_ = tick;
  ++report_.packages_seen;

  if (!trigger_tick_) {
    bool fire = false;
    const Trigger& t = options_.trigger;
    switch (t.kind) {
      case Trigger::Kind::kCall:
        fire = true;
        break;
      case Trigger::Kind::kForce:
        fire = std::abs(sample.tcp_force[static_cast<size_t>(t.axis)]) >= t.threshold_n;
        break;
      case Trigger::Kind::kBit:
      case Trigger::Kind::kRegister: {
        if (!sample.trigger_signal) {
          return InvalidArgument(fmt::format("trigger {} needs output '{}', which the sample lacks",
                                             t.ToString(), t.Variable()));
        }
        fire = last_signal_.has_value() && *last_signal_ == 0 && *sample.trigger_signal != 0;
        last_signal_ = sample.trigger_signal;
        break;
      }
    }
    if (!fire) {
      if (ring_capacity_ > 0) {
        ring_.push_back({tick, sample});
        while (!ring_.empty() && ring_.front().tick <= tick - static_cast<int64_t>(ring_capacity_)) {
          ring_.pop_front();
        }
      }
      return false;
    }
    if (options_.tare) {
      std::array<double, 6> sum{};
      size_t count = 0;
      for (const Entry& e : ring_) {
        if (e.tick >= tick - static_cast<int64_t>(tare_samples_)) {
          for (size_t k = 0; k < 6; ++k) sum[k] += e.sample.tcp_force[k];
          ++count;
        }
      }
      if (count == 0) {
        return InvalidArgument(fmt::format(
            "tare: no pre-contact sample in the {} s before the trigger at {:.6f} s (the stream "
            "started at the trigger); start the capture earlier or drop --tare",
            options_.tare_window_s, sample.timestamp_s));
      }
      for (double& s : sum) s /= static_cast<double>(count);
      tare_ = sum;
    }
    report_.trigger_timestamp_s = sample.timestamp_s;
    StartTrial(tick);
  }
  const int64_t end_tick = start_tick_ + static_cast<int64_t>(trial_samples_);
  if (tick >= end_tick) {
    done_ = true;
    if (auto s = Assemble(); !s) return std::unexpected(s.error());
    return true;
  }
  trial_.push_back({tick, sample});
  if (tick == end_tick - 1) {
    done_ = true;
    if (auto s = Assemble(); !s) return std::unexpected(s.error());
    return true;
  }
  return false;
}

Status Recorder::Finish() {
  if (done_) return {};
  if (!trigger_tick_) {
    return Unavailable(fmt::format("stream ended after {} packages before the trigger ({}) fired",
                                   report_.packages_seen, options_.trigger.ToString()));
  }
  done_ = true;
  return Assemble();
}

Status Recorder::Assemble() {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const int64_t end_tick = start_tick_ + static_cast<int64_t>(trial_samples_);
  report_.gaps.clear();
  report_.missing = 0;
  int64_t expected = start_tick_;
  double before = nan;
  for (const Entry& e : trial_) {
    if (e.tick > expected) {
      report_.gaps.push_back({static_cast<size_t>(expected - start_tick_),
                              static_cast<uint64_t>(e.tick - expected), before, e.sample.timestamp_s});
      report_.missing += static_cast<uint64_t>(e.tick - expected);
    }
    expected = e.tick + 1;
    before = e.sample.timestamp_s;
  }
  if (expected < end_tick) {
    report_.gaps.push_back({static_cast<size_t>(expected - start_tick_),
                            static_cast<uint64_t>(end_tick - expected), before, nan});
    report_.missing += static_cast<uint64_t>(end_tick - expected);
  }
  report_.recorded_samples = trial_.size();
  report_.pre_trigger_samples = static_cast<size_t>(*trigger_tick_ - start_tick_);
  report_.tare_offset = tare_;
  return {};
}

Result<Trace> Recorder::TakeTrace() {
  if (!done_) return Unavailable("recorder: the trial is not complete yet");
  if (trial_.empty()) return Unavailable("recorder: the trial holds no samples");
  Trace trace;
  trace.id = options_.trace_id;
  trace.sample_rate_hz = options_.frequency_hz;
  const Entry& front = trial_.front();
  trace.start_time_s = front.tick == start_tick_
                           ? front.sample.timestamp_s
                           : front.sample.timestamp_s -
                                 static_cast<double>(front.tick - start_tick_) / options_.frequency_hz;
  const size_t n = trial_.size();
  auto channel = [&](auto get) {
    std::vector<double> v(n);
    for (size_t i = 0; i < n; ++i) v[i] = get(trial_[i].sample);
    return v;
  };
  for (size_t k = 0; k < 6; ++k) {
    std::vector<double> v = channel([k](const Sample& s) { return s.tcp_force[k]; });
    if (tare_) {
      for (double& x : v) x -= (*tare_)[k];
    }
    trace.channel_names.emplace_back(AxisName(static_cast<Axis>(k)));
    trace.channels.push_back(std::move(v));
  }
  auto optional_block = [&](auto member, const std::array<std::string_view, 6>& names) -> Status {
    if (!(front.sample.*member)) return {};
    for (size_t i = 0; i < n; ++i) {
      if (!(trial_[i].sample.*member)) {
        return Corruption(fmt::format("recorder: sample {} lacks channel {}", i, names[0]));
      }
    }
    for (size_t k = 0; k < 6; ++k) {
      trace.channel_names.emplace_back(names[k]);
      trace.channels.push_back(channel([&](const Sample& s) { return (*(s.*member))[k]; }));
    }
    return {};
  };
  if (auto s = optional_block(&Sample::tcp_pose, kPoseNames); !s) return std::unexpected(s.error());
  if (auto s = optional_block(&Sample::raw_wrench, kRawNames); !s) return std::unexpected(s.error());
  return trace;
}

}  // namespace forceverify::rtde
