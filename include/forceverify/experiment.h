// The paper's experiments on a fixed dataset: the online self-supervised protocol replayed
// over seeded shuffles (Table I), the offline train-size x l-Value sweep (the heatmaps), and
// the k / metric grid (Table II).
//
// Speed: in the online protocol the base set is always a subset of the dataset, so the
// pairwise distances are computed once per dataset and metric (DistanceTable) and every run
// is replayed by looking up rows. ReplayOnline() makes exactly the decisions the library's
// Verifier (verifier.h) makes on the same stream (tested trial for trial): same bootstrap,
// same refit timing, same tie rule (equal distances -> lower model insertion index), and the
// l-Value arithmetic of LValueRule (LValueVerdict, tested against LValueRule::Decide).
#pragma once

#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include "forceverify/decision.h"
#include "forceverify/neighbors.h"
#include "forceverify/signal.h"
#include "forceverify/status.h"
#include "forceverify/trace.h"
#include "forceverify/verifier.h"

namespace forceverify {

// The feature vectors of a labelled dataset, in dataset order.
struct FeatureSet {
  std::vector<std::string> ids;
  std::vector<std::vector<double>> x;  // all of one length
  std::vector<Label> y;
  FeatureParams params;
  std::string source;  // where the trials came from (path or "simulated cell ...")

  size_t size() const { return x.size(); }
  size_t dim() const { return x.empty() ? 0 : x.front().size(); }
  size_t positives() const;
};

// ExtractFeatures() of every trial. InvalidArgument naming the trial when one has no label,
// its features fail, or the feature lengths differ.
Result<FeatureSet> ComputeFeatures(std::span<const Trial> trials, const FeatureParams& params,
                                   std::string source);

// All pairwise distances of a FeatureSet under one metric (scikit-learn's definitions, see
// Metric), plus every row's neighbour order (all indices by ascending distance, ties by lower
// dataset index). Distances are computed with NeighborIndex's arithmetic, so neighbour sets
// and tie-breaks are identical to the Verifier's. Memory: n*n doubles + n*n uint32. Immutable after Build(): thread-safe.
class DistanceTable {
 public:
  // threads <= 0: std::thread::hardware_concurrency(). InvalidArgument on an empty set,
  // non-finite values or minkowski p < 1.
  static Result<DistanceTable> Build(const FeatureSet& features, const Metric& metric,
                                     int threads = 0);

  size_t size() const { return n_; }
  const Metric& metric() const { return metric_; }
  // The metric's distance (sqrt / p-th root applied to the key).
  double distance(size_t i, size_t j) const;
  // The ordering key NeighborIndex compares (cosine and manhattan: the distance; euclidean:
  // its square; minkowski: sum |x-y|^p), computed with the same arithmetic, bit for bit.
  double key(size_t i, size_t j) const { return d_[i * n_ + j]; }
  std::span<const uint32_t> order(size_t i) const { return {order_.data() + i * n_, n_}; }

 private:
  size_t n_ = 0;
  Metric metric_;
  std::vector<double> d_;
  std::vector<uint32_t> order_;
};

// LValueRule(l_percent).Decide() of k neighbours with `positive_votes` positive, without the
// neighbour list: the majority label iff 100 * N_c >= l * k (relative tolerance 1e-12), else
// kUncertain; k <= 0 -> kUncertain. Pure, thread-safe.
Verdict LValueVerdict(int positive_votes, int k, double l_percent);

// One processed instance of a replayed stream.
struct ReplayTrial {
  uint32_t index = 0;            // dataset index
  Verdict verdict = Verdict::kUncertain;
  bool verified = false;         // verdict == kUncertain (bootstrap included)
  bool bootstrap = false;        // verified because the verifier was still bootstrapping
  int positive_votes = 0;        // among the k neighbours (0 when none were consulted)
  int k = 0;                     // neighbours consulted
};

struct OnlineRun {
  uint64_t seed = 0;                  // shuffle seed (0 and `given` = stored order)
  bool given_order = false;
  std::vector<uint32_t> order;        // dataset indices in processing order
  std::vector<ReplayTrial> trials;    // one per processed instance, in order
  Counters counters;                  // as Verifier::counters() would end
  std::vector<WindowStats> window;    // Verifier::window() after each instance
  bool bootstrap_completed = false;   // false: the stream ended while still bootstrapping
};

// Replays the online protocol over `order` (dataset indices, each at most once) with the
// options of a Verifier (k, metric must equal table.metric(), rule "lvalue:L", bootstrap,
// refit policy, window, time model; options.features is ignored: the table holds the
// features). Every uncertain instance is "verified" with its dataset label (a perfect
// oracle). InvalidArgument for invalid options, a metric mismatch, a rule that is not an
// l-Value rule, or an index out of range / repeated. Thread-safe (reads the table only).
Result<OnlineRun> ReplayOnline(const DistanceTable& table, std::span<const Label> labels,
                               std::span<const uint32_t> order, const VerifierOptions& options);

// The processing order of run `run` for a base seed: a Fisher-Yates shuffle of 0..n-1 driven
// by std::mt19937_64(seed + run) with unbiased rejection sampling (portable: no std
// distributions). The orders are written to the reports, so any tool can replay them.
std::vector<uint32_t> ShuffledOrder(size_t n, uint64_t seed);

// Reports progress of a long computation: done out of total. Called from one thread.
using ProgressFn = std::function<void(size_t done, size_t total)>;

struct OnlineExperimentOptions {
  VerifierOptions verifier;             // k, metric, bootstrap, refit, window, time model
  std::vector<double> l_values = {100, 50};  // percent, each in [0, 100]
  int runs = 30;                        // >= 1 seeded shuffles per l (ignored when given_order)
  uint64_t seed = 1;                    // run r uses ShuffledOrder(n, seed + r)
  bool given_order = false;             // one run in dataset order
  int threads = 0;                      // <= 0: hardware concurrency
};

// Means over the runs of one configuration.
struct OnlineSummary {
  double l_percent = 0;
  int k = 0;
  Metric metric;
  int runs = 0;
  double samples = 0, base_size = 0, verifications = 0, bootstrap_verifications = 0,
         uncertain_verifications = 0, decided = 0, tp = 0, fp = 0, tn = 0, fn = 0;
  double precision = 0, recall = 0;  // mean of the per-run values that are defined (NaN: none)
  int precision_runs = 0, recall_runs = 0;  // runs where it was defined
  double skipped = 0;        // verifications skipped = decided
  double seconds_saved = 0;  // skipped * verification_time_s
  int bootstrap_incomplete_runs = 0;  // runs that ended still bootstrapping
  // Mean over runs of the sliding-window series (per processed instance; NaN entries skipped).
  std::vector<double> window_precision, window_uncertain, window_cycle_time;
};

OnlineSummary Summarize(std::span<const OnlineRun> runs, const VerifierOptions& options,
                        double l_percent);

struct OnlineExperiment {
  OnlineExperimentOptions options;
  std::vector<OnlineSummary> summaries;          // one per l value
  std::vector<std::vector<OnlineRun>> runs;      // [l][run]
  std::vector<std::string> notes;                // e.g. "bootstrap never completed in 3 runs"
};

// Table I: `runs` replays per l value, in parallel over runs. InvalidArgument on bad options.
Result<OnlineExperiment> RunOnlineExperiment(const FeatureSet& features,
                                             const OnlineExperimentOptions& options,
                                             const ProgressFn& progress = {});
// The same on a prebuilt table (its metric must equal options.verifier.metric).
Result<OnlineExperiment> RunOnlineExperiment(const DistanceTable& table,
                                             std::span<const Label> labels,
                                             const OnlineExperimentOptions& options,
                                             const ProgressFn& progress = {});

struct GridConfig {
  int k = 11;
  Metric metric;
};

struct GridExperimentOptions {
  VerifierOptions verifier;  // bootstrap, refit, window, time model (k and metric per config)
  // Table II: cosine k in {5, 11, 15, 21, 25}; euclidean, manhattan, minkowski (p=3), k=11.
  std::vector<GridConfig> configs;
  double l_percent = 100;
  int runs = 30;
  uint64_t seed = 1;
  int threads = 0;
  static std::vector<GridConfig> PaperConfigs(double minkowski_p = 3.0);
};

struct GridExperiment {
  GridExperimentOptions options;
  std::vector<OnlineSummary> rows;  // one per config, in options.configs order
  std::vector<std::string> notes;
};

Result<GridExperiment> RunGridExperiment(const FeatureSet& features,
                                         const GridExperimentOptions& options,
                                         const ProgressFn& progress = {});

struct OfflineExperimentOptions {
  int k = 11;
  Metric metric;
  int test_size = 100;            // held-out trials; reduced (with a note) on small datasets
  double validation_share = 0.2;  // of the rest; the remainder is the train set
  // Fractions of the train set trained on (default 0.15, 0.20, ..., 1.0).
  std::vector<double> train_fractions;
  // l grid in percent (default {ceil(k/2)/k, ..., k/k} * 100).
  std::vector<double> l_values;
  int seeds = 10;                 // repetitions, seed s uses ShuffledOrder(n, seed + s)
  uint64_t seed = 1;
  int threads = 0;
  static std::vector<double> DefaultFractions();
  static std::vector<double> DefaultLGrid(int k);
};

// One heatmap cell: means over seeds.
struct OfflineCell {
  double train_fraction = 0;
  double l_percent = 0;
  double train_size = 0;  // mean trials trained on
  // [0] validation, [1] test.
  double precision[2] = {0, 0};  // mean over seeds where defined; NaN: never defined
  double recall[2] = {0, 0};
  double uncertain_share[2] = {0, 0};
  double tp[2] = {0, 0}, fp[2] = {0, 0}, tn[2] = {0, 0}, fn[2] = {0, 0}, uncertain[2] = {0, 0};
};

struct OfflineExperiment {
  OfflineExperimentOptions options;  // with the defaults filled in
  int test_size = 0, validation_size = 0, train_size = 0;
  std::vector<OfflineCell> cells;    // fraction-major: cells[f * l_values.size() + l]
  std::vector<std::string> notes;
};

// The heatmaps. Per seed: shuffle, first test_size trials = test, then validation, then
// train; each fraction trains on the first round(fraction * train) of the train trials, and a
// model with fewer than k trials answers uncertain for everything (noted). Decisions per
// point: k nearest by the metric (ties -> lower train position), l-Value rule.
Result<OfflineExperiment> RunOfflineExperiment(const FeatureSet& features,
                                               const OfflineExperimentOptions& options,
                                               const ProgressFn& progress = {});

// ---- Reports (report.cc) -----------------------------------------------------------------

// Table I as Markdown (rows: samples, base size, height verifications, precision, recall,
// TP, FP, TN, FN, verifications skipped, seconds saved; a column per l).
std::string OnlineTableMarkdown(const OnlineExperiment& experiment);
std::string GridTableMarkdown(const GridExperiment& experiment);
std::string OfflineTablesMarkdown(const OfflineExperiment& experiment);

struct ReportOptions {
  bool figures = true;              // run gnuplot (pngcairo) on the generated .gp scripts
  std::string gnuplot = "gnuplot";  // program name or path
  // Trials for the dataset-profile and Savitzky-Golay figures (raw traces); may be empty.
  std::span<const Trial> trials;
};

// Writes <dir>/online.md, online.json (every number, parameter, seed and run order),
// online_summary.csv, online_runs.csv, online_window.csv, online_trials.csv and the figures
// (window_precision_uncertain.png, window_cycle_time.png, dataset_profiles.png,
// savgol_denoising.png) with their .gp scripts and .dat files. Creates dir. IOError naming
// the file; Unavailable when gnuplot cannot run (the tables are written first).
Status WriteOnlineReport(const std::string& dir, const FeatureSet& features,
                         const OnlineExperiment& experiment, const ReportOptions& options);
// <dir>/grid.md, grid.json, grid.csv.
Status WriteGridReport(const std::string& dir, const FeatureSet& features,
                       const GridExperiment& experiment, const ReportOptions& options);
// <dir>/offline.md, offline.json, offline.csv and six heatmaps
// (heatmap_{validation,test}_{precision,recall,uncertain}.png).
Status WriteOfflineReport(const std::string& dir, const FeatureSet& features,
                          const OfflineExperiment& experiment, const ReportOptions& options);

}  // namespace forceverify
