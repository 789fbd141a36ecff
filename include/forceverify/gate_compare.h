// The gate comparison (docs/GATES.md): every gate of gates.h over a parameter sweep, and the
// l-Value rule, run through the online self-supervised protocol on the same seeded shuffles,
// with the library's Verifier itself (so calibrated gates are refitted exactly as in
// production). Uncertain instances are verified with the dataset label (a perfect oracle).
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "forceverify/experiment.h"
#include "forceverify/status.h"
#include "forceverify/verifier.h"

namespace forceverify {

// One point of a sweep: a rule spec and the value of the swept parameter.
struct GateCandidate {
  std::string family;    // curve name: "lvalue", "wilson", "cp", "ltt", "distance+lvalue", ...
  std::string spec;      // ParseDecisionRule spec
  double parameter = 0;  // the swept value (l in percent, target, alpha, q)
  // The FP rate among accepted positives the rule promises (LTT's alpha), NaN when none.
  double promised_fp_rate = std::numeric_limits<double>::quiet_NaN();
};

// The default sweep for k neighbours: l = 100 m/k for every majority m; Wilson and
// Clopper-Pearson targets 0.2..0.6 at conf 0.95; LTT alpha 0.01..0.2 at delta 0.1;
// distance q 0.8..0.99 composed with lvalue:100 and with ltt:alpha=0.05:delta=0.1; distance
// q 0.9 composed with l = 100 m/k for the four largest m.
std::vector<GateCandidate> DefaultGateSweep(int k);

struct GateCompareOptions {
  VerifierOptions verifier;  // k, metric, bootstrap, refit, time model; rule is overwritten
  std::vector<GateCandidate> candidates;  // empty: DefaultGateSweep(verifier.k)
  int runs = 10;                          // >= 1; run r processes ShuffledOrder(n, seed + r)
  uint64_t seed = 1;
  int threads = 0;  // <= 0: hardware concurrency
};

// Means over the runs of one candidate.
struct GateSummary {
  GateCandidate candidate;
  int runs = 0;
  double verifications = 0;  // bootstrap + uncertain, per run
  double decided = 0;        // = verifications skipped
  double tp = 0, fp = 0, tn = 0, fn = 0;
  double precision = 0;         // pooled: sum tp / sum (tp + fp) over runs; NaN when no positive
  double seconds_saved = 0;     // decided * verification_time_s
  int runs_with_fp = 0;         // runs with at least one false positive
  double max_fp = 0;            // worst run
  double accepted_fp_rate = 0;  // sum fp / sum (tp + fp): the realised FP rate of positives
  // Runs whose realised FP rate fp / (tp + fp) exceeded candidate.promised_fp_rate (LTT
  // promises this happens with probability <= delta per calibration); 0 when none promised.
  int runs_above_promise = 0;
};

struct GateComparison {
  std::string setting;  // "simulated cell, difficulty 0.5" / the dataset path
  size_t samples = 0, positives = 0;
  GateCompareOptions options;
  std::vector<GateSummary> rows;  // in candidate order
};

// Runs every candidate `runs` times over the same shuffles. InvalidArgument naming the spec
// when a candidate does not parse, or when the options are invalid. Parallel over runs.
Result<GateComparison> RunGateComparison(const FeatureSet& features, std::string setting,
                                         const GateCompareOptions& options,
                                         const ProgressFn& progress = {});

// Markdown table of one comparison (a row per candidate).
std::string GateComparisonMarkdown(const GateComparison& comparison);

// <dir>/gates.md (a table per setting), gates.csv, gates.json, and the figure
// gates_verifications_vs_fp.png (one panel per setting: mean verifications against mean FP,
// each family a curve over its parameter) with its .gp script and .dat data, when
// `figures`. Creates dir. IOError naming the file; Unavailable when gnuplot cannot run
// (tables and data are written first).
Status WriteGateReport(const std::string& dir, const std::vector<GateComparison>& settings,
                       bool figures = true, const std::string& gnuplot = "gnuplot");

}  // namespace forceverify
