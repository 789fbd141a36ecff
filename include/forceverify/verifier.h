// The online self-supervised verifier: start here.
//
// For each insertion: Decide() -> if the verdict is uncertain, run the slow verification
// (a VerificationOracle: the height check in the cell, the simulator's oracle here) ->
// Record() the outcome. Verified trials join the base set; the model (the k-NN index the
// decisions use) is refitted from the base set every `refit_every` processed instances
// (the paper's policy) or after every verification (RefitPolicy::kImmediate).
//
// THE PROTOCOL, EXACTLY (a reference implementation or replay engine must match this
// trial for trial). Instances are numbered in the order they are Record()ed.
//   1. Bootstrap. While no model is fitted, Decide() answers kUncertain (reason
//      "bootstrap: ...") and every instance is verified; its features and verified label
//      join the base set. The bootstrap completes in the Record() of the instance whose
//      addition makes the base hold >= max(bootstrap_min_total, k) trials and
//      >= min_per_class() trials of each class. That same Record() fits the model (refit
//      #1: the model is the whole base, including this instance) and sets the
//      refit counter to 0. Every instance recorded before and including that one counts
//      as a bootstrap verification. Once complete the bootstrap never restarts.
//   2. After the bootstrap, each instance is decided by the model as it was at the last
//      refit (k nearest in the model under `metric`, then the decision rule). On
//      kUncertain it is verified and joins the base (not the model) at once.
//   3. Refit timing, evaluated at the end of each post-bootstrap Record(), after the
//      instance has joined the base:
//        kEveryN:    counter += 1 (decided and verified instances alike); when
//                    counter == refit_every the model is refitted from the whole base and
//                    counter = 0. So with the bootstrap completing at instance b (0-based),
//                    instances b+1 .. b+N are decided by the bootstrap model, b+N+1 ..
//                    b+2N by the model fitted after instance b+N, and so on.
//        kImmediate: the model is refitted after every verified instance (a decided
//                    instance changes nothing), so the next instance sees it.
//      At every refit the rule's DecisionRule::Fit(model, k) is called; a non-null result
//      replaces the rule used by the decisions until the next refit.
//   4. Metrics: decided instances with a known truth count into TP/FP/TN/FN (positive =
//      Label::kPositive); verified instances never do. The truth of a verified instance
//      is Outcome::truth when given, else its verified label.
//
// THREAD SAFETY. Decide()/DecideFeatures() are const and may run on any number of threads
// concurrently with each other and with ONE thread calling Record() (the fitted model and
// rule are an immutable snapshot swapped under a mutex; a decision uses the snapshot it
// started with; the model is a NeighborIndex::Snapshot() of the base, which shares the
// base's blocks and is not disturbed by the Add()s of later Record()s). Record(), counters(), window(), base(), model() and bootstrapping() must
// not race with Record(): serialise them on the caller's side.
#pragma once

#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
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
std::string_view LabelSourceName(
    LabelSource source);  // "height_check", "operator", "import", "simulator"
Result<LabelSource> ParseLabelSource(std::string_view text);  // the names above, exact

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
std::string_view RefitPolicyName(RefitPolicy policy);  // "every_n", "immediate"
Result<RefitPolicy> ParseRefitPolicy(std::string_view text);

struct VerifierOptions {
  FeatureParams features;           // the feature pipeline (defaults: fz, savgol 15:2, reduce 10)
  int k = 11;                       // neighbours, >= 1
  Metric metric;                    // cosine by default
  std::string rule = "lvalue:100";  // decision rule spec (ParseDecisionRule); l in percent
  // Bootstrap: every instance is verified until the base holds >= max(bootstrap_min_total, k)
  // trials and >= bootstrap_min_per_class of each class (-1: ceil(k/2)). See docs/PARAMETERS.md.
  int bootstrap_min_total = 20;      // >= 0
  int bootstrap_min_per_class = -1;  // >= -1
  RefitPolicy refit = RefitPolicy::kEveryN;
  int refit_every = 20;              // processed instances between refits, >= 1 (kEveryN only)
  int window = 100;                  // sliding window of the metrics, instances, >= 1
  double cycle_time_s = 45.0;        // one insertion cycle including the verification, > 0
  double verification_time_s = 5.0;  // the part of a cycle a skipped verification saves,
                                     // in [0, cycle_time_s]

  // InvalidArgument naming the field and value at fault (also checks features, metric, rule).
  Status Validate() const;
  int min_per_class() const {
    return bootstrap_min_per_class >= 0 ? bootstrap_min_per_class : (k + 1) / 2;
  }
};

// The outcome of one processed instance, as Record() takes it.
struct Outcome {
  int64_t trial_id = -1;
  std::vector<double> features;           // ExtractFeatures() of the trace; needed if verified
  Decision decision;                      // what Decide() returned for it
  std::optional<VerifiedLabel> verified;  // required iff decision.verdict == kUncertain
  std::optional<Label> truth;             // ground truth for the metrics when known
                                          // (simulation, audit); a verified label is truth
};

struct Counters {
  int64_t processed = 0;
  int64_t bootstrap_verifications = 0;     // verified while bootstrapping
  int64_t uncertain_verifications = 0;     // verified because the rule abstained
  int64_t decided = 0;                     // accepted verdicts (no verification)
  int64_t tp = 0, fp = 0, tn = 0, fn = 0;  // over decided instances with known truth
  int64_t base_size = 0;                   // == verifications()
  int64_t refits = 0;
  int64_t verifications() const { return bootstrap_verifications + uncertain_verifications; }
  double precision() const;  // tp / (tp + fp); NaN when undefined
  double recall() const;     // tp / (tp + fn); NaN when undefined
};

// Metrics over the last `window` processed instances (all NaN when size == 0).
struct WindowStats {
  int64_t size = 0;
  double precision = 0;          // NaN when no positive verdict with known truth in the window
  double recall = 0;             // NaN when no positive truth among decided instances
  double uncertain_share = 0;    // verified / size (bootstrap included), in [0, 1]
  double mean_cycle_time_s = 0;  // cycle_time_s - verification_time_s * decided / size
};

class Verifier {
 public:
  // InvalidArgument when options.Validate() fails.
  static Result<Verifier> Create(VerifierOptions options);
  // With a rule object instead of options.rule (which is then only a label; tests, gates
  // not registered in ParseDecisionRule). InvalidArgument when `rule` is null.
  static Result<Verifier> Create(VerifierOptions options, std::unique_ptr<DecisionRule> rule);

  Verifier(Verifier&&) noexcept = default;
  Verifier& operator=(Verifier&&) noexcept = default;

  // Decides one insertion. Never fails and never throws: during the bootstrap (reason
  // "bootstrap: ..."), on features that cannot be extracted or searched and on any
  // exception (reason "error: ...") the verdict is kUncertain. Does not change state.
  // Cost: ExtractFeatures + one O(model size * dim) search; no copy of the base.
  Decision Decide(const Trace& trace) const;
  Decision DecideFeatures(std::span<const double> features) const;

  // Finishes one processed instance: counts it, adds a verified trial to the base set and
  // refits when the policy says so (see the protocol above). InvalidArgument, state
  // unchanged, when: an uncertain decision comes without a verified label; a decided one
  // comes with a verified label or before the model is fitted; the features of a verified
  // instance are empty, of a size other than the base's, or not finite.
  Status Record(const Outcome& outcome);

  bool bootstrapping() const;  // no model fitted yet
  const VerifierOptions& options() const { return options_; }
  const Counters& counters() const { return counters_; }
  WindowStats window() const;
  const NeighborIndex& base() const {
    return *base_;
  }                                    // every verified trial (dim 0 before the first)
  const NeighborIndex* model() const;  // what Decide() uses; null before the first fit
  // The current model, safe to keep while Record() refits.
  std::shared_ptr<const NeighborIndex> model_snapshot() const;
  double seconds_saved() const { return counters_.decided * options_.verification_time_s; }

 private:
  struct WindowEntry {
    bool verified;
    std::optional<Verdict> decided;
    std::optional<Label> truth;
  };
  struct Snapshot {  // immutable once published
    std::shared_ptr<const NeighborIndex> model;
    std::shared_ptr<const DecisionRule> rule;  // the fitted rule (or the configured one)
    std::string fit_error;                     // non-empty: the rule's Fit threw; decide uncertain
  };
  Verifier(VerifierOptions options, std::unique_ptr<DecisionRule> rule);
  bool BootstrapComplete() const;
  std::string BootstrapReason(int64_t base, int64_t positives) const;
  std::shared_ptr<const Snapshot> snapshot() const;
  void Refit();

  VerifierOptions options_;
  std::shared_ptr<const DecisionRule> rule_;  // as configured
  std::shared_ptr<NeighborIndex> base_;
  std::unique_ptr<std::mutex> snapshot_mutex_;  // guards snapshot_ (the pointer, not the
                                                // object) and the two progress_ counters
  std::shared_ptr<const Snapshot> snapshot_;    // null before the first fit
  int64_t progress_base_ = 0;                   // base size and positives, for Decide()'s
  int64_t progress_positives_ = 0;              // bootstrap reason while Record() runs
  int64_t positives_ = 0;                       // in the base
  int64_t since_refit_ = 0;
  Counters counters_;
  std::deque<WindowEntry> window_;
};

// Runs one instance end to end: features, Decide, Verify when uncertain, Record. The decision
// made. Errors (nothing recorded, state unchanged): the features cannot be extracted
// (InvalidArgument from ExtractFeatures), the oracle fails (its error), Record fails.
Result<Decision> ProcessOne(Verifier& verifier, VerificationOracle& oracle, int64_t trial_id,
                            const Trace& trace, std::optional<Label> truth = {});

}  // namespace forceverify
