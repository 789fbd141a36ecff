#include "forceverify/decision.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <string>
#include <utility>

#include "format_util.h"

namespace forceverify {

std::string_view VerdictName(Verdict verdict) {
  switch (verdict) {
    case Verdict::kNegative:
      return "negative";
    case Verdict::kPositive:
      return "positive";
    case Verdict::kUncertain:
      return "uncertain";
  }
  return "unknown";
}

Result<Verdict> ParseVerdict(std::string_view text) {
  std::string lower(text);
  std::transform(lower.begin(), lower.end(), lower.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (lower == "negative") return Verdict::kNegative;
  if (lower == "positive") return Verdict::kPositive;
  if (lower == "uncertain") return Verdict::kUncertain;
  return InvalidArgument("unknown verdict '" + std::string(text) +
                         "' (expected positive, negative or uncertain)");
}

Decision CountVotes(std::vector<Neighbor> neighbors) {
  Decision decision;
  decision.k = static_cast<int>(neighbors.size());
  decision.positive_votes = static_cast<int>(std::count_if(
      neighbors.begin(), neighbors.end(), [](const Neighbor& n) { return n.label == Label::kPositive; }));
  decision.neighbors = std::move(neighbors);
  decision.verdict = Verdict::kUncertain;
  return decision;
}

Decision LValueRule::Decide(std::vector<Neighbor> neighbors) const {
  Decision decision = CountVotes(std::move(neighbors));
  if (decision.k == 0) {
    decision.reason = "no neighbours";
    return decision;
  }
  const double votes = static_cast<double>(decision.majority_votes());
  const double k = static_cast<double>(decision.k);
  // 100 * N_c >= l * k, with a relative tolerance so l = 100 * 6 / 11 accepts 6 of 11.
  const double needed = l_percent_ * k;
  if (100.0 * votes >= needed - 1e-12 * std::abs(needed)) {
    decision.verdict =
        decision.majority() == Label::kPositive ? Verdict::kPositive : Verdict::kNegative;
    decision.reason.clear();
  } else {
    decision.reason = "votes " + std::to_string(decision.majority_votes()) + "/" +
                      std::to_string(decision.k) + " < l=" +
                      internal::FormatDouble(l_percent_) + "%";
  }
  return decision;
}

std::string LValueRule::Name() const { return "lvalue:" + internal::FormatDouble(l_percent_); }

}  // namespace forceverify
