// Gates (gates.h): parsing, the neighbourhood bound, leave-one-out calibration, and the
// statistical guarantees on synthetic streams with known error rates.
#include "forceverify/gates.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "forceverify/bounds.h"

namespace forceverify {
namespace {

std::vector<Neighbor> Votes(int positives, int k) {
  std::vector<Neighbor> out;
  for (int i = 0; i < k; ++i) {
    out.push_back(Neighbor{i, static_cast<size_t>(i), 0.01 * (i + 1),
                           i < positives ? Label::kPositive : Label::kNegative});
  }
  return out;
}

// The largest number of exceedances X ~ Bin(runs, p) reaches with probability < 1e-3: the
// slack allowed on a violation count whose rate must be <= p (one-sided, 99.9%).
int AllowedViolations(int runs, double p) {
  int x = 0;
  while (BinomialCdf(x, runs, p) < 0.999) ++x;
  return x;
}

// ---------------------------------------------------------------- parsing

TEST(GateParseTest, SpecsRoundTripThroughName) {
  for (const char* spec :
       {"wilson:target=0.25:conf=0.95", "cp:target=0.3:conf=0.9", "ltt:alpha=0.05:delta=0.1",
        "ltt:alpha=0.01:delta=0.05:pvalue=hb", "distance:q=0.95", "distance:q=0.9:stat=mean",
        "distance:q=0.95+lvalue:100", "distance:q=0.99+ltt:alpha=0.05:delta=0.05"}) {
    auto rule = ParseDecisionRule(spec);
    ASSERT_TRUE(rule) << spec << ": " << rule.error().ToString();
    EXPECT_EQ((*rule)->Name(), spec);
  }
  auto defaulted = ParseDecisionRule("wilson:target=0.25");
  ASSERT_TRUE(defaulted);
  EXPECT_EQ((*defaulted)->Name(), "wilson:target=0.25:conf=0.95");
  auto ltt = ParseDecisionRule("ltt:alpha=0.02");
  ASSERT_TRUE(ltt);
  EXPECT_EQ((*ltt)->Name(), "ltt:alpha=0.02:delta=0.05");
}

TEST(GateParseTest, ErrorsNameTheField) {
  struct Case {
    const char* spec;
    const char* message;
  } cases[] = {
      {"wilson:target=2", "decision rule 'wilson:target=2': target must be in (0, 1], got 2"},
      {"wilson", "decision rule 'wilson': missing field 'target'"},
      {"cp:target=0.2:conf=1",
       "decision rule 'cp:target=0.2:conf=1': conf must be in (0, 1), got 1"},
      {"cp:target=0.2:cnf=0.9",
       "decision rule 'cp:target=0.2:cnf=0.9': unknown field 'cnf' (expected target, conf)"},
      {"ltt:alpha=abc", "decision rule 'ltt:alpha=abc': alpha must be in (0, 1), got abc"},
      {"ltt:alpha=0.1:pvalue=t",
       "decision rule 'ltt:alpha=0.1:pvalue=t': pvalue must be binomial or hb, got t"},
      {"distance:q=0.9:q=0.8", "decision rule 'distance:q=0.9:q=0.8': field 'q' given twice"},
      {"distance:0.9", "decision rule 'distance:0.9': field '0.9' is not key=value"},
      {"distance:q=0.9+", "decision rule 'distance:q=0.9+': empty part in conjunction"},
  };
  for (const Case& c : cases) {
    auto rule = ParseDecisionRule(c.spec);
    ASSERT_FALSE(rule) << c.spec;
    EXPECT_EQ(rule.error().code, ErrorCode::kInvalidArgument);
    EXPECT_EQ(rule.error().message, c.message);
  }
  auto bad_part = ParseDecisionRule("distance:q=0.9+lvalue:200");
  ASSERT_FALSE(bad_part);
  EXPECT_NE(bad_part.error().message.find("lvalue:200"), std::string::npos);
}

// ---------------------------------------------------------------- neighbourhood bound

TEST(NeighborhoodBoundTest, AcceptsExactlyWhenTheBoundIsBelowTarget) {
  for (BoundKind kind : {BoundKind::kWilson, BoundKind::kClopperPearson}) {
    for (double target : {0.2, 0.25, 0.3, 0.45}) {
      NeighborhoodBoundRule rule(kind, target, 0.95);
      for (int pos = 0; pos <= 11; ++pos) {
        const Decision d = rule.Decide(Votes(pos, 11));
        const int errors = std::min(pos, 11 - pos);
        const bool expect_accept = UpperBound(kind, errors, 11, 0.95) <= target;
        if (expect_accept) {
          EXPECT_EQ(d.verdict, pos > 5 ? Verdict::kPositive : Verdict::kNegative) << pos;
          EXPECT_TRUE(d.reason.empty());
        } else {
          EXPECT_EQ(d.verdict, Verdict::kUncertain) << pos;
          EXPECT_FALSE(d.reason.empty());
        }
        EXPECT_EQ(d.positive_votes, pos);
      }
    }
  }
  // k = 11 at 95%: unanimity gives Wilson 0.1975 and CP 0.2384, so target 0.2 separates them.
  EXPECT_EQ(NeighborhoodBoundRule(BoundKind::kWilson, 0.2, 0.95).Decide(Votes(11, 11)).verdict,
            Verdict::kPositive);
  const Decision cp =
      NeighborhoodBoundRule(BoundKind::kClopperPearson, 0.2, 0.95).Decide(Votes(11, 11));
  EXPECT_EQ(cp.verdict, Verdict::kUncertain);
  EXPECT_EQ(cp.reason, "cp upper 0.2384 > target 0.2 (0/11 disagree)");
}

// Neighbourhoods whose votes (and the query's label) are drawn iid with a known disagreement
// rate p: the Clopper-Pearson gate may accept a neighbourhood with p > target in at most
// 1 - conf of the draws, whatever p is.
TEST(NeighborhoodBoundTest, ClopperPearsonAcceptsBadNeighbourhoodsRarely) {
  const int k = 11, runs = 4000;
  for (double conf : {0.8, 0.9}) {
    const double target = 0.35;
    NeighborhoodBoundRule rule(BoundKind::kClopperPearson, target, conf);
    for (double p : {0.36, 0.4, 0.5}) {
      std::mt19937_64 rng(static_cast<uint64_t>(p * 1000 + conf * 7));
      std::bernoulli_distribution wrong(p);
      int accepted = 0;
      for (int r = 0; r < runs; ++r) {
        int pos = 0;
        for (int i = 0; i < k; ++i) pos += !wrong(rng);  // true label positive
        accepted += rule.Decide(Votes(pos, k)).verdict == Verdict::kPositive;
      }
      EXPECT_LE(accepted, AllowedViolations(runs, 1 - conf)) << "p=" << p << " conf=" << conf;
    }
  }
}

// ---------------------------------------------------------------- leave-one-out

TEST(LeaveOneOutTest, MatchesBruteForceWithoutSelf) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0, 1);
  NeighborIndex index(Metric{MetricKind::kEuclidean}, 2);
  std::vector<std::array<double, 2>> xs;
  std::vector<Label> labels;
  for (int i = 0; i < 40; ++i) {
    const Label label = i % 3 == 0 ? Label::kPositive : Label::kNegative;
    std::array<double, 2> x{noise(rng) + (label == Label::kPositive ? 1.5 : 0), noise(rng)};
    ASSERT_TRUE(index.Add(i, x, label));
    xs.push_back(x);
    labels.push_back(label);
  }
  const int k = 5;
  const auto loo = LeaveOneOutVotes(index, k);
  ASSERT_EQ(loo.size(), xs.size());
  for (size_t i = 0; i < xs.size(); ++i) {
    std::vector<std::pair<double, size_t>> d;
    for (size_t j = 0; j < xs.size(); ++j) {
      if (j != i) d.push_back({std::hypot(xs[i][0] - xs[j][0], xs[i][1] - xs[j][1]), j});
    }
    std::sort(d.begin(), d.end());
    int pos = 0;
    double sum = 0;
    for (int r = 0; r < k; ++r) {
      pos += labels[d[r].second] == Label::kPositive;
      sum += d[r].first;
    }
    EXPECT_EQ(loo[i].label, labels[i]);
    EXPECT_EQ(loo[i].majority, pos * 2 > k ? Label::kPositive : Label::kNegative);
    EXPECT_EQ(loo[i].majority_votes, std::max(pos, k - pos));
    EXPECT_NEAR(loo[i].kth_distance, d[k - 1].first, 1e-12);
    EXPECT_NEAR(loo[i].mean_distance, sum / k, 1e-12);
  }
  EXPECT_TRUE(LeaveOneOutVotes(index, 40).empty());  // needs k + 1 rows
  EXPECT_EQ(LeaveOneOutVotes(index, 39).size(), 40u);
}

// ---------------------------------------------------------------- Learn-then-Test

// Calibration rows with a known error rate per majority-vote count m (k = 11):
//   P(m)  = .10 .10 .15 .20 .20 .25  for m = 6..11
//   error = .40 .25 .146 .06 .03 .01
// so the true error rate among rows with m >= lambda is R(11) = .010, R(10) = .0189,
// R(9) = .0315, R(8) = .0530, R(7) = .0728: with alpha = 0.05 every lambda <= 8 violates,
// and R(8) sits just above alpha, which makes the delta guarantee tight.
constexpr double kShare[] = {0.10, 0.10, 0.15, 0.20, 0.20, 0.25};
constexpr double kError[] = {0.40, 0.25, 0.146, 0.06, 0.03, 0.01};

double TrueRisk(int lambda) {
  double num = 0, den = 0;
  for (int m = lambda; m <= 11; ++m) {
    num += kShare[m - 6] * kError[m - 6];
    den += kShare[m - 6];
  }
  return num / den;
}

std::vector<LooVote> SyntheticCalibration(std::mt19937_64& rng, int rows) {
  std::discrete_distribution<int> share(std::begin(kShare), std::end(kShare));
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<LooVote> out;
  for (int i = 0; i < rows; ++i) {
    LooVote v;
    v.majority = Label::kPositive;
    v.majority_votes = 6 + share(rng);
    v.label = u(rng) < kError[v.majority_votes - 6] ? Label::kNegative : Label::kPositive;
    out.push_back(v);
  }
  return out;
}

TEST(LearnThenTestTest, FalsePositiveRateAboveAlphaAtMostDeltaOfRuns) {
  ASSERT_GT(TrueRisk(8), 0.05);
  ASSERT_LT(TrueRisk(9), 0.05);
  const int runs = 1000, rows = 800;
  for (PValueKind pvalue : {PValueKind::kBinomial, PValueKind::kHoeffdingBentkus}) {
    for (double delta : {0.1, 0.2}) {
      LttOptions options{0.05, delta, pvalue};
      std::mt19937_64 rng(42 + static_cast<uint64_t>(delta * 100));
      int violations = 0, useful = 0;
      for (int r = 0; r < runs; ++r) {
        const LttCalibration cal =
            CalibrateLtt(SyntheticCalibration(rng, rows), Label::kPositive, 11, options);
        if (!cal.min_votes) continue;  // abstains on every positive: no false positives
        violations += TrueRisk(*cal.min_votes) > options.alpha;
        useful += *cal.min_votes <= 9;
      }
      EXPECT_LE(violations, AllowedViolations(runs, delta)) << "delta " << delta;
      // Not vacuous: the exact test usually reaches lambda = 9 (R = 0.0315) with 800 rows.
      if (pvalue == PValueKind::kBinomial) EXPECT_GT(useful, runs / 2) << "delta " << delta;
    }
  }
}

// The same calibration without the guarantee (lowest lambda whose empirical rate <= alpha)
// violates in far more than delta of the runs: the test above has the power to fail.
TEST(LearnThenTestTest, EmpiricalThresholdWouldViolate) {
  std::mt19937_64 rng(3);
  const int runs = 400;
  int violations = 0;
  for (int r = 0; r < runs; ++r) {
    const auto votes = SyntheticCalibration(rng, 800);
    int chosen = 12;
    for (int lambda = 11; lambda >= 6; --lambda) {
      int acc = 0, err = 0;
      for (const auto& v : votes) {
        if (v.majority_votes >= lambda) {
          ++acc;
          err += v.label != v.majority;
        }
      }
      if (acc > 0 && err <= 0.05 * acc)
        chosen = lambda;
      else
        break;
    }
    violations += chosen <= 11 && TrueRisk(chosen) > 0.05;
  }
  EXPECT_GT(violations, runs / 4);
}

TEST(LearnThenTestTest, UncertainUntilCalibratedThenUsesThreshold) {
  LearnThenTestRule rule({0.05, 0.05, PValueKind::kBinomial});
  const Decision before = rule.Decide(Votes(11, 11));
  EXPECT_EQ(before.verdict, Verdict::kUncertain);
  EXPECT_EQ(before.reason, "ltt: not calibrated yet");

  // Two well separated clusters: every LOO vote is unanimous and right.
  NeighborIndex index(Metric{MetricKind::kEuclidean}, 1);
  for (int i = 0; i < 200; ++i) {
    const bool pos = i % 2 == 0;
    const double x[1] = {(pos ? 10.0 : 0.0) + 0.001 * i};
    ASSERT_TRUE(index.Add(i, x, pos ? Label::kPositive : Label::kNegative));
  }
  auto fitted = rule.Fit(index, 11);
  ASSERT_NE(fitted, nullptr);
  const auto& ltt = dynamic_cast<const LearnThenTestRule&>(*fitted);
  // 100 positive rows, 0 errors: p = 0.95^100 = 0.0059 <= 0.05 at every lambda.
  ASSERT_TRUE(ltt.calibration(Label::kPositive).min_votes);
  EXPECT_EQ(*ltt.calibration(Label::kPositive).min_votes, 6);
  EXPECT_EQ(ltt.calibration(Label::kPositive).accepted, 100);
  EXPECT_NEAR(ltt.calibration(Label::kPositive).p_value, std::pow(0.95, 100), 1e-12);
  EXPECT_EQ(fitted->Decide(Votes(11, 11)).verdict, Verdict::kPositive);
  EXPECT_EQ(fitted->Decide(Votes(7, 11)).verdict, Verdict::kPositive);
  EXPECT_EQ(fitted->Decide(Votes(0, 11)).verdict, Verdict::kNegative);
  EXPECT_EQ(fitted->Decide(Votes(5, 6)).verdict, Verdict::kUncertain);  // wrong k

  // 50 rows per label are too few for alpha = 0.05, delta = 0.05 (0.95^50 = 0.077).
  NeighborIndex small(Metric{MetricKind::kEuclidean}, 1);
  for (int i = 0; i < 100; ++i) {
    const bool pos = i % 2 == 0;
    const double x[1] = {(pos ? 10.0 : 0.0) + 0.001 * i};
    ASSERT_TRUE(small.Add(i, x, pos ? Label::kPositive : Label::kNegative));
  }
  auto weak = rule.Fit(small, 11);
  const Decision d = weak->Decide(Votes(11, 11));
  EXPECT_EQ(d.verdict, Verdict::kUncertain);
  EXPECT_EQ(d.reason, "ltt: positive not calibratable (50 rows, p=0.0769 > delta)");
}

// ---------------------------------------------------------------- distance rejection

TEST(DistanceRuleTest, ConformalQuantileRank) {
  std::vector<double> v;
  for (int i = 1; i <= 19; ++i) v.push_back(i);
  EXPECT_EQ(DistanceRule::ConformalQuantile(v, 0.95), 19.0);  // rank ceil(20 * .95) = 19
  EXPECT_EQ(DistanceRule::ConformalQuantile(v, 0.5), 10.0);
  EXPECT_FALSE(DistanceRule::ConformalQuantile(v, 0.96));  // rank 20 > 19
  EXPECT_FALSE(DistanceRule::ConformalQuantile({}, 0.5));
}

// For exchangeable queries the conformal threshold keeps at least q of them (marginally).
TEST(DistanceRuleTest, KeepsAtLeastQOfExchangeableQueries) {
  std::mt19937_64 rng(11);
  std::exponential_distribution<double> dist(1.0);
  const double q = 0.9;
  const int runs = 2000, n = 30;
  int rejected = 0;
  for (int r = 0; r < runs; ++r) {
    std::vector<double> cal(n);
    for (double& x : cal) x = dist(rng);
    const double thr = *DistanceRule::ConformalQuantile(cal, q);
    rejected += dist(rng) > thr;
  }
  // P(reject) <= 1 - q = 0.1 exactly for continuous scores (here 1 - 28/31 = 0.097).
  EXPECT_LE(rejected, AllowedViolations(runs, 1 - q));
  EXPECT_GT(rejected, runs / 20);  // and not vacuous
}

TEST(DistanceRuleTest, AbstainsOnNovelQueries) {
  NeighborIndex index(Metric{MetricKind::kEuclidean}, 1);
  for (int i = 0; i < 60; ++i) {
    const double x[1] = {0.01 * i};
    ASSERT_TRUE(index.Add(i, x, i < 30 ? Label::kNegative : Label::kPositive));
  }
  DistanceRule rule(0.95, DistanceStat::kKth);
  EXPECT_EQ(rule.Decide(Votes(11, 11)).reason, "distance: not calibrated yet");
  auto fitted = rule.Fit(index, 5);
  const auto& dr = dynamic_cast<const DistanceRule&>(*fitted);
  ASSERT_TRUE(dr.threshold());
  // LOO 5th-neighbour distances: 56 interior rows 0.03, rows 1 and 58 0.04, rows 0 and 59
  // 0.05; the rank ceil(61 * 0.95) = 58 value is 0.04.
  EXPECT_NEAR(*dr.threshold(), 0.04, 1e-9);
  const double near[1] = {0.555};
  const double far[1] = {3.0};
  Decision d_near = fitted->Decide(*index.Search(near, 5));
  EXPECT_EQ(d_near.verdict, Verdict::kPositive);
  Decision d_far = fitted->Decide(*index.Search(far, 5));
  EXPECT_EQ(d_far.verdict, Verdict::kUncertain);
  EXPECT_EQ(d_far.reason.rfind("distance: novel, k-th distance ", 0), 0u) << d_far.reason;

  // Composed with the l-Value rule: both must decide.
  auto both = ParseDecisionRule("distance:q=0.95+lvalue:100");
  ASSERT_TRUE(both);
  auto both_fitted = (*both)->Fit(index, 5);
  ASSERT_NE(both_fitted, nullptr);
  EXPECT_EQ(both_fitted->Decide(*index.Search(near, 5)).verdict, Verdict::kPositive);
  EXPECT_EQ(both_fitted->Decide(*index.Search(far, 5)).verdict, Verdict::kUncertain);
  const double mixed[1] = {0.295};  // neighbours on both sides of the class boundary
  const Decision d_mixed = both_fitted->Decide(*index.Search(mixed, 5));
  EXPECT_EQ(d_mixed.verdict, Verdict::kUncertain);
  EXPECT_NE(d_mixed.reason.find("l=100%"), std::string::npos) << d_mixed.reason;
}

}  // namespace
}  // namespace forceverify
