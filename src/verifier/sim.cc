// The simulated cell's trace model. docs/SIMULATOR.md describes the model term by term.
#include "forceverify/sim.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <string>

namespace forceverify {
namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;

uint64_t SplitMix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

// Portable distributions over std::mt19937_64 (whose sequence the standard fixes).
class Rng {
 public:
  explicit Rng(uint64_t seed) : engine_(seed) {}
  double Uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }  // [0, 1)
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  bool Bernoulli(double p) { return Uniform() < p; }
  double Normal(double mean, double sd) {  // Box-Muller, one value per call
    const double u1 = 1.0 - Uniform();     // (0, 1]
    const double u2 = Uniform();
    return mean + sd * std::sqrt(-2.0 * std::log(u1)) * std::cos(kTwoPi * u2);
  }
  uint64_t Below(uint64_t n) { return static_cast<uint64_t>(Uniform() * static_cast<double>(n)); }

 private:
  std::mt19937_64 engine_;
};

// The alpha function t/tau * exp(1 - t/tau): 0 at t = 0, peak 1 at t = tau.
double Alpha(double t, double tau) { return t <= 0 ? 0.0 : t / tau * std::exp(1.0 - t / tau); }

Status CheckRange(std::string_view field, double value, double lo, double hi) {
  if (!(value >= lo && value <= hi)) {
    return InvalidArgument(
        fmt::format("simulator option {}: must be in [{}, {}], got {}", field, lo, hi, value));
  }
  return {};
}

Status CheckPositive(std::string_view field, double value) {
  if (!(value > 0) || !std::isfinite(value)) {
    return InvalidArgument(
        fmt::format("simulator option {}: must be finite and > 0, got {}", field, value));
  }
  return {};
}

constexpr double kInf = 1e300;

}  // namespace

std::string_view SimOutlierName(SimOutlier outlier) {
  switch (outlier) {
    case SimOutlier::kNone:
      return "none";
    case SimOutlier::kJam:
      return "jam";
    case SimOutlier::kDoubleContact:
      return "double_contact";
    case SimOutlier::kSpike:
      return "spike";
    case SimOutlier::kMiss:
      return "miss";
  }
  return "none";
}

Status SimOptions::Validate() const {
  if (trials < 1)
    return InvalidArgument(fmt::format("simulator option trials: must be >= 1, got {}", trials));
  if (positives < 0 || positives > trials) {
    return InvalidArgument(fmt::format(
        "simulator option positives: must be in [0, trials = {}], got {}", trials, positives));
  }
  const Status checks[] = {
      CheckRange("difficulty", difficulty, 0, 1),
      CheckPositive("sample_rate_hz", sample_rate_hz),
      CheckPositive("duration_s", duration_s),
      CheckRange("bias_mean_n", bias_mean_n, -1e6, 1e6),
      CheckRange("bias_sd_n", bias_sd_n, 0, 1e6),
      CheckRange("swing_sd_n", swing_sd_n, 0, 1e6),
      CheckRange("noise_sd_n", noise_sd_n, 0, 1e6),
      CheckRange("rest_noise_sd_n", rest_noise_sd_n, 0, 1e6),
      CheckRange("slide_n", slide_n, 0, 1e6),
      CheckRange("drift_sd_n_per_s", drift_sd_n_per_s, 0, 1e6),
      CheckRange("contact_mean_s", contact_mean_s, 0, duration_s),
      CheckRange("contact_sd_s", contact_sd_s, 0, duration_s),
      CheckRange("early_start_rate", early_start_rate, 0, 1),
      CheckRange("early_min_s", early_min_s, 0, duration_s),
      CheckRange("early_max_s", early_max_s, early_min_s, duration_s),
      CheckRange("speed_sd", speed_sd, 0, 0.5),
      CheckRange("contact_min_s", contact_min_s, 0, duration_s),
      CheckRange("contact_max_s", contact_max_s, contact_min_s, duration_s),
      CheckPositive("peak_median_n", peak_median_n),
      CheckRange("peak_log_sd", peak_log_sd, 0, 3),
      CheckPositive("ring_hz_min", ring_hz_min),
      CheckRange("ring_hz_max", ring_hz_max, ring_hz_min, sample_rate_hz / 2),
      CheckPositive("ring_decay_s", ring_decay_s),
      CheckRange("weight_relief_n", weight_relief_n, -1e6, 1e6),
      CheckRange("press_mean_n", press_mean_n, -1e6, 1e6),
      CheckRange("press_sd_n", press_sd_n, 0, 1e6),
      CheckPositive("overtravel_s", overtravel_s),
      CheckRange("friction_mean", friction_mean, 0, 1),
      CheckRange("friction_sd", friction_sd, 0, 1),
      CheckPositive("relax_decay_s", relax_decay_s),
      CheckRange("relax_share", relax_share, 0, 1),
      CheckRange("neg_contact_earlier_s", neg_contact_earlier_s, 0, duration_s),
      CheckRange("neg_press_extra_n", neg_press_extra_n, 0, 1e6),
      CheckRange("neg_peak_factor", neg_peak_factor, 0, 100),
      CheckRange("jam_rate", jam_rate, 0, 1),
      CheckRange("double_contact_rate", double_contact_rate, 0, 1),
      CheckRange("spike_rate", spike_rate, 0, 1),
      CheckRange("miss_rate", miss_rate, 0, 1),
  };
  for (const Status& s : checks) {
    if (!s) return s;
  }
  if (jam_rate + double_contact_rate + spike_rate + miss_rate > 1) {
    return InvalidArgument(fmt::format(
        "simulator options jam_rate + double_contact_rate + spike_rate + miss_rate: must be <= 1, "
        "got {}",
        jam_rate + double_contact_rate + spike_rate + miss_rate));
  }
  return {};
}

Result<Trial> SimulateTrial(const SimOptions& o, int index, Label label, SimTrialInfo* info) {
  if (auto s = o.Validate(); !s) return std::unexpected(s.error());
  if (index < 0)
    return InvalidArgument(fmt::format("SimulateTrial: index must be >= 0, got {}", index));
  Rng rng(SplitMix64(o.seed) ^ SplitMix64(0x5157ULL + static_cast<uint64_t>(index)));
  const bool negative = label == Label::kNegative;
  const double sep = 1.0 - o.difficulty;  // size of the class differences

  // Every random draw happens in the same order whatever the label, so the difficulty knob
  // blends the two classes' traces of one index continuously into each other.
  const double bias = rng.Normal(o.bias_mean_n, o.bias_sd_n);
  const double drift = rng.Normal(0, o.drift_sd_n_per_s);
  struct Wave {
    double amp, hz, phase;
  };
  Wave swing[3];
  const double bands[3][2] = {{2.0, 5.0}, {9.0, 16.0}, {17.0, 24.0}};
  double amp_sq = 0;
  for (int j = 0; j < 3; ++j) {
    swing[j] = {rng.Uniform(0.5, 1.5), rng.Uniform(bands[j][0], bands[j][1]),
                rng.Uniform(0, kTwoPi)};
    amp_sq += swing[j].amp * swing[j].amp / 2;
  }
  for (Wave& w : swing) w.amp *= o.swing_sd_n / std::sqrt(amp_sq);
  const double held_swing = rng.Uniform(0.05, 0.15);  // swing left once the fixture holds the part

  const bool early = rng.Bernoulli(o.early_start_rate);
  const double early_tc = rng.Uniform(o.early_min_s, o.early_max_s);
  const double usual_tc = rng.Normal(o.contact_mean_s, o.contact_sd_s);
  const double speed = std::clamp(rng.Normal(1.0, o.speed_sd), 0.5, 1.5);
  const double friction = std::clamp(rng.Normal(o.friction_mean, o.friction_sd), 0.0, 1.0);
  // The robot stops at its target: when the positive part would have been compressed for
  // the overtravel. A negative part touches earlier and is compressed longer.
  const double overtravel = o.overtravel_s * rng.Uniform(0.6, 1.4) / speed;
  double tc_pos = std::clamp(early ? early_tc : usual_tc, o.contact_min_s, o.contact_max_s);
  const double t_stop = tc_pos + overtravel;
  const double tc = negative ? tc_pos - sep * o.neg_contact_earlier_s : tc_pos;
  const double peak_draw = o.peak_median_n * std::exp(o.peak_log_sd * rng.Normal(0, 1));
  const double peak = peak_draw * speed * (0.7 + 0.6 * friction) *
                      (negative ? 1.0 + sep * (o.neg_peak_factor - 1.0) : 1.0);
  const double rise = rng.Uniform(0.008, 0.02) * (1.0 + 0.5 * friction);
  const double ring_amp = 0.35 * peak * rng.Uniform(0.5, 1.5);
  const double ring_hz = rng.Uniform(o.ring_hz_min, o.ring_hz_max);
  const double ring_phase = rng.Uniform(-0.5, 0.5);
  const double relief = o.weight_relief_n * rng.Uniform(0.8, 1.2);
  const double press_extra = rng.Uniform(0.5, 1.5);
  const double press = rng.Normal(o.press_mean_n, o.press_sd_n) +
                       (negative ? sep * o.neg_press_extra_n * press_extra : 0.0);
  const double relax = o.relax_share * rng.Uniform(0.5, 1.5);
  const double slide = o.slide_n * friction * rng.Uniform(0.5, 1.5);
  const double slide_hz = rng.Uniform(6.0, 12.0);  // stick-slip while sliding in

  // Outliers: one kind at most per trial.
  const double u_out = rng.Uniform();
  SimOutlier outlier = SimOutlier::kNone;
  double edge = o.jam_rate;
  if (u_out < edge) {
    outlier = SimOutlier::kJam;
  } else if (u_out < (edge += o.double_contact_rate)) {
    outlier = SimOutlier::kDoubleContact;
  } else if (u_out < (edge += o.spike_rate)) {
    outlier = SimOutlier::kSpike;
  } else if (u_out < (edge += o.miss_rate)) {
    outlier = SimOutlier::kMiss;
  }
  const double jam_delay = rng.Uniform(0.04, 0.15);
  const double jam_amp = peak * rng.Uniform(1.0, 2.0);
  const double touch_lead = rng.Uniform(0.05, 0.15);
  const double touch_amp = peak * rng.Uniform(0.3, 0.6);
  const double spike_time = rng.Uniform(0.0, o.duration_s);
  const int spike_len = 1 + static_cast<int>(rng.Below(3));
  const double spike_amp = rng.Uniform(20.0, 60.0) * (rng.Bernoulli(0.5) ? 1.0 : -1.0);
  const double t_contact = outlier == SimOutlier::kMiss ? kInf : tc;

  // The other five channels: calibrated biases and noise, plus a small share of the contact.
  const double other_bias[5] = {rng.Normal(1.65, 0.42), rng.Normal(0.80, 0.59),
                                rng.Normal(0.10, 0.20), rng.Normal(-0.17, 0.21),
                                rng.Normal(-0.13, 0.14)};
  const double other_noise[5] = {0.44, 0.39, 0.024, 0.049, 0.014};
  double other_coupling[5];
  for (double& c : other_coupling) c = rng.Uniform(-0.12, 0.12);
  const double other_scale[5] = {1.0, 1.0, 0.03, 0.06, 0.02};

  const size_t n = static_cast<size_t>(std::llround(o.duration_s * o.sample_rate_hz));
  if (n == 0) return InvalidArgument("simulator: duration_s * sample_rate_hz rounds to 0 samples");
  std::vector<double> fz(n);
  std::vector<std::vector<double>> others(5, std::vector<double>(n));
  for (size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / o.sample_rate_hz;
    double swing_v = 0;
    for (const Wave& w : swing) swing_v += w.amp * std::sin(kTwoPi * w.hz * t + w.phase);
    double contact = 0;
    if (t >= t_contact) {
      const double tau = t - t_contact;
      swing_v *= held_swing + (1.0 - held_swing) * std::exp(-tau / 0.05);
      // The fixture takes the payload's weight, and the part is pressed while the robot moves.
      double level = relief * (1.0 - std::exp(-tau / 0.015));
      if (t < t_stop) {
        level += press * tau / std::max(t_stop - t_contact, 1e-3);
      } else {
        level += press * (1.0 - relax * (1.0 - std::exp(-(t - t_stop) / o.relax_decay_s)));
      }
      const double impact = (peak - relief) * Alpha(tau, rise);
      const double ring = ring_amp * std::exp(-tau / o.ring_decay_s) *
                          std::sin(kTwoPi * ring_hz * tau + ring_phase) *
                          (1.0 - std::exp(-tau / rise));
      double jam = 0;
      if (outlier == SimOutlier::kJam) jam = jam_amp * Alpha(tau - jam_delay, 0.008 + rise);
      // Sliding friction while the robot pushes the part in, with stick-slip; released when
      // the robot stops.
      const double sliding =
          t < t_stop ? 1.0 - std::exp(-tau / rise) : std::exp(-(t - t_stop) / 0.04);
      const double slide_v = slide * sliding * (1.0 + 0.4 * std::sin(kTwoPi * slide_hz * tau));
      contact = level + impact + ring + jam + slide_v;
    }
    if (outlier == SimOutlier::kDoubleContact) {
      contact += touch_amp * Alpha(t - (t_contact - touch_lead), rise);
    }
    if (outlier == SimOutlier::kSpike) {
      const double k0 = std::floor(spike_time * o.sample_rate_hz);
      const double k = static_cast<double>(i);
      if (k >= k0 && k < k0 + spike_len) contact += spike_amp;
    }
    // Motion vibration dominates the noise until the robot stops.
    const double noise_sd = t < t_stop ? o.noise_sd_n : o.rest_noise_sd_n;
    if (t >= t_stop) swing_v *= std::exp(-(t - t_stop) / 0.05);
    fz[i] = bias + drift * t + swing_v + contact + rng.Normal(0, noise_sd);
    for (int c = 0; c < 5; ++c) {
      others[c][i] = other_bias[c] + other_scale[c] * other_coupling[c] * contact +
                     rng.Normal(0, other_noise[c]);
    }
  }

  Trial trial;
  trial.label = label;
  trial.trace.id = fmt::format("sim_{:04d}", index);
  trial.trace.sample_rate_hz = o.sample_rate_hz;
  trial.trace.start_time_s = 0;
  const char* names[5] = {"fx", "fy", "mx", "my", "mz"};
  (void)trial.trace.SetChannel("fx", std::move(others[0]));
  (void)trial.trace.SetChannel("fy", std::move(others[1]));
  (void)trial.trace.SetChannel("fz", std::move(fz));
  for (int c = 2; c < 5; ++c) (void)trial.trace.SetChannel(names[c], std::move(others[c]));
  if (info) {
    info->label = label;
    info->contact_time_s =
        outlier == SimOutlier::kMiss ? std::numeric_limits<double>::infinity() : tc;
    info->peak_n = peak;
    info->plateau_n = bias + relief + press;
    info->bias_n = bias;
    info->outlier = outlier;
  }
  return trial;
}

Result<SimDataset> SimulateDataset(const SimOptions& o) {
  if (auto s = o.Validate(); !s) return std::unexpected(s.error());
  std::vector<Label> labels(static_cast<size_t>(o.trials), Label::kNegative);
  std::fill(labels.begin(), labels.begin() + o.positives, Label::kPositive);
  Rng order(SplitMix64(o.seed ^ 0xC1A55E5ULL));
  for (size_t i = labels.size(); i > 1; --i) {  // Fisher-Yates
    std::swap(labels[i - 1], labels[order.Below(i)]);
  }
  SimDataset out;
  out.trials.reserve(labels.size());
  out.info.resize(labels.size());
  for (size_t i = 0; i < labels.size(); ++i) {
    auto trial = SimulateTrial(o, static_cast<int>(i), labels[i], &out.info[i]);
    if (!trial) return std::unexpected(trial.error());
    out.trials.push_back(std::move(*trial));
  }
  return out;
}

Result<SimulatedOracle> SimulatedOracle::Create(std::unordered_map<int64_t, Label> truth,
                                                Options options) {
  if (!(options.label_error_rate >= 0 && options.label_error_rate <= 1)) {
    return InvalidArgument(fmt::format("oracle option label_error_rate: must be in [0, 1], got {}",
                                       options.label_error_rate));
  }
  if (!(options.cost_s >= 0) || !std::isfinite(options.cost_s)) {
    return InvalidArgument(
        fmt::format("oracle option cost_s: must be finite and >= 0, got {}", options.cost_s));
  }
  return SimulatedOracle(std::move(truth), options);
}

Result<SimulatedOracle> SimulatedOracle::Create(const std::vector<Trial>& trials, Options options) {
  std::unordered_map<int64_t, Label> truth;
  for (size_t i = 0; i < trials.size(); ++i) {
    if (!trials[i].label) {
      return InvalidArgument(
          fmt::format("oracle: trial {} ('{}') has no label", i, trials[i].trace.id));
    }
    truth[static_cast<int64_t>(i)] = *trials[i].label;
  }
  return Create(std::move(truth), options);
}

Result<VerifiedLabel> SimulatedOracle::Verify(int64_t trial_id, const Trace& /*trace*/) {
  auto it = truth_.find(trial_id);
  if (it == truth_.end())
    return NotFound(fmt::format("simulated oracle: no truth for trial {}", trial_id));
  ++calls_;
  Label label = it->second;
  const uint64_t h =
      SplitMix64(SplitMix64(options_.seed ^ 0x0AC1EULL) ^ static_cast<uint64_t>(trial_id));
  const double u = static_cast<double>(h >> 11) * 0x1.0p-53;
  if (u < options_.label_error_rate) {
    label = label == Label::kPositive ? Label::kNegative : Label::kPositive;
    ++errors_;
  }
  return VerifiedLabel{label, LabelSource::kSimulator};
}

}  // namespace forceverify
