#include "forceverify/gates.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <string>
#include <utility>

#include "forceverify/bounds.h"
#include "format_util.h"

namespace forceverify {
namespace {

using internal::FormatDouble;

Verdict VerdictOf(Label label) {
  return label == Label::kPositive ? Verdict::kPositive : Verdict::kNegative;
}

std::string_view LabelWord(Label label) {
  return label == Label::kPositive ? "positive" : "negative";
}

std::string Ratio(int a, int b) { return std::to_string(a) + "/" + std::to_string(b); }

// Accepts the majority label of a counted decision.
void Accept(Decision& decision) {
  decision.verdict = VerdictOf(decision.majority());
  decision.reason.clear();
}

}  // namespace

// ---------------------------------------------------------------- neighbourhood bound

double UpperBound(BoundKind kind, int errors, int n, double confidence) {
  return kind == BoundKind::kWilson ? WilsonUpperBound(errors, n, confidence)
                                    : ClopperPearsonUpperBound(errors, n, confidence);
}

NeighborhoodBoundRule::NeighborhoodBoundRule(BoundKind kind, double target, double confidence)
    : kind_(kind), target_(target), confidence_(confidence) {}

Decision NeighborhoodBoundRule::Decide(std::vector<Neighbor> neighbors) const {
  Decision decision = CountVotes(std::move(neighbors));
  if (decision.k == 0) {
    decision.reason = "no neighbours";
    return decision;
  }
  const int errors = decision.k - decision.majority_votes();
  const double upper = UpperBound(kind_, errors, decision.k, confidence_);
  if (upper <= target_) {  // NaN (invalid parameters) abstains
    Accept(decision);
  } else {
    decision.reason = std::string(kind_ == BoundKind::kWilson ? "wilson" : "cp") + " upper " +
                      FormatDouble(std::round(upper * 1e4) / 1e4) + " > target " +
                      FormatDouble(target_) + " (" + Ratio(errors, decision.k) + " disagree)";
  }
  return decision;
}

std::string NeighborhoodBoundRule::Name() const {
  return std::string(kind_ == BoundKind::kWilson ? "wilson" : "cp") +
         ":target=" + FormatDouble(target_) + ":conf=" + FormatDouble(confidence_);
}

// ---------------------------------------------------------------- leave-one-out votes

std::vector<LooVote> LeaveOneOutVotes(const NeighborIndex& model, int k) {
  std::vector<LooVote> out;
  const size_t n = model.size();
  if (k < 1 || n < static_cast<size_t>(k) + 1) return out;
  out.reserve(n);
  for (size_t i = 0; i < n; ++i) {
    auto found = model.Search(model.row(i), k + 1);
    if (!found) return {};  // rows were validated on Add(); cannot happen
    std::vector<Neighbor>& nb = *found;
    // Drop row i itself; with exact duplicates it may not be first (ties go to the lower
    // index), and with more than k duplicates it may be absent: then drop the farthest.
    auto self = std::find_if(nb.begin(), nb.end(), [i](const Neighbor& x) { return x.index == i; });
    nb.erase(self != nb.end() ? self : nb.end() - 1);
    LooVote v;
    v.label = model.label(i);
    int positives = 0;
    double sum = 0;
    for (const Neighbor& x : nb) {
      positives += x.label == Label::kPositive;
      sum += x.distance;
    }
    // Same majority convention as Decision::majority(): ties -> negative.
    v.majority = positives > k - positives ? Label::kPositive : Label::kNegative;
    v.majority_votes = std::max(positives, k - positives);
    v.kth_distance = nb.back().distance;
    v.mean_distance = sum / k;
    out.push_back(v);
  }
  return out;
}

// ---------------------------------------------------------------- Learn-then-Test

LttCalibration CalibrateLtt(const std::vector<LooVote>& votes, Label label, int k,
                            const LttOptions& options) {
  LttCalibration cal;
  // counts[m]: rows with this majority label and m majority votes; wrong[m]: of those, how
  // many have the other label.
  std::vector<int> counts(static_cast<size_t>(k) + 1, 0), wrong(static_cast<size_t>(k) + 1, 0);
  for (const LooVote& v : votes) {
    if (v.majority != label || v.majority_votes < 0 || v.majority_votes > k) continue;
    ++cal.calibration_rows;
    ++counts[static_cast<size_t>(v.majority_votes)];
    wrong[static_cast<size_t>(v.majority_votes)] += v.label != label;
  }
  // Fixed sequence from the most conservative threshold (all k votes) downwards; the
  // family-wise error of the whole sequence is delta (LTT, Prop. "fixed sequence testing").
  // The smallest majority a label can have: more than half for positives, half for
  // negatives (ties go to the negative label).
  const int lowest = label == Label::kPositive ? k / 2 + 1 : (k + 1) / 2;
  int accepted = 0, errors = 0;
  for (int lambda = k; lambda >= lowest; --lambda) {
    accepted += counts[static_cast<size_t>(lambda)];
    errors += wrong[static_cast<size_t>(lambda)];
    if (accepted == 0) {  // nothing to test yet at this threshold: p = 1, stop
      cal.p_value = 1;
      break;
    }
    const double p = options.pvalue == PValueKind::kBinomial
                         ? BinomialTailPValue(errors, accepted, options.alpha)
                         : HoeffdingBentkusPValue(errors, accepted, options.alpha);
    if (!(p <= options.delta)) {
      if (!cal.min_votes) cal.p_value = p;
      break;
    }
    cal.min_votes = lambda;
    cal.accepted = accepted;
    cal.errors = errors;
    cal.p_value = p;
  }
  return cal;
}

LearnThenTestRule::LearnThenTestRule(LttOptions options) : options_(options) {}

Decision LearnThenTestRule::Decide(std::vector<Neighbor> neighbors) const {
  Decision decision = CountVotes(std::move(neighbors));
  if (decision.k == 0) {
    decision.reason = "no neighbours";
    return decision;
  }
  if (k_ == 0) {
    decision.reason = "ltt: not calibrated yet";
    return decision;
  }
  if (decision.k != k_) {
    decision.reason = "ltt: calibrated for k=" + std::to_string(k_) + ", got " +
                      std::to_string(decision.k) + " neighbours";
    return decision;
  }
  const Label label = decision.majority();
  const LttCalibration& cal = calibration(label);
  if (!cal.min_votes) {
    decision.reason = "ltt: " + std::string(LabelWord(label)) + " not calibratable (" +
                      std::to_string(cal.calibration_rows) +
                      " rows, p=" + FormatDouble(std::round(cal.p_value * 1e4) / 1e4) + " > delta)";
    return decision;
  }
  if (decision.majority_votes() >= *cal.min_votes) {
    Accept(decision);
  } else {
    decision.reason = "ltt: votes " + Ratio(decision.majority_votes(), decision.k) + " < " +
                      std::to_string(*cal.min_votes) + " calibrated for " +
                      std::string(LabelWord(label));
  }
  return decision;
}

std::string LearnThenTestRule::Name() const {
  std::string name =
      "ltt:alpha=" + FormatDouble(options_.alpha) + ":delta=" + FormatDouble(options_.delta);
  if (options_.pvalue == PValueKind::kHoeffdingBentkus) name += ":pvalue=hb";
  return name;
}

std::shared_ptr<const DecisionRule> LearnThenTestRule::Fit(const NeighborIndex& model,
                                                           int k) const {
  auto fitted = std::make_shared<LearnThenTestRule>(options_);
  const std::vector<LooVote> votes = LeaveOneOutVotes(model, k);
  if (votes.empty()) return fitted;  // too few rows: stays uncalibrated (uncertain)
  fitted->k_ = k;
  fitted->positive_ = CalibrateLtt(votes, Label::kPositive, k, options_);
  fitted->negative_ = CalibrateLtt(votes, Label::kNegative, k, options_);
  return fitted;
}

// ---------------------------------------------------------------- distance rejection

DistanceRule::DistanceRule(double q, DistanceStat stat) : q_(q), stat_(stat) {}

std::optional<double> DistanceRule::ConformalQuantile(std::vector<double> values, double q) {
  const size_t n = values.size();
  if (n == 0 || !(q > 0) || !(q <= 1)) return std::nullopt;
  // Rank ceil((n + 1) q), 1-based; a small tolerance so q = 0.95 with n + 1 = 20 gives 19.
  const double raw = (static_cast<double>(n) + 1) * q;
  const auto rank = static_cast<size_t>(std::ceil(raw - 1e-9 * raw));
  if (rank < 1 || rank > n) return std::nullopt;
  std::nth_element(values.begin(), values.begin() + static_cast<ptrdiff_t>(rank - 1), values.end());
  return values[rank - 1];
}

Decision DistanceRule::Decide(std::vector<Neighbor> neighbors) const {
  Decision decision = CountVotes(std::move(neighbors));
  if (decision.k == 0) {
    decision.reason = "no neighbours";
    return decision;
  }
  if (!threshold_) {
    decision.reason = calibration_rows_ == 0 ? "distance: not calibrated yet"
                                             : "distance: " + std::to_string(calibration_rows_) +
                                                   " rows too few for q=" + FormatDouble(q_);
    return decision;
  }
  double stat = decision.neighbors.back().distance;
  if (stat_ == DistanceStat::kMean) {
    stat = 0;
    for (const Neighbor& x : decision.neighbors) stat += x.distance;
    stat /= decision.k;
  }
  if (stat > *threshold_ || std::isnan(stat)) {
    decision.reason = std::string("distance: novel, ") +
                      (stat_ == DistanceStat::kKth ? "k-th" : "mean") + " distance " +
                      FormatDouble(stat) + " > q" + FormatDouble(q_) + " " +
                      FormatDouble(*threshold_);
  } else {
    Accept(decision);
  }
  return decision;
}

std::string DistanceRule::Name() const {
  return "distance:q=" + FormatDouble(q_) + (stat_ == DistanceStat::kMean ? ":stat=mean" : "");
}

std::shared_ptr<const DecisionRule> DistanceRule::Fit(const NeighborIndex& model, int k) const {
  auto fitted = std::make_shared<DistanceRule>(q_, stat_);
  const std::vector<LooVote> votes = LeaveOneOutVotes(model, k);
  std::vector<double> stats;
  stats.reserve(votes.size());
  for (const LooVote& v : votes) {
    stats.push_back(stat_ == DistanceStat::kKth ? v.kth_distance : v.mean_distance);
  }
  fitted->calibration_rows_ = static_cast<int>(stats.size());
  fitted->threshold_ = ConformalQuantile(std::move(stats), q_);
  return fitted;
}

// ---------------------------------------------------------------- conjunction

AllOfRule::AllOfRule(std::vector<std::shared_ptr<const DecisionRule>> parts)
    : parts_(std::move(parts)) {}

Decision AllOfRule::Decide(std::vector<Neighbor> neighbors) const {
  Decision result = CountVotes(neighbors);
  if (parts_.empty()) {
    result.reason = "empty conjunction";
    return result;
  }
  std::optional<Verdict> agreed;
  for (const auto& part : parts_) {
    Decision d = part->Decide(neighbors);
    if (d.verdict == Verdict::kUncertain) {
      result.reason = d.reason.empty() ? part->Name() + ": uncertain" : d.reason;
      return result;
    }
    if (agreed && *agreed != d.verdict) {
      result.reason = "parts disagree (" + part->Name() + ")";
      return result;
    }
    agreed = d.verdict;
  }
  result.verdict = *agreed;
  result.reason.clear();
  return result;
}

std::string AllOfRule::Name() const {
  std::string name;
  for (const auto& part : parts_) {
    if (!name.empty()) name += '+';
    name += part->Name();
  }
  return name;
}

std::shared_ptr<const DecisionRule> AllOfRule::Fit(const NeighborIndex& model, int k) const {
  std::vector<std::shared_ptr<const DecisionRule>> fitted;
  bool changed = false;
  for (const auto& part : parts_) {
    auto f = part->Fit(model, k);
    changed |= f != nullptr;
    fitted.push_back(f ? std::move(f) : part);
  }
  if (!changed) return nullptr;
  return std::make_shared<AllOfRule>(std::move(fitted));
}

// ---------------------------------------------------------------- parsing

namespace {

constexpr std::string_view kGateNames[] = {"wilson", "cp", "ltt", "distance"};

std::unexpected<Error> SpecError(std::string_view spec, const std::string& what) {
  return InvalidArgument("decision rule '" + std::string(spec) + "': " + what);
}

// "name:key=value:key=value" -> key/value map; InvalidArgument on a malformed field or a
// key not in `allowed`.
Result<std::map<std::string, std::string>> ParseFields(
    std::string_view spec, std::initializer_list<std::string_view> allowed) {
  std::map<std::string, std::string> out;
  size_t pos = spec.find(':');
  while (pos != std::string_view::npos) {
    const size_t next = spec.find(':', pos + 1);
    const std::string_view field = spec.substr(
        pos + 1, next == std::string_view::npos ? std::string_view::npos : next - pos - 1);
    const size_t eq = field.find('=');
    if (eq == std::string_view::npos || eq == 0) {
      return SpecError(spec, "field '" + std::string(field) + "' is not key=value");
    }
    const std::string key(field.substr(0, eq));
    if (std::find(allowed.begin(), allowed.end(), key) == allowed.end()) {
      std::string list;
      for (auto a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
      return SpecError(spec, "unknown field '" + key + "' (expected " + list + ")");
    }
    if (out.count(key)) return SpecError(spec, "field '" + key + "' given twice");
    out[key] = std::string(field.substr(eq + 1));
    pos = next;
  }
  return out;
}

// The field as a double in the range (lo, hi] (or [lo, hi] when lo_closed); `fallback` when
// absent, or an error when there is none.
Result<double> Number(std::string_view spec, const std::map<std::string, std::string>& fields,
                      const std::string& key, std::optional<double> fallback, double lo, double hi,
                      bool hi_closed) {
  auto it = fields.find(key);
  if (it == fields.end()) {
    if (fallback) return *fallback;
    return SpecError(spec, "missing field '" + key + "'");
  }
  const auto value = internal::ParseDouble(it->second);
  const std::string range =
      "(" + FormatDouble(lo) + ", " + FormatDouble(hi) + (hi_closed ? "]" : ")");
  if (!value || !(*value > lo) || !(hi_closed ? *value <= hi : *value < hi)) {
    return SpecError(spec, key + " must be in " + range + ", got " + it->second);
  }
  return *value;
}

}  // namespace

bool IsGateSpec(std::string_view spec) {
  if (spec.find('+') != std::string_view::npos) return true;
  const std::string_view name = spec.substr(0, spec.find(':'));
  return std::find(std::begin(kGateNames), std::end(kGateNames), name) != std::end(kGateNames);
}

Result<std::unique_ptr<DecisionRule>> ParseGateRule(std::string_view spec) {
  if (spec.find('+') != std::string_view::npos) {
    std::vector<std::shared_ptr<const DecisionRule>> parts;
    size_t start = 0;
    while (true) {
      const size_t plus = spec.find('+', start);
      const std::string_view part =
          spec.substr(start, plus == std::string_view::npos ? plus : plus - start);
      if (part.empty()) return SpecError(spec, "empty part in conjunction");
      auto rule = ParseDecisionRule(part);
      if (!rule) return std::unexpected(rule.error());
      parts.push_back(std::shared_ptr<const DecisionRule>(std::move(*rule)));
      if (plus == std::string_view::npos) break;
      start = plus + 1;
    }
    return std::make_unique<AllOfRule>(std::move(parts));
  }
  const std::string_view name = spec.substr(0, spec.find(':'));
  if (name == "wilson" || name == "cp") {
    auto fields = ParseFields(spec, {"target", "conf"});
    if (!fields) return std::unexpected(fields.error());
    auto target = Number(spec, *fields, "target", std::nullopt, 0, 1, true);
    if (!target) return std::unexpected(target.error());
    auto conf = Number(spec, *fields, "conf", 0.95, 0, 1, false);
    if (!conf) return std::unexpected(conf.error());
    return std::make_unique<NeighborhoodBoundRule>(
        name == "wilson" ? BoundKind::kWilson : BoundKind::kClopperPearson, *target, *conf);
  }
  if (name == "ltt") {
    auto fields = ParseFields(spec, {"alpha", "delta", "pvalue"});
    if (!fields) return std::unexpected(fields.error());
    LttOptions options;
    auto alpha = Number(spec, *fields, "alpha", std::nullopt, 0, 1, false);
    if (!alpha) return std::unexpected(alpha.error());
    auto delta = Number(spec, *fields, "delta", 0.05, 0, 1, false);
    if (!delta) return std::unexpected(delta.error());
    options.alpha = *alpha;
    options.delta = *delta;
    if (auto it = fields->find("pvalue"); it != fields->end()) {
      if (it->second == "binomial") {
        options.pvalue = PValueKind::kBinomial;
      } else if (it->second == "hb") {
        options.pvalue = PValueKind::kHoeffdingBentkus;
      } else {
        return SpecError(spec, "pvalue must be binomial or hb, got " + it->second);
      }
    }
    return std::make_unique<LearnThenTestRule>(options);
  }
  if (name == "distance") {
    auto fields = ParseFields(spec, {"q", "stat"});
    if (!fields) return std::unexpected(fields.error());
    auto q = Number(spec, *fields, "q", std::nullopt, 0, 1, true);
    if (!q) return std::unexpected(q.error());
    DistanceStat stat = DistanceStat::kKth;
    if (auto it = fields->find("stat"); it != fields->end()) {
      if (it->second == "kth") {
        stat = DistanceStat::kKth;
      } else if (it->second == "mean") {
        stat = DistanceStat::kMean;
      } else {
        return SpecError(spec, "stat must be kth or mean, got " + it->second);
      }
    }
    return std::make_unique<DistanceRule>(*q, stat);
  }
  return SpecError(spec, "unknown gate (expected wilson, cp, ltt, distance or A+B)");
}

}  // namespace forceverify
