// The verdict on one insertion and the rules that turn a neighbourhood into a verdict.
#pragma once

#include <algorithm>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "forceverify/neighbors.h"
#include "forceverify/status.h"

namespace forceverify {

// Abstention is a verdict of its own. Persisted by name ("positive", "negative",
// "uncertain"); never renumber.
enum class Verdict { kNegative = 0, kPositive = 1, kUncertain = 2 };

std::string_view VerdictName(Verdict verdict);
Result<Verdict> ParseVerdict(std::string_view text);

struct Decision {
  Verdict verdict = Verdict::kUncertain;
  int positive_votes = 0;              // among the k neighbours
  int k = 0;                           // neighbours consulted (0 when none were)
  std::vector<Neighbor> neighbors;     // ascending distance, for inspection
  std::string reason;                  // why uncertain ("votes 9/11 < l=100%", "bootstrap",
                                       // "error: ..."); empty when decided

  int negative_votes() const { return k - positive_votes; }
  // The majority label (ties -> negative, as scikit-learn's smallest label) and its votes.
  Label majority() const { return positive_votes > k - positive_votes ? Label::kPositive : Label::kNegative; }
  int majority_votes() const { return std::max(positive_votes, k - positive_votes); }
};

// Turns the k nearest neighbours of a query into a verdict. Implementations must answer
// kUncertain whenever they cannot vouch for the majority label.
class DecisionRule {
 public:
  virtual ~DecisionRule() = default;
  // `neighbors` is non-empty, in ascending distance. Fills verdict, votes and reason.
  virtual Decision Decide(std::vector<Neighbor> neighbors) const = 0;
  // "lvalue:100"; parseable by ParseDecisionRule.
  virtual std::string Name() const = 0;
  // Called by the verifier at every refit with the new model (the base set the decisions
  // will search) and k. Calibrated rules return a copy fitted to it; rules with nothing to
  // learn return nullptr (keep using this one). Must not fail: a rule that cannot calibrate
  // returns a copy that answers kUncertain.
  virtual std::shared_ptr<const DecisionRule> Fit(const NeighborIndex& /*model*/, int /*k*/) const {
    return nullptr;
  }
};

// The paper's l-Value rule (Hellman's (k, k') reject rule): accept the majority label iff
// N_c / k * 100 >= l, with N_c the majority's votes; else uncertain. The comparison is
// done as 100 * N_c >= l * k with a relative tolerance of 1e-12, so an l given as
// 100 * 6/11 accepts 6 of 11. l in [0, 100] percent; l <= 50 is plain majority voting.
class LValueRule : public DecisionRule {
 public:
  explicit LValueRule(double l_percent) : l_percent_(l_percent) {}
  Decision Decide(std::vector<Neighbor> neighbors) const override;
  std::string Name() const override;
  double l_percent() const { return l_percent_; }

 private:
  double l_percent_;
};

// Counts the votes of `neighbors` into a Decision (verdict left uncertain).
Decision CountVotes(std::vector<Neighbor> neighbors);

// Parses a rule spec: "lvalue:100" (further gates register here). InvalidArgument naming the
// spec otherwise.
Result<std::unique_ptr<DecisionRule>> ParseDecisionRule(std::string_view spec);

}  // namespace forceverify
