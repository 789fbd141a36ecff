// forceverify experiment online|offline|grid: the paper's experiments (Table I, the heatmaps,
// Table II) on a dataset the loaders read, or on the simulated cell by default.
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <ctime>
#include <cstdio>
#include <memory>
#include <sstream>

#include <fmt/format.h>

#include "cli_util.h"
#include "commands.h"
#include "forceverify/experiment.h"
#include "forceverify/io/dataset.h"
#include "forceverify/sim.h"
#include "store_cli.h"  // --store (store engineer, issue 4)

namespace forceverify::cli {
namespace {

struct CommonOptions {
  std::string data;  // empty: simulated cell
  DataOptions data_options;
  int sim_trials = 704;
  int sim_positives = 297;
  uint64_t sim_seed = 1;
  double sim_difficulty = -1;  // < 0: the simulator's default
  int k = 11;
  std::string metric = "cosine";
  uint64_t seed = 1;
  std::string report;
  bool no_figures = false;
  int threads = 0;
  bool quiet = false;
};

struct Loaded {
  std::vector<Trial> trials;
  FeatureSet features;
};

Result<Loaded> LoadData(const CommonOptions& o) {
  Loaded out;
  std::string source;
  if (o.data.empty()) {
    SimOptions sim;
    sim.trials = o.sim_trials;
    sim.positives = o.sim_positives;
    sim.seed = o.sim_seed;
    if (o.sim_difficulty >= 0) sim.difficulty = o.sim_difficulty;
    auto ds = SimulateDataset(sim);
    if (!ds) return std::unexpected(ds.error());
    out.trials = std::move(ds->trials);
    source = fmt::format("simulated cell (trials {}, positives {}, seed {}, difficulty {})",
                         sim.trials, sim.positives, sim.seed, sim.difficulty);
  } else {
    auto load = MakeLoadOptions(o.data_options, /*allow_unlabelled=*/false);
    if (!load) return std::unexpected(load.error());
    auto ds = io::LoadDataset(o.data, *load);
    if (!ds) return std::unexpected(ds.error());
    out.trials = std::move(ds->trials);
    source = fmt::format("{} ({})", o.data, io::DatasetFormatName(ds->format));
  }
  auto params = MakeFeatureParams(o.data_options);
  if (!params) return std::unexpected(params.error());
  auto f = ComputeFeatures(out.trials, *params, source);
  if (!f) return std::unexpected(f.error());
  out.features = std::move(*f);
  return out;
}

// A progress line on stderr, shown only when stderr is a terminal and the work has taken
// more than a second.
class Progress {
 public:
  explicit Progress(std::string what)
      : what_(std::move(what)), tty_(isatty(2) != 0), start_(std::chrono::steady_clock::now()) {}
  ~Progress() {
    if (shown_) std::fprintf(stderr, "\r%s: done%30s\n", what_.c_str(), "");
  }
  ProgressFn fn() {
    return [this](size_t done, size_t total) {
      if (!tty_) return;
      const double s =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
      if (s < 1.0) return;
      shown_ = true;
      std::fprintf(stderr, "\r%s: %zu/%zu (%.0f%%, %.1f s)", what_.c_str(), done, total,
                   100.0 * done / std::max<size_t>(total, 1), s);
      std::fflush(stderr);
    };
  }

 private:
  std::string what_;
  bool tty_;
  bool shown_ = false;
  std::chrono::steady_clock::time_point start_;
};

void AddCommon(CLI::App* cmd, CommonOptions* o) {
  cmd->add_option("--data", o->data,
                  "Dataset to read (folder of per-trial CSVs, ur_rtde folder, wide CSV, NPY); "
                  "default: the simulated cell");
  AddDataOptions(cmd, &o->data_options);
  cmd->add_option("--sim-trials", o->sim_trials, "Simulated cell: trials (without --data)")
      ->capture_default_str();
  cmd->add_option("--sim-positives", o->sim_positives, "Simulated cell: positive trials")
      ->capture_default_str();
  cmd->add_option("--sim-seed", o->sim_seed, "Simulated cell: seed")->capture_default_str();
  cmd->add_option("--sim-difficulty", o->sim_difficulty,
                  "Simulated cell: difficulty in [0, 1] (default: the simulator's)");
  cmd->add_option("--k", o->k, "Neighbours")->capture_default_str();
  cmd->add_option("--metric", o->metric, "cosine, euclidean, manhattan, minkowski:P")
      ->capture_default_str();
  cmd->add_option("--seed", o->seed, "Base seed: run r shuffles with seed + r")
      ->capture_default_str();
  cmd->add_option("--report", o->report, "Write tables, JSON, CSV and figures into this folder");
  cmd->add_flag("--no-figures", o->no_figures, "Write the .gp scripts but do not run gnuplot");
  cmd->add_option("--threads", o->threads, "Worker threads (0: all cores)")->capture_default_str();
  cmd->add_flag("--quiet", o->quiet, "Do not print the tables");
}

Result<std::vector<double>> ParseDoubles(const std::string& text, const char* option) {
  std::vector<double> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    try {
      size_t used = 0;
      const double v = std::stod(item, &used);
      if (used != item.size() || !std::isfinite(v)) throw std::invalid_argument(item);
      out.push_back(v);
    } catch (const std::exception&) {
      return InvalidArgument(fmt::format("{}: not a number: '{}' (in '{}')", option, item, text));
    }
  }
  if (out.empty()) return InvalidArgument(fmt::format("{}: empty list", option));
  return out;
}

struct OnlineCli {
  CommonOptions common;
  std::string l = "100,50";
  int runs = 30;
  std::string order = "shuffled";
  std::string refit = "every_n";
  int refit_every = 20;
  int bootstrap = 20;
  int bootstrap_per_class = -1;
  int window = 100;
  double cycle_time = 45.0;
  double verification_time = 5.0;
  OnlineStoreOptions store;  // --store FILE: persisted, resumable run (store_cli.h)
};

void AddVerifierOptions(CLI::App* cmd, OnlineCli* o, bool with_l) {
  if (with_l) {
    cmd->add_option("--l", o->l, "l-Values in percent, comma separated")->capture_default_str();
  }
  cmd->add_option("--runs", o->runs, "Seeded shuffled runs per configuration")
      ->capture_default_str();
  cmd->add_option("--refit", o->refit, "Refit policy: every_n (the paper's) or immediate")
      ->capture_default_str();
  cmd->add_option("--refit-every", o->refit_every, "Processed instances between refits")
      ->capture_default_str();
  cmd->add_option("--bootstrap", o->bootstrap, "Bootstrap: minimum base size")
      ->capture_default_str();
  cmd->add_option("--bootstrap-per-class", o->bootstrap_per_class,
                  "Bootstrap: minimum trials per class (-1: ceil(k/2))")
      ->capture_default_str();
  cmd->add_option("--metrics-window", o->window, "Sliding window of the metrics, instances")
      ->capture_default_str();
  cmd->add_option("--cycle-time", o->cycle_time, "Seconds per insertion cycle")
      ->capture_default_str();
  cmd->add_option("--verification-time", o->verification_time,
                  "Seconds of a cycle the height verification takes")
      ->capture_default_str();
}

Result<VerifierOptions> MakeVerifierOptions(const OnlineCli& o, const FeatureParams& params) {
  VerifierOptions v;
  v.features = params;
  v.k = o.common.k;
  auto metric = Metric::Parse(o.common.metric);
  if (!metric) return InvalidArgument("--metric: " + metric.error().message);
  v.metric = *metric;
  auto refit = ParseRefitPolicy(o.refit);
  if (!refit) return InvalidArgument("--refit: " + refit.error().message);
  v.refit = *refit;
  v.refit_every = o.refit_every;
  v.bootstrap_min_total = o.bootstrap;
  v.bootstrap_min_per_class = o.bootstrap_per_class;
  v.window = o.window;
  v.cycle_time_s = o.cycle_time;
  v.verification_time_s = o.verification_time;
  if (auto st = v.Validate(); !st) return std::unexpected(st.error());
  return v;
}

ReportOptions MakeReportOptions(const CommonOptions& c, const Loaded& data) {
  ReportOptions r;
  r.figures = !c.no_figures;
  r.trials = data.trials;
  return r;
}

void PrintDatasetLine(const FeatureSet& f) {
  std::printf("Dataset: %s: %zu trials (%zu positive, %zu negative), %zu features (%s)\n\n",
              f.source.c_str(), f.size(), f.positives(), f.size() - f.positives(), f.dim(),
              f.params.ToString().c_str());
}

Status RunOnline(const OnlineCli& o) {
  if (o.order != "shuffled" && o.order != "given") {
    return InvalidArgument("--order: expected 'shuffled' or 'given', got '" + o.order + "'");
  }
  auto data = LoadData(o.common);
  if (!data) return std::unexpected(data.error());
  auto v = MakeVerifierOptions(o, data->features.params);
  if (!v) return std::unexpected(v.error());
  auto l = ParseDoubles(o.l, "--l");
  if (!l) return std::unexpected(l.error());
  if (!o.store.path.empty()) {  // --store: one persisted run, resumed if stored (store_cli.h)
    return RunOnlineStored(o.store, data->trials, *v, *l, o.order == "given", o.common.seed,
                           o.common.quiet);
  }
  OnlineExperimentOptions eo;
  eo.verifier = *v;
  eo.l_values = *l;
  eo.runs = o.runs;
  eo.seed = o.common.seed;
  eo.given_order = o.order == "given";
  eo.threads = o.common.threads;
  Progress progress("experiment online");
  auto exp = RunOnlineExperiment(data->features, eo, progress.fn());
  if (!exp) return std::unexpected(exp.error());
  if (!o.common.quiet) {
    PrintDatasetLine(data->features);
    std::printf("%s", OnlineTableMarkdown(*exp).c_str());
  }
  if (!o.common.report.empty()) {
    auto st = WriteOnlineReport(o.common.report, data->features, *exp,
                                MakeReportOptions(o.common, *data));
    if (!st) return st;
    if (!o.common.quiet) std::printf("\nReport written to %s/\n", o.common.report.c_str());
  }
  return {};
}

struct OfflineCli {
  CommonOptions common;
  int seeds = 10;
  int test_size = 100;
  double validation_share = 0.2;
  std::string fractions;
  std::string l;
};

Status RunOffline(const OfflineCli& o) {
  auto data = LoadData(o.common);
  if (!data) return std::unexpected(data.error());
  OfflineExperimentOptions eo;
  eo.k = o.common.k;
  auto metric = Metric::Parse(o.common.metric);
  if (!metric) return InvalidArgument("--metric: " + metric.error().message);
  eo.metric = *metric;
  eo.seeds = o.seeds;
  eo.seed = o.common.seed;
  eo.test_size = o.test_size;
  eo.validation_share = o.validation_share;
  eo.threads = o.common.threads;
  if (!o.fractions.empty()) {
    auto f = ParseDoubles(o.fractions, "--fractions");
    if (!f) return std::unexpected(f.error());
    eo.train_fractions = *f;
  }
  if (!o.l.empty()) {
    auto l = ParseDoubles(o.l, "--l");
    if (!l) return std::unexpected(l.error());
    eo.l_values = *l;
  }
  Progress progress("experiment offline");
  auto exp = RunOfflineExperiment(data->features, eo, progress.fn());
  if (!exp) return std::unexpected(exp.error());
  if (!o.common.quiet) {
    PrintDatasetLine(data->features);
    std::printf("%s", OfflineTablesMarkdown(*exp).c_str());
  }
  if (!o.common.report.empty()) {
    auto st = WriteOfflineReport(o.common.report, data->features, *exp,
                                 MakeReportOptions(o.common, *data));
    if (!st) return st;
    if (!o.common.quiet) std::printf("\nReport written to %s/\n", o.common.report.c_str());
  }
  return {};
}

struct GridCli {
  OnlineCli online;
  double l = 100;
  double minkowski_p = 3.0;
  std::string configs;  // "cosine:5,cosine:11,..." as metric@k; empty = the paper's
};

Result<std::vector<GridConfig>> ParseConfigs(const std::string& text) {
  std::vector<GridConfig> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    const auto at = item.rfind('@');
    if (at == std::string::npos) {
      return InvalidArgument("--configs: expected METRIC@K, got '" + item + "'");
    }
    auto m = Metric::Parse(item.substr(0, at));
    if (!m) return InvalidArgument("--configs: " + m.error().message);
    int k = 0;
    try {
      size_t used = 0;
      k = std::stoi(item.substr(at + 1), &used);
      if (used != item.size() - at - 1) throw std::invalid_argument(item);
    } catch (const std::exception&) {
      return InvalidArgument("--configs: k is not an integer in '" + item + "'");
    }
    out.push_back({k, *m});
  }
  return out;
}

Status RunGrid(const GridCli& o) {
  auto data = LoadData(o.online.common);
  if (!data) return std::unexpected(data.error());
  auto v = MakeVerifierOptions(o.online, data->features.params);
  if (!v) return std::unexpected(v.error());
  GridExperimentOptions eo;
  eo.verifier = *v;
  eo.l_percent = o.l;
  eo.runs = o.online.runs;
  eo.seed = o.online.common.seed;
  eo.threads = o.online.common.threads;
  if (!(o.minkowski_p >= 1)) {
    return InvalidArgument(fmt::format("--minkowski-p: must be >= 1, got {}", o.minkowski_p));
  }
  if (o.configs.empty()) {
    eo.configs = GridExperimentOptions::PaperConfigs(o.minkowski_p);
  } else {
    auto c = ParseConfigs(o.configs);
    if (!c) return std::unexpected(c.error());
    eo.configs = *c;
  }
  Progress progress("experiment grid");
  auto exp = RunGridExperiment(data->features, eo, progress.fn());
  if (!exp) return std::unexpected(exp.error());
  if (!o.online.common.quiet) {
    PrintDatasetLine(data->features);
    std::printf("%s", GridTableMarkdown(*exp).c_str());
  }
  if (!o.online.common.report.empty()) {
    auto st = WriteGridReport(o.online.common.report, data->features, *exp,
                              MakeReportOptions(o.online.common, *data));
    if (!st) return st;
    if (!o.online.common.quiet) std::printf("\nReport written to %s/\n", o.online.common.report.c_str());
  }
  return {};
}

struct SuiteCli {
  OnlineCli online;
  int seeds = 10;
};

double Seconds(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

// The whole suite the speed comparison times: online R runs x the l list, the 8-config grid,
// the offline heatmaps over `seeds` seeds, on one dataset loaded once.
Status RunSuite(const SuiteCli& o) {
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  auto data = LoadData(o.online.common);
  if (!data) return std::unexpected(data.error());
  const auto t1 = Clock::now();
  const std::clock_t cpu0 = std::clock();
  auto v = MakeVerifierOptions(o.online, data->features.params);
  if (!v) return std::unexpected(v.error());
  auto l = ParseDoubles(o.online.l, "--l");
  if (!l) return std::unexpected(l.error());
  OnlineExperimentOptions eo;
  eo.verifier = *v;
  eo.l_values = *l;
  eo.runs = o.online.runs;
  eo.seed = o.online.common.seed;
  eo.threads = o.online.common.threads;
  auto on = RunOnlineExperiment(data->features, eo);
  if (!on) return std::unexpected(on.error());
  const auto t2 = Clock::now();
  GridExperimentOptions go;
  go.verifier = *v;
  go.runs = o.online.runs;
  go.seed = o.online.common.seed;
  go.threads = o.online.common.threads;
  go.configs = GridExperimentOptions::PaperConfigs();
  auto grid = RunGridExperiment(data->features, go);
  if (!grid) return std::unexpected(grid.error());
  const auto t3 = Clock::now();
  OfflineExperimentOptions oo;
  oo.k = v->k;
  oo.metric = v->metric;
  oo.seeds = o.seeds;
  oo.seed = o.online.common.seed;
  oo.threads = o.online.common.threads;
  auto off = RunOfflineExperiment(data->features, oo);
  if (!off) return std::unexpected(off.error());
  const auto t4 = Clock::now();
  const double cpu = static_cast<double>(std::clock() - cpu0) / CLOCKS_PER_SEC;
  if (!o.online.common.quiet) {
    PrintDatasetLine(data->features);
    std::printf("%s\n%s\n", OnlineTableMarkdown(*on).c_str(), GridTableMarkdown(*grid).c_str());
  }
  // Machine-readable timing line (bench/compare.sh parses it).
  std::printf(
      "suite_seconds online=%.4f grid=%.4f offline=%.4f total=%.4f cpu=%.4f "
      "load_and_features=%.4f\n",
      Seconds(t1, t2), Seconds(t2, t3), Seconds(t3, t4), Seconds(t1, t4), cpu, Seconds(t0, t1));
  if (!o.online.common.report.empty()) {
    const auto ro = MakeReportOptions(o.online.common, *data);
    if (auto st = WriteOnlineReport(o.online.common.report, data->features, *on, ro); !st) return st;
    if (auto st = WriteGridReport(o.online.common.report, data->features, *grid, ro); !st) return st;
    if (auto st = WriteOfflineReport(o.online.common.report, data->features, *off, ro); !st) return st;
  }
  return {};
}

}  // namespace

void AddExperimentCommand(CLI::App& app, int* exit_code) {
  auto* cmd = app.add_subcommand(
      "experiment", "The paper's experiments: online (Table I), offline (heatmaps), grid (Table II)");
  cmd->require_subcommand(1);

  auto online = std::make_shared<OnlineCli>();
  auto* on = cmd->add_subcommand(
      "online", "R runs of the online self-supervised protocol on seeded shuffles, per l (Table I)");
  AddCommon(on, &online->common);
  AddVerifierOptions(on, online.get(), /*with_l=*/true);
  on->add_option("--order", online->order,
                 "shuffled (R seeded shuffles) or given (one run in stored order)")
      ->capture_default_str();
  AddOnlineStoreOptions(on, &online->store);  // --store, --store-task, --store-max-new
  on->callback([online, exit_code] {
    if (auto st = RunOnline(*online); !st) *exit_code = ReportError(st.error());
  });

  auto offline = std::make_shared<OfflineCli>();
  auto* off = cmd->add_subcommand(
      "offline", "Train-size x l-Value sweep on a held-out split (the paper's heatmaps)");
  AddCommon(off, &offline->common);
  off->add_option("--seeds", offline->seeds, "Repetitions (seed, seed+1, ...)")
      ->capture_default_str();
  off->add_option("--test-size", offline->test_size, "Held-out test trials")->capture_default_str();
  off->add_option("--validation-share", offline->validation_share,
                  "Share of the rest used for validation")
      ->capture_default_str();
  off->add_option("--fractions", offline->fractions,
                  "Train fractions, comma separated (default 0.15,0.20,...,1.0)");
  off->add_option("--l", offline->l, "l-Values in percent (default ceil(k/2)/k .. k/k)");
  off->callback([offline, exit_code] {
    if (auto st = RunOffline(*offline); !st) *exit_code = ReportError(st.error());
  });

  auto grid = std::make_shared<GridCli>();
  auto* gr = cmd->add_subcommand(
      "grid", "Table II: cosine k in {5,11,15,21,25}; euclidean, manhattan, minkowski with k=11");
  AddCommon(gr, &grid->online.common);
  AddVerifierOptions(gr, &grid->online, /*with_l=*/false);
  gr->add_option("--l", grid->l, "l-Value in percent")->capture_default_str();
  gr->add_option("--minkowski-p", grid->minkowski_p, "p of the minkowski row")
      ->capture_default_str();
  gr->add_option("--configs", grid->configs,
                 "Instead of the paper's: METRIC@K list, e.g. cosine@11,minkowski:3@11");
  gr->callback([grid, exit_code] {
    if (auto st = RunGrid(*grid); !st) *exit_code = ReportError(st.error());
  });

  auto suite = std::make_shared<SuiteCli>();
  auto* su = cmd->add_subcommand(
      "suite", "online (R runs x l list) + grid (8 configs) + offline (seeds), timed; the "
               "workload of bench/compare.sh");
  AddCommon(su, &suite->online.common);
  AddVerifierOptions(su, &suite->online, /*with_l=*/true);
  su->add_option("--seeds", suite->seeds, "Offline repetitions")->capture_default_str();
  su->callback([suite, exit_code] {
    if (auto st = RunSuite(*suite); !st) *exit_code = ReportError(st.error());
  });

  // experiment gates: the gate comparison (cmd_experiment_gates.cc, gates engineer).
  AddExperimentGatesCommand(cmd, exit_code);
}

}  // namespace forceverify::cli
