// Gates: decision rules that vouch for the majority label with a statistical statement,
// beside the paper's l-Value rule. Selectable everywhere a rule spec is (ParseDecisionRule
// forwards these specs to ParseGateRule); docs/GATES.md compares them, docs/PARAMETERS.md
// lists their ranges.
//
//   wilson:target=T[:conf=C]   neighbourhood bound: accept the majority label iff the
//   cp:target=T[:conf=C]       one-sided upper bound (Wilson score / Clopper-Pearson) at
//                              confidence C on the disagreement rate of the k votes is <= T.
//   ltt:alpha=A[:delta=D][:pvalue=binomial|hb]
//                              Learn-then-Test (arXiv 2110.01052): a minimum majority-vote
//                              threshold per label, calibrated at every refit by
//                              leave-one-out over the model's rows, chosen by fixed-sequence
//                              testing so that P(error rate among accepted positives > A) <= D,
//                              and the same, separately, for negatives. A label is uncertain
//                              until it is calibratable.
//   distance:q=Q[:stat=kth|mean]
//                              distance rejection: uncertain when the query's k-th (or mean)
//                              neighbour distance exceeds the conformal Q-quantile of the
//                              model's leave-one-out distances (a novel profile); otherwise
//                              the plain majority label.
//   A+B[+...]                  conjunction: decided only when every part decides, with the
//                              same verdict ("distance:q=0.95+lvalue:100").
//
// Every rule here is immutable after construction (Fit returns a new fitted copy), so
// Decide() is thread-safe.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "forceverify/decision.h"
#include "forceverify/neighbors.h"
#include "forceverify/status.h"

namespace forceverify {

enum class BoundKind { kWilson, kClopperPearson };

// One-sided upper bound on a disagreement rate from `errors` of `n` votes.
double UpperBound(BoundKind kind, int errors, int n, double confidence);

// Neighbourhood bound gate. errors = minority votes, n = k.
// With k = 11 the smallest reachable bounds (0 disagreeing votes) are 0.197 (Wilson, 95%)
// and 0.238 (Clopper-Pearson, 95%): a lower target makes the gate abstain on everything.
class NeighborhoodBoundRule : public DecisionRule {
 public:
  // target in (0, 1]: the largest acceptable upper bound; confidence in (0, 1).
  NeighborhoodBoundRule(BoundKind kind, double target, double confidence);
  Decision Decide(std::vector<Neighbor> neighbors) const override;
  std::string Name() const override;

  BoundKind kind() const { return kind_; }
  double target() const { return target_; }
  double confidence() const { return confidence_; }

 private:
  BoundKind kind_;
  double target_;
  double confidence_;
};

// One calibration row: the leave-one-out vote of a model row among its k nearest others.
struct LooVote {
  Label label = Label::kNegative;  // the row's verified label
  Label majority = Label::kNegative;
  int majority_votes = 0;
  double kth_distance = 0;   // distance to the k-th nearest other row
  double mean_distance = 0;  // mean distance to the k nearest other rows
};

// Leave-one-out votes of every row of `model` among its k nearest other rows (row i itself is
// excluded by index). Empty when model.size() < k + 1 or k < 1. O(n^2 dim).
std::vector<LooVote> LeaveOneOutVotes(const NeighborIndex& model, int k);

enum class PValueKind { kBinomial, kHoeffdingBentkus };

struct LttOptions {
  double alpha = 0.05;  // tolerated error rate among accepted verdicts of a label, (0, 1)
  double delta = 0.05;  // probability that the calibrated threshold exceeds alpha, (0, 1)
  PValueKind pvalue = PValueKind::kBinomial;  // exact binomial tail, or Hoeffding-Bentkus
};

// The result of calibrating one label: the smallest majority-vote count whose accepted set
// passed fixed-sequence testing (k, k-1, ... down), nullopt when even k failed.
struct LttCalibration {
  std::optional<int> min_votes;
  int calibration_rows = 0;  // rows with this majority label
  int accepted = 0;          // at min_votes
  int errors = 0;            // accepted rows whose label differs
  double p_value = 1;        // of the last threshold accepted (or of k when none)
};

// Fixed-sequence Learn-then-Test over thresholds lambda = k, k-1, ..., on the rows whose LOO
// majority is `label`: H0(lambda) "error rate among rows with majority_votes >= lambda
// exceeds alpha" is rejected when its p-value <= delta; testing stops at the first failure.
LttCalibration CalibrateLtt(const std::vector<LooVote>& votes, Label label, int k,
                            const LttOptions& options);

class LearnThenTestRule : public DecisionRule {
 public:
  explicit LearnThenTestRule(LttOptions options);  // uncalibrated: answers uncertain
  Decision Decide(std::vector<Neighbor> neighbors) const override;
  std::string Name() const override;
  std::shared_ptr<const DecisionRule> Fit(const NeighborIndex& model, int k) const override;

  const LttOptions& options() const { return options_; }
  int k() const { return k_; }  // 0 before Fit
  const LttCalibration& calibration(Label label) const {
    return label == Label::kPositive ? positive_ : negative_;
  }

 private:
  LttOptions options_;
  int k_ = 0;
  LttCalibration positive_, negative_;
};

enum class DistanceStat { kKth, kMean };

class DistanceRule : public DecisionRule {
 public:
  // q in (0, 1]: the quantile of the leave-one-out distances beyond which a query is novel.
  DistanceRule(double q, DistanceStat stat);  // uncalibrated: answers uncertain
  Decision Decide(std::vector<Neighbor> neighbors) const override;
  std::string Name() const override;
  std::shared_ptr<const DecisionRule> Fit(const NeighborIndex& model, int k) const override;

  // The conformal threshold: the ceil((n + 1) q)-th smallest of the n LOO statistics;
  // nullopt before Fit or when that rank exceeds n (too few rows for this q).
  std::optional<double> threshold() const { return threshold_; }
  static std::optional<double> ConformalQuantile(std::vector<double> values, double q);

 private:
  double q_;
  DistanceStat stat_;
  std::optional<double> threshold_;
  int calibration_rows_ = 0;
};

// Decided only when every part decides and all agree; Fit fits every part.
class AllOfRule : public DecisionRule {
 public:
  explicit AllOfRule(std::vector<std::shared_ptr<const DecisionRule>> parts);
  Decision Decide(std::vector<Neighbor> neighbors) const override;
  std::string Name() const override;
  std::shared_ptr<const DecisionRule> Fit(const NeighborIndex& model, int k) const override;
  const std::vector<std::shared_ptr<const DecisionRule>>& parts() const { return parts_; }

 private:
  std::vector<std::shared_ptr<const DecisionRule>> parts_;
};

// True when `spec` is a gate spec (a gate name, or a conjunction with '+').
bool IsGateSpec(std::string_view spec);

// Parses the specs above (parts of a conjunction go through ParseDecisionRule, so
// "distance:q=0.9+lvalue:100" works). InvalidArgument naming the spec and the field at fault:
// "decision rule 'wilson:target=2': target must be in (0, 1], got 2".
Result<std::unique_ptr<DecisionRule>> ParseGateRule(std::string_view spec);

}  // namespace forceverify
