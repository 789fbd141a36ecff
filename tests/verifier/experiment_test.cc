// The experiments: replay engine == Verifier == scikit-learn reference (committed fixture),
// consistent counts, the paper's findings on the simulated cell, the offline sweep, reports,
// and the real traces in FV_SHARED_DIR/data/fera.
#include "forceverify/experiment.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include <nlohmann/json.hpp>

#include "forceverify/io/dataset.h"
#include "forceverify/sim.h"

namespace forceverify {
namespace {

namespace fs = std::filesystem;

const fs::path kFixtureDir = fs::path(FV_SOURCE_DIR) / "tests/reference/fixtures/experiment";

std::vector<std::string> SplitCsv(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string item;
  while (std::getline(ss, item, ',')) out.push_back(item);
  return out;
}

// features.csv of the fixture: id,label,x0.. (synthetic data made by online_sklearn.py).
FeatureSet LoadFixtureFeatures() {
  FeatureSet f;
  std::ifstream in(kFixtureDir / "features.csv");
  EXPECT_TRUE(in) << kFixtureDir / "features.csv";
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    auto cells = SplitCsv(line);
    f.ids.push_back(cells[0]);
    f.y.push_back(cells[1] == "1" ? Label::kPositive : Label::kNegative);
    std::vector<double> x;
    for (size_t i = 2; i < cells.size(); ++i) x.push_back(std::stod(cells[i]));
    f.x.push_back(std::move(x));
  }
  f.source = "fixture";
  return f;
}

struct FixtureTrial {
  uint32_t index;
  std::string verdict;
  int bootstrap;
  int positive_votes;
};

std::vector<FixtureTrial> LoadFixtureTrials(const std::string& name) {
  std::vector<FixtureTrial> out;
  std::ifstream in(kFixtureDir / (name + ".csv"));
  EXPECT_TRUE(in) << name;
  std::string line;
  std::getline(in, line);  // step,index,id,truth,verdict,verified,bootstrap,positive_votes,k
  while (std::getline(in, line)) {
    auto c = SplitCsv(line);
    out.push_back({static_cast<uint32_t>(std::stoul(c[1])), c[4], std::stoi(c[6]), std::stoi(c[7])});
  }
  return out;
}

nlohmann::json Manifest() {
  std::ifstream in(kFixtureDir / "manifest.json");
  return nlohmann::json::parse(in);
}

VerifierOptions OptionsOf(const nlohmann::json& cfg) {
  VerifierOptions v;
  v.k = cfg["k"];
  const std::string metric = cfg["metric"];
  v.metric = metric == "minkowski" ? Metric{MetricKind::kMinkowski, cfg["p"].get<double>()}
                                   : *Metric::Parse(metric);
  v.rule = "lvalue:" + std::to_string(cfg["l"].get<double>());
  v.refit = cfg["refit"] == "immediate" ? RefitPolicy::kImmediate : RefitPolicy::kEveryN;
  v.refit_every = cfg["refit_every"];
  v.bootstrap_min_total = cfg["bootstrap"];
  return v;
}

// The library's Verifier on the same stream (perfect oracle = dataset label).
std::vector<Decision> RunVerifier(const FeatureSet& f, std::span<const uint32_t> order,
                                  const VerifierOptions& options, Counters* counters) {
  auto v = Verifier::Create(options);
  EXPECT_TRUE(v) << v.error().ToString();
  std::vector<Decision> out;
  for (uint32_t i : order) {
    Outcome o;
    o.trial_id = i;
    o.features = f.x[i];
    o.decision = v->DecideFeatures(f.x[i]);
    o.truth = f.y[i];
    if (o.decision.verdict == Verdict::kUncertain) {
      o.verified = VerifiedLabel{f.y[i], LabelSource::kSimulator};
    }
    out.push_back(o.decision);
    auto st = v->Record(o);
    EXPECT_TRUE(st) << st.error().ToString();
  }
  *counters = v->counters();
  return out;
}

void ExpectCountersEq(const Counters& a, const Counters& b, const std::string& what) {
  EXPECT_EQ(a.processed, b.processed) << what;
  EXPECT_EQ(a.bootstrap_verifications, b.bootstrap_verifications) << what;
  EXPECT_EQ(a.uncertain_verifications, b.uncertain_verifications) << what;
  EXPECT_EQ(a.decided, b.decided) << what;
  EXPECT_EQ(a.tp, b.tp) << what;
  EXPECT_EQ(a.fp, b.fp) << what;
  EXPECT_EQ(a.tn, b.tn) << what;
  EXPECT_EQ(a.fn, b.fn) << what;
  EXPECT_EQ(a.base_size, b.base_size) << what;
  EXPECT_EQ(a.refits, b.refits) << what;
}

// The replay's l-Value arithmetic is the library rule's, for every vote count.
TEST(ExperimentTest, LValueVerdictEqualsLValueRule) {
  for (double l : {0.0, 50.0, 100.0 * 6 / 11, 60.0, 72.7, 100.0 * 8 / 11, 90.0, 99.99, 100.0}) {
    const LValueRule rule(l);
    for (int k = 1; k <= 31; ++k) {
      for (int pos = 0; pos <= k; ++pos) {
        std::vector<Neighbor> nb(static_cast<size_t>(k));
        for (int i = 0; i < k; ++i) nb[static_cast<size_t>(i)].label = i < pos ? Label::kPositive : Label::kNegative;
        ASSERT_EQ(LValueVerdict(pos, k, l), rule.Decide(nb).verdict) << "l=" << l << " k=" << k << " pos=" << pos;
      }
    }
  }
  EXPECT_EQ(LValueVerdict(0, 0, 50), Verdict::kUncertain);
}

TEST(ExperimentTest, ShuffledOrderEqualsThePythonReimplementation) {
  auto m = Manifest();
  const auto expected = m["orders"]["shuffled_seed7"].get<std::vector<uint32_t>>();
  EXPECT_EQ(ShuffledOrder(expected.size(), 7), expected);
  // A permutation, and different per seed.
  auto a = ShuffledOrder(704, 1), b = ShuffledOrder(704, 2);
  EXPECT_NE(a, b);
  std::sort(a.begin(), a.end());
  for (uint32_t i = 0; i < 704; ++i) ASSERT_EQ(a[i], i);
}

// Every fixture stream (made by scikit-learn's KNeighborsClassifier): the replay engine and the
// library's Verifier both make exactly its decisions, trial for trial.
TEST(ExperimentTest, ReplayAndVerifierEqualScikitLearnReferenceTrialForTrial) {
  const FeatureSet f = LoadFixtureFeatures();
  ASSERT_EQ(f.size(), 160u);
  auto m = Manifest();
  std::map<std::string, DistanceTable> tables;
  int streams = 0;
  for (const auto& cfg : m["configs"]) {
    const std::string name = cfg["name"];
    SCOPED_TRACE(name);
    const VerifierOptions opt = OptionsOf(cfg);
    const auto order = m["orders"][cfg["order"].get<std::string>()].get<std::vector<uint32_t>>();
    const std::string mk = opt.metric.ToString();
    if (!tables.contains(mk)) {
      auto t = DistanceTable::Build(f, opt.metric, 2);
      ASSERT_TRUE(t) << t.error().ToString();
      tables.emplace(mk, std::move(*t));
    }
    auto run = ReplayOnline(tables.at(mk), f.y, order, opt);
    ASSERT_TRUE(run) << run.error().ToString();
    Counters vc;
    const auto vdec = RunVerifier(f, order, opt, &vc);
    const auto ref = LoadFixtureTrials(name);
    ASSERT_EQ(ref.size(), run->trials.size());
    for (size_t t = 0; t < ref.size(); ++t) {
      const ReplayTrial& rt = run->trials[t];
      ASSERT_EQ(rt.index, ref[t].index) << "step " << t;
      ASSERT_EQ(VerdictName(rt.verdict), ref[t].verdict) << "step " << t << " trial " << rt.index;
      ASSERT_EQ(rt.positive_votes, ref[t].positive_votes) << "step " << t;
      ASSERT_EQ(rt.bootstrap ? 1 : 0, ref[t].bootstrap) << "step " << t;
      ASSERT_EQ(vdec[t].verdict, rt.verdict) << "Verifier differs at step " << t;
      ASSERT_EQ(vdec[t].positive_votes, rt.positive_votes) << "Verifier differs at step " << t;
    }
    const auto& rc = cfg["counters"];
    EXPECT_EQ(run->counters.tp, rc["tp"].get<int64_t>());
    EXPECT_EQ(run->counters.fp, rc["fp"].get<int64_t>());
    EXPECT_EQ(run->counters.refits, rc["refits"].get<int64_t>());
    ExpectCountersEq(run->counters, vc, name);
    ++streams;
  }
  EXPECT_EQ(streams, 14);
}

SimDataset SmallCell(int trials, int positives, uint64_t seed) {
  SimOptions o;
  o.trials = trials;
  o.positives = positives;
  o.seed = seed;
  auto ds = SimulateDataset(o);
  EXPECT_TRUE(ds) << ds.error().ToString();
  return std::move(*ds);
}

// The replay engine equals the Verifier (and its window series) on simulated streams with
// ties-free real-shaped features, for several l, refit policies and metrics.
TEST(ExperimentTest, ReplayEqualsVerifierOnSimulatedStreams) {
  auto ds = SmallCell(240, 100, 3);
  auto f = ComputeFeatures(ds.trials, FeatureParams{}, "sim");
  ASSERT_TRUE(f) << f.error().ToString();
  struct Case {
    double l;
    RefitPolicy refit;
    int every;
    Metric metric;
    int k;
  };
  const std::vector<Case> cases = {
      {100, RefitPolicy::kEveryN, 20, {}, 11},
      {50, RefitPolicy::kEveryN, 20, {}, 11},
      {90, RefitPolicy::kImmediate, 20, {}, 11},
      {100, RefitPolicy::kEveryN, 3, {MetricKind::kEuclidean, 2}, 5},
      {100, RefitPolicy::kEveryN, 20, {MetricKind::kMinkowski, 3}, 11},
  };
  for (const auto& c : cases) {
    VerifierOptions opt;
    opt.k = c.k;
    opt.metric = c.metric;
    opt.rule = "lvalue:" + std::to_string(c.l);
    opt.refit = c.refit;
    opt.refit_every = c.every;
    auto table = DistanceTable::Build(*f, c.metric);
    ASSERT_TRUE(table);
    for (uint64_t seed : {0ull, 11ull}) {
      SCOPED_TRACE(opt.rule + " " + c.metric.ToString() + " seed " + std::to_string(seed));
      const auto order = ShuffledOrder(f->size(), seed);
      auto run = ReplayOnline(*table, f->y, order, opt);
      ASSERT_TRUE(run);
      auto v = Verifier::Create(opt);
      ASSERT_TRUE(v);
      for (size_t t = 0; t < order.size(); ++t) {
        const uint32_t i = order[t];
        Outcome o;
        o.trial_id = i;
        o.features = f->x[i];
        o.decision = v->DecideFeatures(f->x[i]);
        o.truth = f->y[i];
        if (o.decision.verdict == Verdict::kUncertain) o.verified = VerifiedLabel{f->y[i], LabelSource::kSimulator};
        ASSERT_EQ(o.decision.verdict, run->trials[t].verdict) << "step " << t;
        ASSERT_TRUE(v->Record(o));
        const WindowStats w = v->window();
        const WindowStats& r = run->window[t];
        ASSERT_EQ(w.size, r.size);
        ASSERT_DOUBLE_EQ(w.uncertain_share, r.uncertain_share);
        ASSERT_DOUBLE_EQ(w.mean_cycle_time_s, r.mean_cycle_time_s);
        ASSERT_EQ(std::isnan(w.precision), std::isnan(r.precision));
        if (!std::isnan(w.precision)) ASSERT_DOUBLE_EQ(w.precision, r.precision);
      }
      ExpectCountersEq(run->counters, v->counters(), opt.rule);
    }
  }
}

TEST(ExperimentTest, ReplayRejectsBadInput) {
  const FeatureSet f = LoadFixtureFeatures();
  auto table = DistanceTable::Build(f, Metric{});
  ASSERT_TRUE(table);
  VerifierOptions opt;
  std::vector<uint32_t> order = {0, 1, 2, 1};
  auto r = ReplayOnline(*table, f.y, order, opt);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(r.error().message.find("index 1 repeated"), std::string::npos) << r.error().message;
  order = {0, 500};
  r = ReplayOnline(*table, f.y, order, opt);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("500 out of range"), std::string::npos) << r.error().message;
  opt.metric = Metric{MetricKind::kEuclidean, 2};
  order = {0};
  r = ReplayOnline(*table, f.y, order, opt);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("metric euclidean != distance table metric cosine"),
            std::string::npos)
      << r.error().message;
  OnlineExperimentOptions eo;
  eo.l_values = {120};
  auto e = RunOnlineExperiment(f, eo);
  ASSERT_FALSE(e);
  EXPECT_NE(e.error().message.find("l = 120 is outside [0, 100]"), std::string::npos);
}

// Table I on the default simulated cell: counts add up in every run, and the paper's findings
// hold (l = 100 beats l = 50 on precision; the uncertain share falls as the base grows).
TEST(ExperimentTest, OnlineOnSimulatedCellCountsAddUpAndPaperFindingsHold) {
  auto ds = SmallCell(704, 297, 1);
  auto f = ComputeFeatures(ds.trials, FeatureParams{}, "sim");
  ASSERT_TRUE(f);
  OnlineExperimentOptions eo;
  eo.runs = 30;
  auto e = RunOnlineExperiment(*f, eo);
  ASSERT_TRUE(e) << e.error().ToString();
  ASSERT_EQ(e->summaries.size(), 2u);
  for (const auto& runs : e->runs) {
    ASSERT_EQ(runs.size(), 30u);
    for (const auto& r : runs) {
      const Counters& c = r.counters;
      EXPECT_EQ(c.decided + c.uncertain_verifications + c.bootstrap_verifications, 704);
      EXPECT_EQ(c.base_size, c.verifications());
      EXPECT_EQ(c.tp + c.fp + c.tn + c.fn, c.decided);
      EXPECT_GE(c.bootstrap_verifications, 20);
      EXPECT_TRUE(r.bootstrap_completed);
    }
  }
  const OnlineSummary& l100 = e->summaries[0];
  const OnlineSummary& l50 = e->summaries[1];
  EXPECT_EQ(l100.l_percent, 100);
  EXPECT_GT(l100.precision, l50.precision);
  EXPECT_LT(l100.fp, l50.fp);
  EXPECT_GT(l100.verifications, l50.verifications);
  EXPECT_DOUBLE_EQ(l100.samples, 704);
  // l = 50 with odd k never abstains: only the bootstrap is verified.
  EXPECT_DOUBLE_EQ(l50.uncertain_verifications, 0);
  EXPECT_DOUBLE_EQ(l50.verifications, l50.bootstrap_verifications);
  // The uncertain share of the window falls as the base grows (mean over runs).
  const auto& u = l100.window_uncertain;
  ASSERT_EQ(u.size(), 704u);
  EXPECT_GT(u[199], u[703] + 0.05) << "window uncertain share at 200: " << u[199] << ", at 704: " << u[703];
  EXPECT_DOUBLE_EQ(l100.seconds_saved, l100.decided * 5.0);
  // Deterministic: the same options give the same numbers.
  auto again = RunOnlineExperiment(*f, eo);
  ASSERT_TRUE(again);
  EXPECT_EQ(again->summaries[0].tp, l100.tp);
  EXPECT_EQ(again->runs[0][7].order, e->runs[0][7].order);
}

TEST(ExperimentTest, GridRunsThePaperConfigurations) {
  auto ds = SmallCell(300, 127, 2);
  auto f = ComputeFeatures(ds.trials, FeatureParams{}, "sim");
  ASSERT_TRUE(f);
  GridExperimentOptions go;
  go.runs = 4;
  auto g = RunGridExperiment(*f, go);
  ASSERT_TRUE(g) << g.error().ToString();
  ASSERT_EQ(g->rows.size(), 8u);
  EXPECT_EQ(g->rows[0].k, 5);
  EXPECT_EQ(g->rows[7].metric.ToString(), "minkowski:3");
  for (const auto& s : g->rows) {
    EXPECT_DOUBLE_EQ(s.decided + s.verifications, 300) << s.metric.ToString() << " k=" << s.k;
    // Bootstrap needs ceil(k/2) per class: at least 2*ceil(k/2) verifications.
    EXPECT_GE(s.bootstrap_verifications, 2 * ((s.k + 1) / 2));
  }
  // Larger k with l = 100 abstains more (cosine rows are k = 5, 11, 15, 21, 25).
  EXPECT_LT(g->rows[0].verifications, g->rows[4].verifications);
  EXPECT_NE(GridTableMarkdown(*g).find("| 21 | cosine |"), std::string::npos);
}

TEST(ExperimentTest, OfflineSweepCellsAddUpAndFollowThePaper) {
  auto ds = SmallCell(704, 297, 1);
  auto f = ComputeFeatures(ds.trials, FeatureParams{}, "sim");
  ASSERT_TRUE(f);
  OfflineExperimentOptions oo;
  oo.seeds = 4;
  auto e = RunOfflineExperiment(*f, oo);
  ASSERT_TRUE(e) << e.error().ToString();
  EXPECT_EQ(e->test_size, 100);
  EXPECT_EQ(e->validation_size, 121);
  EXPECT_EQ(e->train_size, 483);
  const size_t nl = e->options.l_values.size();
  ASSERT_EQ(nl, 6u);  // 6/11 .. 11/11
  EXPECT_NEAR(e->options.l_values.front(), 100.0 * 6 / 11, 1e-12);
  ASSERT_EQ(e->cells.size(), e->options.train_fractions.size() * nl);
  for (const auto& c : e->cells) {
    EXPECT_NEAR(c.tp[0] + c.fp[0] + c.tn[0] + c.fn[0] + c.uncertain[0], 121, 1e-9);
    EXPECT_NEAR(c.tp[1] + c.fp[1] + c.tn[1] + c.fn[1] + c.uncertain[1], 100, 1e-9);
  }
  // Majority voting (l = 6/11) never abstains; l = 100% abstains less with more training data
  // and is more precise than majority voting.
  const OfflineCell& first_low = e->cells[0];
  const OfflineCell& first_high = e->cells[nl - 1];
  const OfflineCell& last_high = e->cells.back();
  const OfflineCell& last_low = e->cells[e->cells.size() - nl];
  EXPECT_DOUBLE_EQ(first_low.uncertain_share[0], 0.0);
  EXPECT_GT(first_high.uncertain_share[1], last_high.uncertain_share[1]);
  EXPECT_GE(last_high.precision[0], last_low.precision[0]);
  EXPECT_NE(OfflineTablesMarkdown(*e).find("Test set, uncertain share"), std::string::npos);
}

Result<io::Dataset> LoadFera() {
  return io::LoadDataset(fs::path(FV_SHARED_DIR) / "data/fera");
}

// The real traces (30 trials): every experiment runs and says clearly what small data
// cannot give.
TEST(ExperimentTest, AllExperimentsRunOnTheRealFeraTraces) {
  auto ds = LoadFera();
  ASSERT_TRUE(ds) << ds.error().ToString();
  auto f = ComputeFeatures(ds->trials, FeatureParams{}, "fera");
  ASSERT_TRUE(f) << f.error().ToString();
  ASSERT_EQ(f->size(), 30u);
  OnlineExperimentOptions eo;
  eo.runs = 10;
  auto on = RunOnlineExperiment(*f, eo);
  ASSERT_TRUE(on) << on.error().ToString();
  for (const auto& runs : on->runs) {
    for (const auto& r : runs) {
      EXPECT_EQ(r.counters.decided + r.counters.verifications(), 30);
    }
  }
  GridExperimentOptions go;
  go.runs = 5;
  auto g = RunGridExperiment(*f, go);
  ASSERT_TRUE(g) << g.error().ToString();
  // k = 25 needs 13 of each class, more than 30 trials with fewer than 13 positives or
  // negatives can give, or at least more than ever fits before the end: reported, not hidden.
  const size_t pos = f->positives();
  if (pos < 13 || f->size() - pos < 13) {
    EXPECT_EQ(g->rows[4].bootstrap_incomplete_runs, 5);
    ASSERT_FALSE(g->notes.empty());
    EXPECT_NE(g->notes.front().find("bootstrap never completed"), std::string::npos);
  }
  OfflineExperimentOptions oo;
  auto off = RunOfflineExperiment(*f, oo);
  ASSERT_TRUE(off) << off.error().ToString();
  EXPECT_EQ(off->test_size, 4);  // round(30 * 100 / 704)
  ASSERT_FALSE(off->notes.empty());
  EXPECT_NE(off->notes.front().find("test set reduced from 100 to 4"), std::string::npos);
  bool small_noted = false;
  for (const auto& n : off->notes) small_noted |= n.find("fewer than k = 11") != std::string::npos;
  EXPECT_TRUE(small_noted);
}

TEST(ExperimentTest, ReportWritesTablesJsonCsvAndFigures) {
  auto ds = SmallCell(120, 50, 4);
  auto f = ComputeFeatures(ds.trials, FeatureParams{}, "sim");
  ASSERT_TRUE(f);
  OnlineExperimentOptions eo;
  eo.runs = 3;
  auto e = RunOnlineExperiment(*f, eo);
  ASSERT_TRUE(e);
  const fs::path dir = fs::temp_directory_path() / ("fv_experiment_report_" + std::to_string(getpid()));
  fs::remove_all(dir);
  ReportOptions ro;
  ro.trials = ds.trials;
  auto st = WriteOnlineReport(dir.string(), *f, *e, ro);
  ASSERT_TRUE(st) << st.error().ToString();
  for (const char* name : {"online.md", "online.json", "online_summary.csv", "online_runs.csv",
                           "online_trials.csv", "online_window.csv", "window_precision_uncertain.png",
                           "window_cycle_time.png", "dataset_profiles.png", "savgol_denoising.png"}) {
    ASSERT_TRUE(fs::exists(dir / name)) << name;
    EXPECT_GT(fs::file_size(dir / name), 100u) << name;
  }
  std::ifstream png(dir / "window_cycle_time.png", std::ios::binary);
  char magic[4] = {};
  png.read(magic, 4);
  EXPECT_EQ(std::string(magic + 1, 3), "PNG");
  std::ifstream js(dir / "online.json");
  auto j = nlohmann::json::parse(js);
  EXPECT_EQ(j["runs"].size(), 6u);
  EXPECT_EQ(j["runs"][0]["order"].size(), 120u);
  EXPECT_EQ(j["runs"][1]["seed"], 2);
  EXPECT_EQ(j["parameters"]["verifier"]["refit_every"], 20);
  EXPECT_EQ(j["summaries"][0]["samples"], 120.0);
  // A gnuplot that cannot run is reported as Unavailable after the tables are written.
  ro.gnuplot = "/nonexistent/gnuplot";
  st = WriteOnlineReport((dir / "b").string(), *f, *e, ro);
  ASSERT_FALSE(st);
  EXPECT_EQ(st.error().code, ErrorCode::kUnavailable);
  EXPECT_TRUE(fs::exists(dir / "b" / "online.md"));
  fs::remove_all(dir);
}

int RunCli(const std::string& args, std::string* out) {
  const fs::path tmp = fs::temp_directory_path() / ("fv_exp_cli_" + std::to_string(getpid()) + ".txt");
  const std::string cmd = std::string(FV_BINARY) + " " + args + " >" + tmp.string() + " 2>&1";
  const int rc = std::system(cmd.c_str());
  std::ifstream in(tmp);
  std::stringstream ss;
  ss << in.rdbuf();
  *out = ss.str();
  fs::remove(tmp);
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

TEST(ExperimentTest, CliPrintsTableOneAndNamesBadArguments) {
  std::string out;
  EXPECT_EQ(RunCli("experiment online --sim-trials 100 --sim-positives 40 --runs 2", &out), 0) << out;
  EXPECT_NE(out.find("| Count height verification |"), std::string::npos) << out;
  EXPECT_NE(out.find("l-Value = 100% | l-Value = 50% |"), std::string::npos) << out;
  EXPECT_EQ(RunCli("experiment online --order sideways", &out), 2);
  EXPECT_NE(out.find("--order: expected 'shuffled' or 'given', got 'sideways'"), std::string::npos) << out;
  EXPECT_EQ(RunCli("experiment online --l 100,abc", &out), 2);
  EXPECT_NE(out.find("--l: not a number: 'abc'"), std::string::npos) << out;
  EXPECT_EQ(RunCli(std::string("experiment grid --runs 2 --data ") + FV_SHARED_DIR + "/data/fera", &out), 0) << out;
  EXPECT_NE(out.find("| 25 | cosine |"), std::string::npos) << out;
}

}  // namespace
}  // namespace forceverify
