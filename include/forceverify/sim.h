// The simulated cell: a generator of insertion force traces of the paper's part (a cylinder
// with one lateral hole, inserted into a fixture: hole up seats deeper = positive, hole down
// sits higher = negative), and a verification oracle that knows the simulated truth.
// Model, calibration against the real recordings and the defaults' rationale: docs/SIMULATOR.md.
//
// Determinism: every random number comes from std::mt19937_64 (whose output the standard
// fixes) through distributions implemented here (uniform from the top 53 bits, normal by
// Box-Muller), so a (seed, options) pair gives the same traces on every conforming
// platform, up to the last-ulp differences of std::log/std::sin/std::cos/std::exp of the
// C library. Trial i depends only on (seed, i, its label), not on the other trials.
#pragma once

#include <cstdint>
#include <string>
#include <unordered_map>
#include <vector>

#include "forceverify/status.h"
#include "forceverify/trace.h"
#include "forceverify/verifier.h"

namespace forceverify {

// Every knob of the simulated cell. Units in the field names; ranges checked by Validate().
// The defaults are calibrated against /work/shared/data/fera (see docs/SIMULATOR.md, where
// each default is justified) and tuned so that the default online experiment is in the
// paper's regime; they are a model choice, not a measurement.
struct SimOptions {
  // Dataset.
  int trials = 704;     // >= 1
  int positives = 297;  // in [0, trials]; the order of classes is a seeded shuffle
  uint64_t seed = 1;
  double difficulty = 0.5;        // [0, 1]: 0 = class differences at full size, 1 = none
  double sample_rate_hz = 500.0;  // > 0
  double duration_s = 2.0;        // > 0; samples = round(duration * rate)

  // Approach: the payload hangs on the sensor and swings.
  double bias_mean_n = -3.2;      // Fz before contact (sensor offset + payload weight), N
  double bias_sd_n = 1.0;         // trial-to-trial sd of the bias, N, >= 0
  double swing_sd_n = 1.0;        // sd of the payload oscillation during the approach, N, >= 0
  double noise_sd_n = 1.0;        // white noise while the robot moves (motion vibration), N, >= 0
  double rest_noise_sd_n = 0.16;  // white sensor noise once the robot has stopped, N, >= 0
  double drift_sd_n_per_s = 0.4;  // sd of a linear sensor drift, N/s, >= 0

  // Contact timing: the start height varies with the grasp-height error and the previous
  // move; the travel to contact at the commanded speed sets the contact time.
  double contact_mean_s = 0.86;   // usual contact time, s, in (0, duration)
  double contact_sd_s = 0.07;     // its sd (grasp-height error / speed), s, >= 0
  double early_start_rate = 0.2;  // share of trials starting lower: contact U(early_min, early_max)
  double early_min_s = 0.25;
  double early_max_s = 0.65;
  double speed_sd = 0.1;       // relative sd of the approach speed, >= 0 (scales the impact)
  double contact_min_s = 0.2;  // contact times are clamped to [contact_min_s, contact_max_s]
  double contact_max_s = 1.4;

  // Contact: impact peak with ringing, compression while the robot still moves, then the
  // part rests in the fixture (payload weight relieved) and the press force relaxes.
  double peak_median_n = 18.0;  // median impact peak above the bias, N, > 0
  double peak_log_sd = 0.35;    // lognormal sd of the peak, >= 0
  double ring_hz_min = 15.0;    // ringing frequency range, Hz
  double ring_hz_max = 30.0;
  double ring_decay_s = 0.08;    // ringing decay time constant, s, > 0
  double weight_relief_n = 4.0;  // rise of the level when the fixture takes the weight, N
  double press_mean_n = 0.0;     // press force (positive part) when the robot stops, N
  double press_sd_n = 1.2;       // its sd, N, >= 0
  double overtravel_s = 0.25;    // mean time the robot keeps moving after contact, s, > 0
  double friction_mean = 0.5;    // friction factor in [0, 1]: raises peak and slows the seating
  double friction_sd = 0.15;
  double slide_n = 8.0;        // sliding-friction force while the part slides in, N, >= 0
                               // (times the friction factor; ends when the robot stops)
  double relax_decay_s = 1.0;  // press-force relaxation time constant after the stop, s, > 0
  double relax_share = 0.3;    // share of the press force that relaxes away, [0, 1]

  // Class differences at difficulty 0 (scaled by 1 - difficulty): the negative (hole down)
  // part bottoms out higher, so it touches earlier and is compressed more when the robot
  // reaches its target.
  double neg_contact_earlier_s = 0.16;  // s, >= 0
  double neg_press_extra_n = 16.0;      // extra plateau of negatives (x U(0.5, 1.5)), N, >= 0
  double neg_peak_factor = 1.3;         // negatives' peak multiplier, >= 0

  // Outliers (rates are per-trial probabilities, [0, 1]; independent of the class).
  double jam_rate = 0.02;             // stick-slip: a second, higher peak 40-150 ms after contact
  double double_contact_rate = 0.04;  // the part touches the chamfer, lifts, touches again
  double spike_rate = 0.02;           // a sensor spike of 20-60 N lasting 1-3 samples
  double miss_rate = 0.01;            // the part never reaches the bottom in the window

  Status Validate() const;  // InvalidArgument naming the field and the value
};

enum class SimOutlier { kNone = 0, kJam = 1, kDoubleContact = 2, kSpike = 3, kMiss = 4 };
std::string_view SimOutlierName(SimOutlier outlier);  // "none", "jam", ...

// The hidden parameters of one simulated trial (for tests, figures and debugging).
struct SimTrialInfo {
  Label label = Label::kNegative;
  double contact_time_s = 0;
  double peak_n = 0;     // impact peak above the bias
  double plateau_n = 0;  // level when the robot stops, absolute
  double bias_n = 0;
  SimOutlier outlier = SimOutlier::kNone;
};

struct SimDataset {
  std::vector<Trial> trials;       // ids "sim_0000".."sim_0703", labels set
  std::vector<SimTrialInfo> info;  // same order
};

// One trial with the given index and label: channels fx, fy, fz, mx, my, mz (only fz is
// modelled; the others are calibrated noise around their real biases), at sample_rate_hz,
// start_time_s = 0. Deterministic in (options, index, label).
Result<Trial> SimulateTrial(const SimOptions& options, int index, Label label,
                            SimTrialInfo* info = nullptr);

// options.trials trials, options.positives of them positive, in a shuffled class order
// determined by the seed. InvalidArgument when options.Validate() fails.
Result<SimDataset> SimulateDataset(const SimOptions& options);

// The simulated height check: the stored truth of a trial, flipped with probability
// `label_error_rate` (seeded by (seed, trial id), so the same trial always gets the same
// answer regardless of call order). Thread-compatible (no shared mutable state besides the
// call counter; guard concurrent use).
class SimulatedOracle : public VerificationOracle {
 public:
  struct Options {
    double cost_s = 5.0;            // seconds one verification costs, >= 0
    double label_error_rate = 0.0;  // [0, 1]
    uint64_t seed = 1;
  };
  // Truth by trial id. InvalidArgument (from Create) on a bad rate or cost.
  static Result<SimulatedOracle> Create(std::unordered_map<int64_t, Label> truth, Options options);
  // Ids are the positions 0..n-1 of `trials` (all must be labelled).
  static Result<SimulatedOracle> Create(const std::vector<Trial>& trials, Options options);

  // NotFound naming the id when the oracle has no truth for it. Source kSimulator.
  Result<VerifiedLabel> Verify(int64_t trial_id, const Trace& trace) override;
  double cost_s() const override { return options_.cost_s; }
  int64_t calls() const { return calls_; }
  int64_t errors() const { return errors_; }  // labels flipped so far

 private:
  SimulatedOracle(std::unordered_map<int64_t, Label> truth, Options options)
      : truth_(std::move(truth)), options_(options) {}
  std::unordered_map<int64_t, Label> truth_;
  Options options_;
  int64_t calls_ = 0;
  int64_t errors_ = 0;
};

}  // namespace forceverify
