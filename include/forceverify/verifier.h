// The online self-supervised verifier: start here.
//
// For each insertion: Decide() -> if the verdict is uncertain, run the slow verification
// (a VerificationOracle: the height check in the cell, the simulator's oracle here) ->
// Record() the outcome. Verified trials join the base set; the model (the k-NN index the
// decisions use) is refitted from the base set every `refit_every` processed instances
// (the paper's policy) or after every verification (RefitPolicy::kImmediate).
#pragma once

#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "forceverify/decision.h"
#include "forceverify/neighbors.h"
#include "forceverify/signal.h"
#include "forceverify/status.h"
#include "forceverify/trace.h"

namespace forceverify {

// Where a verified label came from. Persisted as its name; never renumber.
enum class LabelSource { kHeightCheck = 0, kOperator = 1, kImport = 2, kSimulator = 3 };
std::string_view LabelSourceName(LabelSource source);  // "height_check", "operator", ...
Result<LabelSource> ParseLabelSource(std::string_view text);

struct VerifiedLabel {
  Label label = Label::kNegative;
  LabelSource source = LabelSource::kHeightCheck;
};

// The slow verification (height check). Implementations: the simulator's oracle; the cell.
class VerificationOracle {
 public:
  virtual ~VerificationOracle() = default;
  // The verified label of trial `trial_id`; Unavailable when the check could not run.
  virtual Result<VerifiedLabel> Verify(int64_t trial_id, const Trace& trace) = 0;
  // Seconds one verification costs (the time model), e.g. 5 s for the height check.
  virtual double cost_s() const = 0;
};

enum class RefitPolicy { kEveryN, kImmediate };

struct VerifierOptions {
  FeatureParams features;            // the feature pipeline (defaults: fz, savgol 15:2, reduce 10)
  int k = 11;                        // neighbours, >= 1
  Metric metric;                     // cosine by default
  std::string rule = "lvalue:100";   // decision rule spec (ParseDecisionRule); l in percent
  // Bootstrap: every instance is verified until the base holds >= bootstrap_min_total trials
  // and >= bootstrap_min_per_class of each class (-1: ceil(k/2)). See docs/PARAMETERS.md.
  int bootstrap_min_total = 20;
  int bootstrap_min_per_class = -1;
  RefitPolicy refit = RefitPolicy::kEveryN;
  int refit_every = 20;              // processed instances between refits, >= 1
  int window = 100;                  // sliding window of the metrics, instances, >= 1
  double cycle_time_s = 45.0;        // one insertion cycle including the verification
  double verification_time_s = 5.0;  // the part of a cycle a skipped verification saves

  Status Validate() const;
  int min_per_class() const { return bootstrap_min_per_class >= 0 ? bootstrap_min_per_class : (k + 1) / 2; }
};

// The outcome of one processed instance, as Record() takes it.
struct Outcome {
  int64_t trial_id = -1;
  std::vector<double> features;            // ExtractFeatures() of the trace; needed if verified
  Decision decision;                       // what Decide() returned for it
  std::optional<VerifiedLabel> verified;   // required iff decision.verdict == kUncertain
  std::optional<Label> truth;              // ground truth for the metrics when known
                                           // (simulation, audit); a verified label is truth
};

struct Counters {
  int64_t processed = 0;
  int64_t bootstrap_verifications = 0;  // verified while bootstrapping
  int64_t uncertain_verifications = 0;  // verified because the rule abstained
  int64_t decided = 0;                  // accepted verdicts (no verification)
  int64_t tp = 0, fp = 0, tn = 0, fn = 0;  // over decided instances with known truth
  int64_t base_size = 0;                // == verifications()
  int64_t refits = 0;
  int64_t verifications() const { return bootstrap_verifications + uncertain_verifications; }
  double precision() const;  // tp / (tp + fp); NaN when undefined
  double recall() const;     // tp / (tp + fn); NaN when undefined
};

// Metrics over the last `window` processed instances.
struct WindowStats {
  int64_t size = 0;
  double precision = 0;        // NaN when no positive verdict in the window
  double recall = 0;           // NaN when no positive truth among decided instances
  double uncertain_share = 0;  // verified / size (bootstrap included)
  double mean_cycle_time_s = 0;  // cycle_time_s - verification_time_s * skipped share
};

class Verifier {
 public:
  static Result<Verifier> Create(VerifierOptions options);

  // Decides one insertion. Never fails: during the bootstrap, before the first fit and on
  // any internal error the verdict is kUncertain with the reason. Does not change state.
  Decision Decide(const Trace& trace) const;
  Decision DecideFeatures(std::span<const double> features) const;

  // Finishes one processed instance: counts it, adds a verified trial to the base set and
  // refits when the policy says so. InvalidArgument (state unchanged) when an uncertain
  // decision comes without a verified label or features of the wrong size.
  Status Record(const Outcome& outcome);

  bool bootstrapping() const;
  const VerifierOptions& options() const { return options_; }
  const Counters& counters() const { return counters_; }
  WindowStats window() const;
  const NeighborIndex& base() const { return *base_; }    // every verified trial
  const NeighborIndex* model() const { return model_.get(); }  // what Decide() uses; null before the first fit
  double seconds_saved() const { return counters_.decided * options_.verification_time_s; }

 private:
  struct WindowEntry {
    bool verified;
    std::optional<Verdict> decided;
    std::optional<Label> truth;
  };
  explicit Verifier(VerifierOptions options, std::unique_ptr<DecisionRule> rule);
  void Refit();

  VerifierOptions options_;
  std::shared_ptr<const DecisionRule> rule_;
  std::shared_ptr<NeighborIndex> base_;
  std::shared_ptr<const NeighborIndex> model_;
  int64_t since_refit_ = 0;
  Counters counters_;
  std::deque<WindowEntry> window_;
};

// Runs one instance end to end: Decide, Verify when uncertain, Record. The decision made.
Result<Decision> ProcessOne(Verifier& verifier, VerificationOracle& oracle, int64_t trial_id,
                            const Trace& trace, std::optional<Label> truth = {});

}  // namespace forceverify
