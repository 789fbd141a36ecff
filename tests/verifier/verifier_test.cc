// The online loop on hand-computed streams (bootstrap, abstain, verify, refit timing), counter
// invariants, Record's validation, and the never-positive-on-doubt guarantees.
#include "forceverify/verifier.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <random>
#include <stdexcept>
#include <thread>

namespace forceverify {
namespace {

using ::testing::ElementsAreArray;
using ::testing::HasSubstr;
using ::testing::StartsWith;

constexpr Label P = Label::kPositive;
constexpr Label N = Label::kNegative;

struct Step {
  double x, y;
  Label truth;
};

// k = 3, B = 4 (min per class ceil(3/2) = 2), euclidean, l = 100 %: a verdict needs 3/3 votes.
// Neighbourhoods are computed by hand in the comments of the expectations below.
const std::vector<Step> kStreamA = {
    {0, 0, N},    {0, 1, N},   {10, 0, P},   {10, 1, P},   // 0-3: bootstrap
    {0, 0.5, N},  {0, 0.4, N}, {10, 0.4, P}, {0, 0.3, N},  // 4-7
    {10, 0.5, P}, {4, 0.5, P}, {6, 0.5, N},                // 8-10
};

VerifierOptions HandOptions(RefitPolicy policy) {
  VerifierOptions o;
  o.k = 3;
  o.metric = Metric{MetricKind::kEuclidean};
  o.rule = "lvalue:100";
  o.bootstrap_min_total = 4;
  o.refit = policy;
  o.refit_every = 2;
  return o;
}

// Decides, verifies with the truth when uncertain, records. Returns the verdicts.
std::vector<Verdict> RunStream(Verifier& v, const std::vector<Step>& stream) {
  std::vector<Verdict> verdicts;
  for (size_t i = 0; i < stream.size(); ++i) {
    const std::vector<double> f = {stream[i].x, stream[i].y};
    Outcome o;
    o.trial_id = static_cast<int64_t>(i);
    o.decision = v.DecideFeatures(f);
    o.truth = stream[i].truth;
    if (o.decision.verdict == Verdict::kUncertain) {
      o.verified = VerifiedLabel{stream[i].truth, LabelSource::kSimulator};
      o.features = f;
    }
    verdicts.push_back(o.decision.verdict);
    EXPECT_TRUE(v.Record(o)) << "trial " << i;
  }
  return verdicts;
}

constexpr Verdict U = Verdict::kUncertain;
constexpr Verdict VP = Verdict::kPositive;
constexpr Verdict VN = Verdict::kNegative;

// Records the model size each Fit() sees, and delegates to the l-Value rule.
class SpyRule : public DecisionRule {
 public:
  explicit SpyRule(std::vector<size_t>* fits) : inner_(100), fits_(fits) {}
  Decision Decide(std::vector<Neighbor> n) const override { return inner_.Decide(std::move(n)); }
  std::string Name() const override { return "spy"; }
  std::shared_ptr<const DecisionRule> Fit(const NeighborIndex& model, int k) const override {
    EXPECT_EQ(k, 3);
    fits_->push_back(model.size());
    return nullptr;
  }

 private:
  LValueRule inner_;
  std::vector<size_t>* fits_;
};

TEST(VerifierHandStream, EveryNRefitTiming) {
  std::vector<size_t> fits;
  auto v = Verifier::Create(HandOptions(RefitPolicy::kEveryN), std::make_unique<SpyRule>(&fits));
  ASSERT_TRUE(v) << v.error().ToString();
  const auto verdicts = RunStream(*v, kStreamA);
  // 0-3 bootstrap; model {0..3} after 3 (2 per class: no 3/3 vote possible).
  // 4 (0,.5): 0,1 N + a P -> U, verified.   5 (0,.4): model still {0..3} -> U; refit {0..5}.
  // 6 (10,.4): 2,3 P + a N -> U, verified.  7 (0,.3): 5,4,0 N -> N; refit {0..6}.
  // 8 (10,.5): 6,2,3 P -> P.                9 (4,.5): 4 (4.0), 0/1 (4.03) N -> N (truth P: FN).
  // refit after 9.  10 (6,.5): 6 (4.001), 2/3 (4.03) P -> P (truth N: FP).
  EXPECT_THAT(verdicts, ElementsAreArray({U, U, U, U, U, U, U, VN, VP, VN, VP}));
  EXPECT_THAT(fits, ElementsAreArray<size_t>({4, 6, 7, 7}));
  const Counters& c = v->counters();
  EXPECT_EQ(c.processed, 11);
  EXPECT_EQ(c.bootstrap_verifications, 4);
  EXPECT_EQ(c.uncertain_verifications, 3);
  EXPECT_EQ(c.decided, 4);
  EXPECT_EQ(c.base_size, 7);
  EXPECT_EQ(v->base().size(), 7u);
  EXPECT_EQ(v->model()->size(), 7u);
  EXPECT_EQ(c.refits, 4);
  EXPECT_EQ(c.tp, 1);
  EXPECT_EQ(c.fp, 1);
  EXPECT_EQ(c.tn, 1);
  EXPECT_EQ(c.fn, 1);
  EXPECT_DOUBLE_EQ(c.precision(), 0.5);
  EXPECT_DOUBLE_EQ(c.recall(), 0.5);
  EXPECT_DOUBLE_EQ(v->seconds_saved(), 4 * 5.0);
}

TEST(VerifierHandStream, ImmediateRefitTiming) {
  std::vector<size_t> fits;
  auto v = Verifier::Create(HandOptions(RefitPolicy::kImmediate), std::make_unique<SpyRule>(&fits));
  ASSERT_TRUE(v);
  const auto verdicts = RunStream(*v, kStreamA);
  // 4 (0,.5) U, refit {0..4}.  5 (0,.4): 4,0,1 N -> N (the every-N model said U).
  // 6 (10,.4): 2,3 P + 4 N -> U, refit {0..4,6}.  7 N, 8 P, 9 N (FN), 10 P (FP).
  EXPECT_THAT(verdicts, ElementsAreArray({U, U, U, U, U, VN, U, VN, VP, VN, VP}));
  EXPECT_THAT(fits, ElementsAreArray<size_t>({4, 5, 6}));
  const Counters& c = v->counters();
  EXPECT_EQ(c.processed, 11);
  EXPECT_EQ(c.bootstrap_verifications, 4);
  EXPECT_EQ(c.uncertain_verifications, 2);
  EXPECT_EQ(c.decided, 5);
  EXPECT_EQ(c.base_size, 6);
  EXPECT_EQ(c.refits, 3);
  EXPECT_EQ(c.tp, 1);
  EXPECT_EQ(c.fp, 1);
  EXPECT_EQ(c.tn, 2);
  EXPECT_EQ(c.fn, 1);
}

TEST(VerifierHandStream, DecisionDetailsAreTheNeighbours) {
  auto v = Verifier::Create(HandOptions(RefitPolicy::kEveryN));
  ASSERT_TRUE(v);
  RunStream(*v, std::vector<Step>(kStreamA.begin(), kStreamA.begin() + 8));
  // Model {0..6} (refits after 3, 5 and 7).
  const std::vector<double> q = {0, 0.47};
  Decision d = v->DecideFeatures(q);
  EXPECT_EQ(d.verdict, VN);
  EXPECT_EQ(d.k, 3);
  EXPECT_EQ(d.positive_votes, 0);
  ASSERT_EQ(d.neighbors.size(), 3u);
  EXPECT_EQ(d.neighbors[0].id, 4);  // (0,.5) at .03
  EXPECT_EQ(d.neighbors[1].id, 5);  // (0,.4) at .07
  EXPECT_EQ(d.neighbors[2].id, 0);  // (0,0) at .47
  EXPECT_NEAR(d.neighbors[0].distance, 0.03, 1e-12);
  EXPECT_TRUE(d.reason.empty());
}

TEST(VerifierWindow, SlidingMetricsAndCycleTime) {
  VerifierOptions o = HandOptions(RefitPolicy::kEveryN);
  o.window = 5;
  auto v = Verifier::Create(o);
  ASSERT_TRUE(v);
  EXPECT_EQ(v->window().size, 0);
  EXPECT_TRUE(std::isnan(v->window().uncertain_share));
  RunStream(*v, kStreamA);
  // Last 5: 6 (verified), 7 TN, 8 TP, 9 FN, 10 FP.
  const WindowStats w = v->window();
  EXPECT_EQ(w.size, 5);
  EXPECT_DOUBLE_EQ(w.precision, 0.5);
  EXPECT_DOUBLE_EQ(w.recall, 0.5);
  EXPECT_DOUBLE_EQ(w.uncertain_share, 0.2);
  EXPECT_DOUBLE_EQ(w.mean_cycle_time_s, 45.0 - 5.0 * 0.8);
}

TEST(VerifierBootstrap, WaitsForEnoughOfEachClass) {
  VerifierOptions o;  // defaults: k = 11, B = 20, 6 per class
  o.metric = Metric{MetricKind::kEuclidean};
  auto v = Verifier::Create(o);
  ASSERT_TRUE(v);
  auto record = [&](int id, Label label) {
    Outcome out;
    out.trial_id = id;
    out.decision = v->DecideFeatures(std::vector<double>{1.0 * id, label == P ? 1.0 : 0.0});
    EXPECT_EQ(out.decision.verdict, U);
    EXPECT_THAT(out.decision.reason, StartsWith("bootstrap"));
    out.verified = VerifiedLabel{label, LabelSource::kHeightCheck};
    out.features = {1.0 * id, label == P ? 1.0 : 0.0};
    ASSERT_TRUE(v->Record(out));
  };
  for (int i = 0; i < 25; ++i) record(i, N);
  for (int i = 25; i < 30; ++i) record(i, P);
  EXPECT_TRUE(v->bootstrapping());  // 30 in base, only 5 positives
  EXPECT_THAT(v->DecideFeatures(std::vector<double>{0, 0}).reason, HasSubstr("positives 5/6"));
  record(30, P);
  EXPECT_FALSE(v->bootstrapping());
  EXPECT_EQ(v->counters().bootstrap_verifications, 31);
  EXPECT_EQ(v->counters().refits, 1);
  EXPECT_EQ(v->model()->size(), 31u);
}

TEST(VerifierBootstrap, NeedsAtLeastKTrials) {
  VerifierOptions o = HandOptions(RefitPolicy::kEveryN);
  o.bootstrap_min_total = 0;
  o.bootstrap_min_per_class = 1;
  auto v = Verifier::Create(o);
  ASSERT_TRUE(v);
  RunStream(*v, std::vector<Step>(kStreamA.begin(), kStreamA.begin() + 2));
  EXPECT_TRUE(v->bootstrapping());
  RunStream(*v, std::vector<Step>(kStreamA.begin() + 2, kStreamA.begin() + 3));  // 3 = k trials
  EXPECT_FALSE(v->bootstrapping());
}

// Random 2D cosine stream: every invariant after every instance.
TEST(VerifierCounters, InvariantsHoldOnARandomStream) {
  VerifierOptions o;
  o.k = 5;
  o.bootstrap_min_total = 10;
  o.refit_every = 7;
  auto v = Verifier::Create(o);
  ASSERT_TRUE(v);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < 300; ++i) {
    std::vector<double> f = {u(rng), u(rng), u(rng)};
    const Label truth = f[0] + 0.3 * f[1] > 0 ? P : N;
    Outcome out;
    out.trial_id = i;
    out.decision = v->DecideFeatures(f);
    out.truth = truth;
    if (out.decision.verdict == U) {
      out.verified = VerifiedLabel{truth, LabelSource::kSimulator};
      out.features = f;
    }
    ASSERT_TRUE(v->Record(out));
    const Counters& c = v->counters();
    ASSERT_EQ(c.processed, i + 1);
    ASSERT_EQ(c.decided + c.uncertain_verifications + c.bootstrap_verifications, c.processed);
    ASSERT_EQ(c.base_size, c.verifications());
    ASSERT_EQ(static_cast<int64_t>(v->base().size()), c.base_size);
    ASSERT_EQ(c.tp + c.fp + c.tn + c.fn, c.decided);
  }
  EXPECT_GT(v->counters().decided, 100);  // the base grew enough to decide most
  EXPECT_LT(v->counters().uncertain_verifications, 200);
}

// Every way Record() can be wrong: the exact error, and nothing changed.
TEST(VerifierRecord, ErrorsLeaveStateUnchanged) {
  auto v = Verifier::Create(HandOptions(RefitPolicy::kEveryN));
  ASSERT_TRUE(v);
  RunStream(*v, std::vector<Step>(kStreamA.begin(), kStreamA.begin() + 6));
  const Counters before = v->counters();
  const size_t base_before = v->base().size();
  const int64_t window_before = v->window().size;

  auto expect_invalid = [&](const Outcome& o, const std::string& text) {
    auto s = v->Record(o);
    ASSERT_FALSE(s);
    EXPECT_EQ(s.error().code, ErrorCode::kInvalidArgument);
    EXPECT_THAT(s.error().message, HasSubstr(text));
    EXPECT_THAT(s.error().message, HasSubstr("trial 99"));
    EXPECT_EQ(v->counters().processed, before.processed);
    EXPECT_EQ(v->counters().decided, before.decided);
    EXPECT_EQ(v->counters().uncertain_verifications, before.uncertain_verifications);
    EXPECT_EQ(v->counters().refits, before.refits);
    EXPECT_EQ(v->base().size(), base_before);
    EXPECT_EQ(v->window().size, window_before);
  };
  Outcome o;
  o.trial_id = 99;
  o.decision.verdict = U;
  o.features = {1, 2};
  expect_invalid(o, "needs a verified label");
  o.verified = VerifiedLabel{P, LabelSource::kOperator};
  o.features = {1, 2, 3};
  expect_invalid(o, "features have 3 values, the base set 2");
  o.features = {1, std::nan("")};
  expect_invalid(o, "feature 1 is not finite");
  o.features = {};
  expect_invalid(o, "needs features");
  o.features = {1, 2};
  o.decision.verdict = VP;
  expect_invalid(o, "carries no verified label");

  auto fresh = Verifier::Create(HandOptions(RefitPolicy::kEveryN));
  Outcome early;
  early.trial_id = 99;
  early.decision.verdict = VN;
  auto s = fresh->Record(early);
  ASSERT_FALSE(s);
  EXPECT_THAT(s.error().message, HasSubstr("before the model is fitted"));
  EXPECT_EQ(fresh->counters().processed, 0);
}

class ThrowingRule : public DecisionRule {
 public:
  explicit ThrowingRule(bool throw_in_fit) : throw_in_fit_(throw_in_fit) {}
  Decision Decide(std::vector<Neighbor>) const override { throw std::runtime_error("boom"); }
  std::string Name() const override { return "throwing"; }
  std::shared_ptr<const DecisionRule> Fit(const NeighborIndex&, int) const override {
    if (throw_in_fit_) throw std::logic_error("cannot calibrate");
    return nullptr;
  }

 private:
  bool throw_in_fit_;
};

TEST(VerifierDecide, ThrowingRuleYieldsUncertain) {
  auto v =
      Verifier::Create(HandOptions(RefitPolicy::kEveryN), std::make_unique<ThrowingRule>(false));
  ASSERT_TRUE(v);
  RunStream(*v, std::vector<Step>(kStreamA.begin(), kStreamA.begin() + 4));
  ASSERT_FALSE(v->bootstrapping());
  Decision d = v->DecideFeatures(std::vector<double>{10, 0.5});
  EXPECT_EQ(d.verdict, U);
  EXPECT_THAT(d.reason, HasSubstr("boom"));
  EXPECT_THAT(d.reason, StartsWith("error:"));
}

TEST(VerifierDecide, ThrowingFitYieldsUncertain) {
  auto v =
      Verifier::Create(HandOptions(RefitPolicy::kEveryN), std::make_unique<ThrowingRule>(true));
  ASSERT_TRUE(v);
  RunStream(*v, kStreamA);  // every instance verified, no exception escapes Record()
  EXPECT_EQ(v->counters().decided, 0);
  Decision d = v->DecideFeatures(std::vector<double>{10, 0.5});
  EXPECT_EQ(d.verdict, U);
  EXPECT_THAT(d.reason, HasSubstr("cannot calibrate"));
}

TEST(VerifierDecide, BadInputYieldsUncertain) {
  auto v = Verifier::Create(HandOptions(RefitPolicy::kEveryN));
  ASSERT_TRUE(v);
  RunStream(*v, kStreamA);
  EXPECT_EQ(v->DecideFeatures(std::vector<double>{1, 2, 3}).verdict, U);
  Decision nan = v->DecideFeatures(std::vector<double>{10, std::nan("")});
  EXPECT_EQ(nan.verdict, U);
  EXPECT_THAT(nan.reason, StartsWith("error:"));
  Trace no_fz;
  no_fz.id = "t1";
  ASSERT_TRUE(no_fz.SetChannel("fx", std::vector<double>(1000, 1.0)));
  Decision d = v->Decide(no_fz);
  EXPECT_EQ(d.verdict, U);
  EXPECT_THAT(d.reason, HasSubstr("fz"));
}

TEST(VerifierOptionsTest, ValidateNamesTheField) {
  struct Case {
    std::function<void(VerifierOptions&)> mutate;
    std::string field;
  };
  const std::vector<Case> cases = {
      {[](VerifierOptions& o) { o.k = 0; }, "k"},
      {[](VerifierOptions& o) { o.refit_every = 0; }, "refit_every"},
      {[](VerifierOptions& o) { o.window = 0; }, "window"},
      {[](VerifierOptions& o) { o.bootstrap_min_total = -1; }, "bootstrap_min_total"},
      {[](VerifierOptions& o) { o.bootstrap_min_per_class = -2; }, "bootstrap_min_per_class"},
      {[](VerifierOptions& o) { o.cycle_time_s = 0; }, "cycle_time_s"},
      {[](VerifierOptions& o) { o.verification_time_s = 50; }, "verification_time_s"},
      {[](VerifierOptions& o) { o.rule = "nonsense"; }, "rule"},
  };
  for (const Case& c : cases) {
    VerifierOptions o;
    c.mutate(o);
    auto v = Verifier::Create(o);
    ASSERT_FALSE(v) << c.field;
    EXPECT_EQ(v.error().code, ErrorCode::kInvalidArgument);
    EXPECT_THAT(v.error().message, HasSubstr("option " + c.field + ":"));
  }
  EXPECT_TRUE(Verifier::Create(VerifierOptions{}));
}

TEST(LabelSourceTest, RoundTrips) {
  for (LabelSource s : {LabelSource::kHeightCheck, LabelSource::kOperator, LabelSource::kImport,
                        LabelSource::kSimulator}) {
    auto parsed = ParseLabelSource(LabelSourceName(s));
    ASSERT_TRUE(parsed);
    EXPECT_EQ(*parsed, s);
  }
  EXPECT_EQ(LabelSourceName(LabelSource::kHeightCheck), "height_check");
  EXPECT_FALSE(ParseLabelSource("robot"));
  EXPECT_EQ(*ParseRefitPolicy("immediate"), RefitPolicy::kImmediate);
  EXPECT_FALSE(ParseRefitPolicy("sometimes"));
}

// ProcessOne on traces: a step whose height separates the classes.
class StepOracle : public VerificationOracle {
 public:
  Result<VerifiedLabel> Verify(int64_t id, const Trace& trace) override {
    ++calls;
    if (fail) return Unavailable("height check offline");
    (void)id;
    auto fz = trace.Channel(Axis::kFz);
    return VerifiedLabel{(*fz)[999] > 20 ? P : N, LabelSource::kHeightCheck};
  }
  double cost_s() const override { return 5.0; }
  int calls = 0;
  bool fail = false;
};

Trace StepTrace(int i, double level) {
  Trace t;
  t.id = "trial" + std::to_string(i);
  std::vector<double> fz(1000);
  for (int s = 0; s < 1000; ++s) fz[s] = s < 400 + 7 * (i % 5) ? -4.0 : level + 0.1 * (i % 3);
  EXPECT_TRUE(t.SetChannel("fz", fz));
  return t;
}

TEST(ProcessOneTest, VerifiesOnlyWhenUncertainAndFailsCleanly) {
  VerifierOptions o;
  o.bootstrap_min_total = 12;
  auto v = Verifier::Create(o);
  ASSERT_TRUE(v);
  StepOracle oracle;
  oracle.fail = true;  // bootstrapping: every instance is verified, so the failure shows
  auto failed = ProcessOne(*v, oracle, 0, StepTrace(0, 10), N);
  ASSERT_FALSE(failed);
  EXPECT_EQ(failed.error().code, ErrorCode::kUnavailable);
  EXPECT_EQ(v->counters().processed, 0);
  EXPECT_EQ(v->base().size(), 0u);
  oracle.fail = false;
  oracle.calls = 0;
  for (int i = 0; i < 60; ++i) {
    const Label truth = i % 2 ? P : N;
    auto d = ProcessOne(*v, oracle, i, StepTrace(i, truth == P ? 30 : 10), truth);
    ASSERT_TRUE(d) << d.error().ToString();
  }
  const Counters& c = v->counters();
  EXPECT_EQ(c.processed, 60);
  EXPECT_EQ(oracle.calls, c.verifications());
  EXPECT_EQ(c.fp + c.fn, 0);
  EXPECT_GT(c.decided, 15);

  Trace empty;
  empty.id = "empty";
  auto e = ProcessOne(*v, oracle, 1001, empty);
  ASSERT_FALSE(e);
  EXPECT_EQ(e.error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(v->counters().processed, 60);
}

// Decide() from several threads while one thread records and refits (run under TSan to
// check; here it checks decisions stay well-formed and the refits happen).
TEST(VerifierThreads, DecideConcurrentWithRecord) {
  VerifierOptions o = HandOptions(RefitPolicy::kImmediate);
  auto v = Verifier::Create(o);
  ASSERT_TRUE(v);
  std::atomic<bool> stop{false};
  std::atomic<int> bad{0};
  std::vector<std::thread> deciders;
  for (int t = 0; t < 2; ++t) {
    deciders.emplace_back([&] {
      while (!stop.load()) {
        Decision d = v->DecideFeatures(std::vector<double>{0.1, 0.2});
        if (d.verdict != U && d.k != 3) ++bad;
      }
    });
  }
  RunStream(*v, std::vector<Step>(kStreamA.begin(), kStreamA.begin() + 4));  // the bootstrap too
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0, 1);
  for (int i = 0; i < 200; ++i) {
    std::vector<double> f = {u(rng) * 10, u(rng)};
    Outcome out;
    out.trial_id = 100 + i;
    out.decision = Decision{};  // always verify: every Record refits (kImmediate)
    out.verified = VerifiedLabel{f[0] > 5 ? P : N, LabelSource::kSimulator};
    out.features = f;
    ASSERT_TRUE(v->Record(out));
  }
  stop = true;
  for (auto& t : deciders) t.join();
  EXPECT_EQ(bad.load(), 0);
  EXPECT_EQ(v->counters().refits, 201);
}

}  // namespace
}  // namespace forceverify
