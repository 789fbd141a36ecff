// The gate comparison: it runs the library's Verifier, so for the l-Value rule it must
// reproduce the experiments engineer's independent replay engine (RunOnlineExperiment)
// number for number; and it reports what it ran.
#include "forceverify/gate_compare.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "forceverify/sim.h"

namespace forceverify {
namespace {

FeatureSet SimFeatures(int trials, double difficulty) {
  SimOptions sim;
  sim.trials = trials;
  sim.positives = trials * 2 / 5;
  sim.difficulty = difficulty;
  auto ds = SimulateDataset(sim);
  EXPECT_TRUE(ds) << ds.error().ToString();
  auto f = ComputeFeatures(ds->trials, FeatureParams{}, "sim");
  EXPECT_TRUE(f) << f.error().ToString();
  return *f;
}

TEST(GateCompareTest, LValueMatchesTheReplayEngine) {
  const FeatureSet features = SimFeatures(160, 0.6);
  GateCompareOptions options;
  options.runs = 3;
  options.seed = 5;
  options.threads = 2;
  options.candidates = {{"lvalue", "lvalue:100", 100}, {"lvalue", "lvalue:50", 50}};
  auto cmp = RunGateComparison(features, "sim", options);
  ASSERT_TRUE(cmp) << cmp.error().ToString();
  ASSERT_EQ(cmp->rows.size(), 2u);

  OnlineExperimentOptions online;
  online.verifier = options.verifier;
  online.l_values = {100, 50};
  online.runs = 3;
  online.seed = 5;
  online.threads = 2;
  auto exp = RunOnlineExperiment(features, online);
  ASSERT_TRUE(exp) << exp.error().ToString();
  for (size_t i = 0; i < 2; ++i) {
    const GateSummary& g = cmp->rows[i];
    const OnlineSummary& s = exp->summaries[i];
    EXPECT_DOUBLE_EQ(g.verifications, s.verifications) << g.candidate.spec;
    EXPECT_DOUBLE_EQ(g.decided, s.decided) << g.candidate.spec;
    EXPECT_DOUBLE_EQ(g.tp, s.tp) << g.candidate.spec;
    EXPECT_DOUBLE_EQ(g.fp, s.fp) << g.candidate.spec;
    EXPECT_DOUBLE_EQ(g.tn, s.tn) << g.candidate.spec;
    EXPECT_DOUBLE_EQ(g.fn, s.fn) << g.candidate.spec;
    EXPECT_DOUBLE_EQ(g.seconds_saved, s.seconds_saved) << g.candidate.spec;
  }
  // l = 100 abstains more than plain majority voting.
  EXPECT_GT(cmp->rows[0].verifications, cmp->rows[1].verifications);
}

TEST(GateCompareTest, GatesRunAndReport) {
  const FeatureSet features = SimFeatures(120, 0.5);
  GateCompareOptions options;
  options.runs = 2;
  options.threads = 2;
  options.candidates = {{"wilson", "wilson:target=0.35:conf=0.95", 0.35},
                        {"ltt", "ltt:alpha=0.1:delta=0.1", 0.1},
                        {"distance+lvalue100", "distance:q=0.9+lvalue:100", 0.9}};
  auto cmp = RunGateComparison(features, "simulated cell, difficulty 0.5", options);
  ASSERT_TRUE(cmp) << cmp.error().ToString();
  for (const GateSummary& s : cmp->rows) {
    EXPECT_DOUBLE_EQ(s.verifications + s.decided, 120) << s.candidate.spec;
    EXPECT_DOUBLE_EQ(s.tp + s.fp + s.tn + s.fn, s.decided) << s.candidate.spec;
    EXPECT_GE(s.verifications, 20) << s.candidate.spec;  // the bootstrap at least
  }
  const std::string dir = ::testing::TempDir() + "/gate_report";
  std::filesystem::remove_all(dir);
  auto st = WriteGateReport(dir, {*cmp}, /*figures=*/true);
  ASSERT_TRUE(st) << st.error().ToString();
  for (const char* f : {"gates.md", "gates.csv", "gates.json", "gates_verifications_vs_fp.gp",
                        "gates_setting0.dat", "gates_verifications_vs_fp.png"}) {
    EXPECT_TRUE(std::filesystem::exists(std::filesystem::path(dir) / f)) << f;
  }
  std::ifstream png(std::filesystem::path(dir) / "gates_verifications_vs_fp.png", std::ios::binary);
  char magic[4] = {};
  png.read(magic, 4);
  EXPECT_EQ(std::string(magic + 1, 3), "PNG");
}

TEST(GateCompareTest, BadSpecIsNamed) {
  const FeatureSet features = SimFeatures(40, 0.5);
  GateCompareOptions options;
  options.candidates = {{"x", "wilson:target=7", 7}};
  auto cmp = RunGateComparison(features, "sim", options);
  ASSERT_FALSE(cmp);
  EXPECT_EQ(cmp.error().message,
            "decision rule 'wilson:target=7': target must be in (0, 1], got 7");
  options.candidates.clear();
  options.runs = 0;
  EXPECT_EQ(RunGateComparison(features, "sim", options).error().message,
            "gate comparison: runs must be >= 1, got 0");
}

}  // namespace
}  // namespace forceverify
