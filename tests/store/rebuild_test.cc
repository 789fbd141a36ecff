// Restart: a verifier rebuilt from the store makes exactly the decisions an uninterrupted
// run makes (simulated stream, interrupted at several points).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "forceverify/sim.h"
#include "forceverify/store.h"
#include "forceverify/store_replay.h"
#include "forceverify/verifier.h"
#include "store/store_test_util.h"

namespace forceverify {
namespace {

using ::testing::HasSubstr;
using testing::TempDir;

struct Stream {
  std::vector<Trial> trials;
};

const Stream& SimStream() {
  static const Stream* stream = [] {
    SimOptions o;
    o.trials = 260;
    o.positives = 110;
    o.seed = 11;
    o.duration_s = 1.6;
    auto ds = SimulateDataset(o);
    EXPECT_TRUE(ds) << ds.error().ToString();
    return new Stream{std::move(ds->trials)};
  }();
  return *stream;
}

VerifierOptions Options() {
  VerifierOptions v;  // the paper's: k = 11, cosine, l = 100 %, refit every 20
  v.bootstrap_min_total = 20;
  return v;
}

// The uninterrupted run: ProcessOne over the stream with the simulator's oracle.
std::vector<Decision> Uninterrupted(const std::vector<Trial>& trials, const VerifierOptions& o,
                                    Counters* counters) {
  auto verifier = Verifier::Create(o);
  EXPECT_TRUE(verifier);
  auto oracle = SimulatedOracle::Create(trials, {});
  EXPECT_TRUE(oracle);
  std::vector<Decision> out;
  for (size_t i = 0; i < trials.size(); ++i) {
    auto d = ProcessOne(*verifier, *oracle, static_cast<int64_t>(i), trials[i].trace,
                        trials[i].label);
    EXPECT_TRUE(d) << d.error().ToString();
    out.push_back(*d);
  }
  *counters = verifier->counters();
  return out;
}

void ExpectSameDecision(const Decision& a, const Decision& b, size_t i) {
  EXPECT_EQ(a.verdict, b.verdict) << "instance " << i;
  EXPECT_EQ(a.positive_votes, b.positive_votes) << "instance " << i;
  EXPECT_EQ(a.k, b.k) << "instance " << i;
  EXPECT_EQ(a.reason, b.reason) << "instance " << i;
}

void ExpectSameCounters(const Counters& a, const Counters& b) {
  EXPECT_EQ(a.processed, b.processed);
  EXPECT_EQ(a.bootstrap_verifications, b.bootstrap_verifications);
  EXPECT_EQ(a.uncertain_verifications, b.uncertain_verifications);
  EXPECT_EQ(a.decided, b.decided);
  EXPECT_EQ(a.tp, b.tp);
  EXPECT_EQ(a.fp, b.fp);
  EXPECT_EQ(a.tn, b.tn);
  EXPECT_EQ(a.fn, b.fn);
  EXPECT_EQ(a.base_size, b.base_size);
  EXPECT_EQ(a.refits, b.refits);
}

TEST(StoreRebuildTest, InterruptedReplayMakesTheUninterruptedDecisions) {
  const auto& trials = SimStream().trials;
  const VerifierOptions options = Options();
  Counters expected_counters;
  const auto expected = Uninterrupted(trials, options, &expected_counters);
  // The test means something only if the stream has both outcomes after the bootstrap.
  ASSERT_GT(expected_counters.decided, 20);
  ASSERT_GT(expected_counters.uncertain_verifications, 5);

  // Interruptions: inside the bootstrap, right at a refit boundary, mid refit period, halfway.
  for (int64_t cut : {7, 40, 93, 130}) {
    SCOPED_TRACE("interrupted after " + std::to_string(cut));
    TempDir dir;
    std::vector<Decision> got;
    StoredOnlineOptions so;
    so.task = "sim";
    so.verifier = options;
    {
      auto store = TrialStore::Open(dir / "cell.db");
      ASSERT_TRUE(store);
      auto oracle = SimulatedOracle::Create(trials, {});
      so.max_new = cut;
      auto first = RunOnlineWithStore(*store, trials, *oracle, so);
      ASSERT_TRUE(first) << first.error().ToString();
      EXPECT_EQ(first->resumed_at, 0);
      EXPECT_EQ(first->processed_now, cut);
      got = first->decisions;
    }  // the process "stops": the store is closed, the verifier is gone
    auto store = TrialStore::Open(dir / "cell.db");
    ASSERT_TRUE(store);
    auto oracle = SimulatedOracle::Create(trials, {});
    so.max_new = -1;
    auto second = RunOnlineWithStore(*store, trials, *oracle, so);
    ASSERT_TRUE(second) << second.error().ToString();
    EXPECT_EQ(second->resumed_at, cut);
    EXPECT_EQ(second->rebuild.replayed, cut);
    EXPECT_EQ(second->rebuild.next_seq, cut);
    // The resumed run only verified what it had to: no repeated verification of stored ones.
    EXPECT_EQ(oracle->calls(), expected_counters.verifications() -
                                   std::count_if(got.begin(), got.end(), [](const Decision& d) {
                                     return d.verdict == Verdict::kUncertain;
                                   }));
    got.insert(got.end(), second->decisions.begin(), second->decisions.end());
    ASSERT_EQ(got.size(), expected.size());
    for (size_t i = 0; i < got.size(); ++i) ExpectSameDecision(got[i], expected[i], i);
    ExpectSameCounters(second->counters, expected_counters);
    // The store now holds the full stream with the decisions made.
    auto list = store->ListTrials(second->task_id);
    ASSERT_TRUE(list);
    ASSERT_EQ(list->size(), trials.size());
    for (size_t i = 0; i < list->size(); ++i) {
      ASSERT_TRUE((*list)[i].decision);
      EXPECT_EQ((*list)[i].decision->verdict, expected[i].verdict) << i;
      EXPECT_EQ((*list)[i].label.has_value(), expected[i].verdict == Verdict::kUncertain) << i;
    }
  }
}

TEST(StoreRebuildTest, RebuiltVerifierEqualsTheLiveOne) {
  const auto& trials = SimStream().trials;
  const VerifierOptions options = Options();
  TempDir dir;
  auto store = TrialStore::Open(dir / "cell.db");
  ASSERT_TRUE(store);
  auto oracle = SimulatedOracle::Create(trials, {});
  StoredOnlineOptions so;
  so.verifier = options;
  so.max_new = 150;
  auto run = RunOnlineWithStore(*store, trials, *oracle, so);
  ASSERT_TRUE(run) << run.error().ToString();

  // The live verifier after 150 instances.
  auto live = Verifier::Create(options);
  auto oracle2 = SimulatedOracle::Create(trials, {});
  for (size_t i = 0; i < 150; ++i) {
    ASSERT_TRUE(ProcessOne(*live, *oracle2, i, trials[i].trace, trials[i].label));
  }
  TrialStore::RebuildInfo info;
  auto rebuilt = store->RebuildVerifier(run->task_id, options, &info);
  ASSERT_TRUE(rebuilt) << rebuilt.error().ToString();
  EXPECT_EQ(info.replayed, 150);
  EXPECT_EQ(rebuilt->bootstrapping(), live->bootstrapping());
  ASSERT_EQ(rebuilt->base().size(), live->base().size());
  for (size_t i = 0; i < live->base().size(); ++i) {
    EXPECT_EQ(rebuilt->base().label(i), live->base().label(i));
    const auto a = rebuilt->base().row(i);
    const auto b = live->base().row(i);
    ASSERT_TRUE(std::equal(a.begin(), a.end(), b.begin(), b.end())) << "base row " << i;
  }
  ASSERT_NE(rebuilt->model(), nullptr);
  EXPECT_EQ(rebuilt->model()->size(), live->model()->size());
  // Every later trial gets the same decision from both.
  for (size_t i = 150; i < trials.size(); ++i) {
    ExpectSameDecision(rebuilt->Decide(trials[i].trace), live->Decide(trials[i].trace), i);
  }
  const WindowStats a = rebuilt->window(), b = live->window();
  EXPECT_EQ(a.size, b.size);
  EXPECT_DOUBLE_EQ(a.uncertain_share, b.uncertain_share);
}

TEST(StoreRebuildTest, ImportedLabelsSeedTheBaseAndPendingTrialsAreSkipped) {
  const auto& trials = SimStream().trials;
  TempDir dir;
  auto store = TrialStore::Open(dir / "cell.db");
  const VerifierOptions options = Options();
  auto task = store->EnsureTask("peg", options.features);
  ASSERT_TRUE(task);
  std::vector<Trial> seed(trials.begin(), trials.begin() + 30);
  seed[29].label.reset();  // one unlabelled import
  ASSERT_TRUE(store->InsertTrials(*task, seed, LabelSource::kImport));
  TrialRecord pending;
  pending.decision = StoredDecision{Verdict::kUncertain, 8, 11, 29, "votes 8/11 < l=100%"};
  ASSERT_TRUE(store->InsertTrial(*task, trials[30].trace, pending));
  TrialStore::RebuildInfo info;
  auto v = store->RebuildVerifier(*task, options, &info);
  ASSERT_TRUE(v) << v.error().ToString();
  EXPECT_EQ(info.replayed, 29);
  EXPECT_EQ(info.skipped_unlabelled, 1);
  EXPECT_EQ(info.skipped_pending, 1);
  EXPECT_EQ(info.next_seq, 31);
  EXPECT_EQ(v->base().size(), 29u);
  EXPECT_EQ(v->counters().processed, 29);
}

TEST(StoreRebuildTest, ResumingAnotherStreamIsAConflict) {
  const auto& trials = SimStream().trials;
  TempDir dir;
  auto store = TrialStore::Open(dir / "cell.db");
  auto oracle = SimulatedOracle::Create(trials, {});
  StoredOnlineOptions so;
  so.verifier = Options();
  so.max_new = 5;
  ASSERT_TRUE(RunOnlineWithStore(*store, trials, *oracle, so));
  std::vector<Trial> other(trials.begin() + 1, trials.end());
  auto r = RunOnlineWithStore(*store, other, *oracle, so);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kConflict);
  EXPECT_THAT(r.error().message, HasSubstr("position 0 holds trial 'sim_"));
}

}  // namespace
}  // namespace forceverify
