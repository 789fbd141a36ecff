// The simulated cell: determinism, sizes, the difficulty knob, calibration ranges against the
// real recordings' statistics (docs/SIMULATOR.md), the oracle, the CSV round trip and the
// paper's findings on the default setting.
#include "forceverify/sim.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <numeric>
#include <random>

#include "forceverify/io/dataset.h"
#include "forceverify/signal.h"
#include "forceverify/verifier.h"

namespace forceverify {
namespace {

using ::testing::HasSubstr;

const SimDataset& DefaultDataset() {
  static const SimDataset* dataset = [] {
    auto d = SimulateDataset(SimOptions{});
    EXPECT_TRUE(d) << d.error().ToString();
    return new SimDataset(std::move(*d));
  }();
  return *dataset;
}

std::span<const double> Fz(const Trial& t) { return *t.trace.Channel(Axis::kFz); }

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

TEST(SimulatorTest, DefaultSizesAndClassCounts) {
  const SimDataset& d = DefaultDataset();
  ASSERT_EQ(d.trials.size(), 704u);
  ASSERT_EQ(d.info.size(), 704u);
  int positives = 0;
  for (const Trial& t : d.trials) {
    ASSERT_TRUE(t.label);
    positives += *t.label == Label::kPositive;
    EXPECT_EQ(t.trace.num_samples(), 1000u);
    EXPECT_DOUBLE_EQ(t.trace.sample_rate_hz, 500.0);
    EXPECT_DOUBLE_EQ(t.trace.duration_s(), 2.0);
    for (Axis a : {Axis::kFx, Axis::kFy, Axis::kFz, Axis::kMx, Axis::kMy, Axis::kMz}) {
      ASSERT_TRUE(t.trace.Channel(a)) << t.trace.id;
    }
    for (double x : Fz(t)) ASSERT_TRUE(std::isfinite(x));
  }
  EXPECT_EQ(positives, 297);
  EXPECT_EQ(d.trials.front().trace.id, "sim_0000");
  EXPECT_EQ(d.trials.back().trace.id, "sim_0703");
  // The class order is shuffled, not blocked.
  int first_half = 0;
  for (size_t i = 0; i < 352; ++i) first_half += *d.trials[i].label == Label::kPositive;
  EXPECT_GT(first_half, 100);
  EXPECT_LT(first_half, 200);
}

TEST(SimulatorTest, ConfigurableSizeAndRate) {
  SimOptions o;
  o.trials = 9;
  o.positives = 9;
  o.sample_rate_hz = 250;
  o.duration_s = 1.5;
  auto d = SimulateDataset(o);
  ASSERT_TRUE(d);
  ASSERT_EQ(d->trials.size(), 9u);
  for (const Trial& t : d->trials) {
    EXPECT_EQ(*t.label, Label::kPositive);
    EXPECT_EQ(t.trace.num_samples(), 375u);
  }
}

TEST(SimulatorTest, DeterministicPerSeed) {
  SimOptions o;
  o.trials = 20;
  o.positives = 8;
  auto a = SimulateDataset(o);
  auto b = SimulateDataset(o);
  ASSERT_TRUE(a && b);
  for (size_t i = 0; i < a->trials.size(); ++i) {
    EXPECT_EQ(a->trials[i].label, b->trials[i].label);
    EXPECT_EQ(a->trials[i].trace.channels, b->trials[i].trace.channels) << i;
  }
  o.seed = 2;
  auto c = SimulateDataset(o);
  ASSERT_TRUE(c);
  EXPECT_NE(a->trials[0].trace.channels, c->trials[0].trace.channels);
  // Trial i depends on (seed, i, label) only, not on the dataset size.
  auto single = SimulateTrial(SimOptions{}, 7, *a->trials[7].label);
  ASSERT_TRUE(single);
  EXPECT_EQ(single->trace.channels, a->trials[7].trace.channels);
  // Golden values: a change of the generator must be deliberate (re-run the calibration
  // and update docs/SIMULATOR.md). Tolerance for the C library's last-ulp differences.
  EXPECT_EQ(*a->trials[0].label, Label::kPositive);
  EXPECT_NEAR(Fz(a->trials[0])[0], -0.83406176050501002, 1e-9);
  EXPECT_NEAR(Fz(a->trials[0])[500], 2.2515452075166569, 1e-9);
}

TEST(SimulatorTest, DifficultyBlendsTheClassesAway) {
  SimOptions o;
  o.difficulty = 1.0;
  for (int i = 0; i < 5; ++i) {
    auto pos = SimulateTrial(o, i, Label::kPositive);
    auto neg = SimulateTrial(o, i, Label::kNegative);
    ASSERT_TRUE(pos && neg);
    EXPECT_EQ(pos->trace.channels, neg->trace.channels) << "difficulty 1: classes identical";
  }
  // At difficulty 0 the negative part sits higher: earlier contact, higher plateau.
  o.difficulty = 0.0;
  SimTrialInfo ip, in;
  ASSERT_TRUE(SimulateTrial(o, 3, Label::kPositive, &ip));
  ASSERT_TRUE(SimulateTrial(o, 3, Label::kNegative, &in));
  EXPECT_NEAR(ip.contact_time_s - in.contact_time_s, o.neg_contact_earlier_s, 1e-12);
  EXPECT_GT(in.plateau_n, ip.plateau_n + 0.5 * o.neg_press_extra_n - 1e-9);
  EXPECT_GT(in.peak_n, ip.peak_n);
}

// Ranges measured on /work/shared/data/fera by scripts/sim_vs_real_stats.py (docs/SIMULATOR.md).
TEST(SimulatorTest, CalibratedStatisticsAreInTheRealRanges) {
  const SimDataset& d = DefaultDataset();
  std::vector<double> level, moving_noise, rest_noise, peak, contact_pos, contact_neg;
  for (size_t i = 0; i < d.trials.size(); ++i) {
    auto fz = Fz(d.trials[i]);
    std::vector<double> first(fz.begin(), fz.begin() + 100);
    level.push_back(Median(first));
    auto smooth = SavitzkyGolay(fz, 15, 2);
    ASSERT_TRUE(smooth);
    auto sd = [&](size_t from, size_t to) {
      double s = 0, s2 = 0;
      for (size_t k = from; k < to; ++k) {
        const double r = fz[k] - (*smooth)[k];
        s += r;
        s2 += r * r;
      }
      const double n = static_cast<double>(to - from);
      return std::sqrt(s2 / n - (s / n) * (s / n));
    };
    moving_noise.push_back(sd(0, 150));
    rest_noise.push_back(sd(750, 1000));
    peak.push_back(*std::max_element(fz.begin(), fz.end()));
    const double tc = d.info[i].contact_time_s;
    if (std::isfinite(tc)) {
      EXPECT_GE(tc, 0.2 - 0.16);
      EXPECT_LE(tc, 1.4);
      (*d.trials[i].label == Label::kPositive ? contact_pos : contact_neg).push_back(tc);
    }
  }
  // Real: approach level median -3.4 N; noise 0.92 N moving, 0.15 N at rest; peaks 9-40 N.
  EXPECT_NEAR(Median(level), -3.4, 0.5);
  EXPECT_NEAR(Median(moving_noise), 0.92, 0.1);
  EXPECT_NEAR(Median(rest_noise), 0.15, 0.03);
  const double peak_median = Median(peak);
  EXPECT_GT(peak_median, 15);
  EXPECT_LT(peak_median, 30);
  std::sort(peak.begin(), peak.end());
  EXPECT_GT(peak[peak.size() / 10], 8);
  EXPECT_LT(peak[peak.size() * 9 / 10], 50);
  // Real: contact medians 0.86 s (positive), 0.78 s (negative).
  EXPECT_NEAR(Median(contact_pos), 0.86, 0.05);
  EXPECT_NEAR(Median(contact_neg), 0.78, 0.05);
}

TEST(SimulatorTest, OutlierRates) {
  const SimDataset& d = DefaultDataset();
  std::map<SimOutlier, int> count;
  for (const SimTrialInfo& i : d.info) ++count[i.outlier];
  // Binomial(704, p): counts within generous bounds (p = 0.02 -> mean 14, sd 3.7).
  EXPECT_GE(count[SimOutlier::kJam], 3);
  EXPECT_LE(count[SimOutlier::kJam], 30);
  EXPECT_GE(count[SimOutlier::kDoubleContact], 12);
  EXPECT_LE(count[SimOutlier::kDoubleContact], 50);
  EXPECT_GE(count[SimOutlier::kSpike], 3);
  EXPECT_GE(count[SimOutlier::kMiss], 1);
  SimOptions o;
  o.trials = 10;
  o.positives = 5;
  o.jam_rate = 0;
  o.double_contact_rate = 0;
  o.miss_rate = 0;
  o.spike_rate = 1;
  auto spikes = SimulateDataset(o);
  ASSERT_TRUE(spikes);
  for (size_t i = 0; i < spikes->trials.size(); ++i) {
    EXPECT_EQ(spikes->info[i].outlier, SimOutlier::kSpike);
    auto fz = Fz(spikes->trials[i]);
    double jump = 0;
    for (size_t k = 1; k < fz.size(); ++k) jump = std::max(jump, std::abs(fz[k] - fz[k - 1]));
    EXPECT_GT(jump, 15) << "a 20-60 N spike";
  }
}

TEST(SimulatorTest, ValidateNamesTheField) {
  struct Case {
    std::function<void(SimOptions&)> mutate;
    std::string text;
  };
  const std::vector<Case> cases = {
      {[](SimOptions& o) { o.trials = 0; }, "option trials: must be >= 1, got 0"},
      {[](SimOptions& o) { o.positives = 705; },
       "option positives: must be in [0, trials = 704], got 705"},
      {[](SimOptions& o) { o.difficulty = 1.5; }, "option difficulty: must be in [0, 1], got 1.5"},
      {[](SimOptions& o) { o.sample_rate_hz = 0; }, "option sample_rate_hz"},
      {[](SimOptions& o) { o.jam_rate = -0.1; }, "option jam_rate"},
      {[](SimOptions& o) {
         o.jam_rate = 0.6;
         o.spike_rate = 0.6;
       },
       "must be <= 1"},
  };
  for (const Case& c : cases) {
    SimOptions o;
    c.mutate(o);
    auto d = SimulateDataset(o);
    ASSERT_FALSE(d) << c.text;
    EXPECT_EQ(d.error().code, ErrorCode::kInvalidArgument);
    EXPECT_THAT(d.error().message, HasSubstr(c.text));
  }
}

TEST(SimulatedOracleTest, TruthCostAndSeededLabelErrors) {
  SimOptions so;
  so.trials = 400;
  so.positives = 200;
  so.spike_rate = 0;
  auto d = SimulateDataset(so);
  ASSERT_TRUE(d);
  auto exact = SimulatedOracle::Create(d->trials, {});
  ASSERT_TRUE(exact);
  EXPECT_DOUBLE_EQ(exact->cost_s(), 5.0);
  for (size_t i = 0; i < d->trials.size(); ++i) {
    auto v = exact->Verify(static_cast<int64_t>(i), d->trials[i].trace);
    ASSERT_TRUE(v);
    EXPECT_EQ(v->label, *d->trials[i].label);
    EXPECT_EQ(v->source, LabelSource::kSimulator);
  }
  EXPECT_EQ(exact->errors(), 0);
  auto missing = exact->Verify(400, d->trials[0].trace);
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.error().code, ErrorCode::kNotFound);
  EXPECT_THAT(missing.error().message, HasSubstr("trial 400"));

  SimulatedOracle::Options noisy_options;
  noisy_options.label_error_rate = 0.2;
  noisy_options.seed = 9;
  auto noisy = SimulatedOracle::Create(d->trials, noisy_options);
  auto again = SimulatedOracle::Create(d->trials, noisy_options);
  ASSERT_TRUE(noisy && again);
  int flipped = 0;
  for (int i = 399; i >= 0; --i) {  // reverse order: answers do not depend on the call order
    auto a = noisy->Verify(i, d->trials[i].trace);
    auto b = again->Verify(399 - i, d->trials[399 - i].trace);
    ASSERT_TRUE(a && b);
    flipped += a->label != *d->trials[i].label;
  }
  for (int i = 0; i < 400; ++i) {
    EXPECT_EQ(noisy->Verify(i, d->trials[i].trace)->label,
              again->Verify(i, d->trials[i].trace)->label);
  }
  EXPECT_EQ(noisy->errors(), 2 * flipped);
  EXPECT_GT(flipped, 50);  // Binomial(400, 0.2): mean 80, sd 8
  EXPECT_LT(flipped, 110);

  SimulatedOracle::Options bad;
  bad.label_error_rate = 1.5;
  auto b = SimulatedOracle::Create(d->trials, bad);
  ASSERT_FALSE(b);
  EXPECT_THAT(b.error().message, HasSubstr("label_error_rate"));
}

TEST(SimulatorTest, PerTrialCsvRoundTrip) {
  SimOptions o;
  o.trials = 6;
  o.positives = 2;
  auto d = SimulateDataset(o);
  ASSERT_TRUE(d);
  const auto dir = std::filesystem::path(testing::TempDir()) / "fv_sim_roundtrip";
  std::filesystem::remove_all(dir);
  for (const Trial& t : d->trials) ASSERT_TRUE(io::WriteTrialCsv(dir, t));
  auto back = io::LoadDataset(dir);
  ASSERT_TRUE(back) << back.error().ToString();
  ASSERT_EQ(back->trials.size(), 6u);
  for (size_t i = 0; i < 6; ++i) {
    EXPECT_EQ(back->trials[i].trace.id, d->trials[i].trace.id);
    EXPECT_EQ(back->trials[i].label, d->trials[i].label);
    auto a = Fz(back->trials[i]);
    auto b = Fz(d->trials[i]);
    ASSERT_EQ(a.size(), b.size());
    for (size_t k = 0; k < a.size(); ++k) ASSERT_EQ(a[k], b[k]) << i << ":" << k;
  }
  std::filesystem::remove_all(dir);
}

TEST(SimulateCommandTest, WritesTheDataset) {
  const auto dir = std::filesystem::path(testing::TempDir()) / "fv_simulate_cmd";
  std::filesystem::remove_all(dir);
  const std::string cmd = std::string(FV_BINARY) + " simulate --out " + dir.string() +
                          " --trials 12 --positives 5 --seed 3 > /dev/null";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  int trues = 0, falses = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    trues += name.ends_with("_True.csv");
    falses += name.ends_with("_False.csv");
  }
  EXPECT_EQ(trues, 5);
  EXPECT_EQ(falses, 7);
  // A second run into the same folder is refused (no silent mixing of datasets).
  EXPECT_NE(std::system((cmd + " 2>/dev/null").c_str()), 0);
  EXPECT_NE(std::system((std::string(FV_BINARY) + " simulate --out " + dir.string() +
                         "x --difficulty 2 > /dev/null 2>&1")
                            .c_str()),
            0);
  std::filesystem::remove_all(dir);
}

// The paper's findings on the default simulated cell (online protocol, cosine, k = 11,
// refit every 20; a few seeded shuffles to stay fast).
TEST(SimulatorTest, PaperFindingsOnTheDefaultCell) {
  const SimDataset& d = DefaultDataset();
  std::vector<std::vector<double>> x;
  for (const Trial& t : d.trials) {
    auto f = ExtractFeatures(t.trace, FeatureParams{});
    ASSERT_TRUE(f);
    x.push_back(std::move(*f));
  }
  struct Totals {
    int64_t tp = 0, fp = 0, fn = 0, verifications = 0, early_uncertain = 0, late_uncertain = 0;
  };
  auto run = [&](const std::string& rule, int runs) {
    Totals tot;
    for (int r = 0; r < runs; ++r) {
      std::vector<size_t> order(x.size());
      std::iota(order.begin(), order.end(), 0);
      std::mt19937_64 g(100 + r);
      std::shuffle(order.begin(), order.end(), g);
      VerifierOptions vo;
      vo.rule = rule;
      auto v = Verifier::Create(vo);
      EXPECT_TRUE(v);
      for (size_t i = 0; i < order.size(); ++i) {
        const size_t id = order[i];
        Outcome out;
        out.trial_id = static_cast<int64_t>(id);
        out.decision = v->DecideFeatures(x[id]);
        out.truth = d.trials[id].label;
        if (out.decision.verdict == Verdict::kUncertain) {
          out.verified = VerifiedLabel{*d.trials[id].label, LabelSource::kSimulator};
          out.features = x[id];
          if (i >= 100 && i < 300) ++tot.early_uncertain;
          if (i >= 504) ++tot.late_uncertain;
        }
        EXPECT_TRUE(v->Record(out));
      }
      tot.tp += v->counters().tp;
      tot.fp += v->counters().fp;
      tot.fn += v->counters().fn;
      tot.verifications += v->counters().verifications();
    }
    return tot;
  };
  const int runs = 3;
  const Totals strict = run("lvalue:100", runs);
  const Totals majority = run("lvalue:50", runs);
  const double p100 = static_cast<double>(strict.tp) / static_cast<double>(strict.tp + strict.fp);
  const double p50 =
      static_cast<double>(majority.tp) / static_cast<double>(majority.tp + majority.fp);
  const double verified_share = static_cast<double>(strict.verifications) / (704.0 * runs);
  EXPECT_GT(p100, p50);
  EXPECT_GT(p100, 0.94);            // the paper: 97.7 %
  EXPECT_GT(verified_share, 0.40);  // the paper: 401.7 / 704 = 57 %
  EXPECT_LT(verified_share, 0.65);
  // The uncertain share falls as the base grows: instances 100-299 vs 504-703.
  EXPECT_LT(static_cast<double>(strict.late_uncertain) / 200.0,
            static_cast<double>(strict.early_uncertain) / 200.0);
  RecordProperty("precision_l100", std::to_string(p100));
  RecordProperty("precision_l50", std::to_string(p50));
  RecordProperty("verified_share_l100", std::to_string(verified_share));
}

}  // namespace
}  // namespace forceverify
