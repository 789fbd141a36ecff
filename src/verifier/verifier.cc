#include "forceverify/verifier.h"

#include <cmath>
#include <exception>
#include <limits>
#include <string>
#include <utility>

namespace forceverify {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double Ratio(int64_t num, int64_t den) {
  return den > 0 ? static_cast<double>(num) / static_cast<double>(den) : kNaN;
}

Decision Uncertain(std::string reason) {
  Decision d;
  d.verdict = Verdict::kUncertain;
  d.reason = std::move(reason);
  return d;
}

}  // namespace

std::string_view LabelSourceName(LabelSource source) {
  switch (source) {
    case LabelSource::kHeightCheck:
      return "height_check";
    case LabelSource::kOperator:
      return "operator";
    case LabelSource::kImport:
      return "import";
    case LabelSource::kSimulator:
      return "simulator";
  }
  return "height_check";
}

Result<LabelSource> ParseLabelSource(std::string_view text) {
  for (LabelSource s : {LabelSource::kHeightCheck, LabelSource::kOperator, LabelSource::kImport,
                        LabelSource::kSimulator}) {
    if (text == LabelSourceName(s)) return s;
  }
  return InvalidArgument("unknown label source '" + std::string(text) +
                         "' (expected height_check, operator, import or simulator)");
}

std::string_view RefitPolicyName(RefitPolicy policy) {
  return policy == RefitPolicy::kImmediate ? "immediate" : "every_n";
}

Result<RefitPolicy> ParseRefitPolicy(std::string_view text) {
  if (text == "every_n" || text == "every-n") return RefitPolicy::kEveryN;
  if (text == "immediate") return RefitPolicy::kImmediate;
  return InvalidArgument("unknown refit policy '" + std::string(text) +
                         "' (expected every_n or immediate)");
}

Status VerifierOptions::Validate() const {
  if (auto s = features.Validate(); !s) return s;
  if (k < 1) return InvalidArgument("verifier option k: must be >= 1, got " + std::to_string(k));
  if (metric.kind == MetricKind::kMinkowski && !(metric.p >= 1.0)) {
    return InvalidArgument("verifier option metric: minkowski p must be >= 1, got " +
                           std::to_string(metric.p));
  }
  if (auto r = ParseDecisionRule(rule); !r) {
    return InvalidArgument("verifier option rule: " + r.error().message);
  }
  if (bootstrap_min_total < 0) {
    return InvalidArgument("verifier option bootstrap_min_total: must be >= 0, got " +
                           std::to_string(bootstrap_min_total));
  }
  if (bootstrap_min_per_class < -1) {
    return InvalidArgument("verifier option bootstrap_min_per_class: must be >= -1, got " +
                           std::to_string(bootstrap_min_per_class));
  }
  if (refit_every < 1) {
    return InvalidArgument("verifier option refit_every: must be >= 1, got " +
                           std::to_string(refit_every));
  }
  if (window < 1) {
    return InvalidArgument("verifier option window: must be >= 1, got " + std::to_string(window));
  }
  if (!(cycle_time_s > 0) || !std::isfinite(cycle_time_s)) {
    return InvalidArgument("verifier option cycle_time_s: must be finite and > 0, got " +
                           std::to_string(cycle_time_s));
  }
  if (!(verification_time_s >= 0 && verification_time_s <= cycle_time_s)) {
    return InvalidArgument("verifier option verification_time_s: must be in [0, cycle_time_s = " +
                           std::to_string(cycle_time_s) + "], got " +
                           std::to_string(verification_time_s));
  }
  return {};
}

double Counters::precision() const { return Ratio(tp, tp + fp); }
double Counters::recall() const { return Ratio(tp, tp + fn); }

Verifier::Verifier(VerifierOptions options, std::unique_ptr<DecisionRule> rule)
    : options_(std::move(options)),
      rule_(std::move(rule)),
      base_(std::make_shared<NeighborIndex>(options_.metric, 0)),
      snapshot_mutex_(std::make_unique<std::mutex>()) {}

Result<Verifier> Verifier::Create(VerifierOptions options) {
  if (auto s = options.Validate(); !s) return std::unexpected(s.error());
  auto rule = ParseDecisionRule(options.rule);
  if (!rule) return std::unexpected(rule.error());
  return Verifier(std::move(options), std::move(*rule));
}

Result<Verifier> Verifier::Create(VerifierOptions options, std::unique_ptr<DecisionRule> rule) {
  if (!rule) return InvalidArgument("verifier: null decision rule");
  if (auto s = options.Validate(); !s) return std::unexpected(s.error());
  return Verifier(std::move(options), std::move(rule));
}

std::shared_ptr<const Verifier::Snapshot> Verifier::snapshot() const {
  std::lock_guard<std::mutex> lock(*snapshot_mutex_);
  return snapshot_;
}

bool Verifier::bootstrapping() const { return snapshot() == nullptr; }

const NeighborIndex* Verifier::model() const {
  auto snap = snapshot();
  return snap ? snap->model.get() : nullptr;
}

std::shared_ptr<const NeighborIndex> Verifier::model_snapshot() const {
  auto snap = snapshot();
  return snap ? snap->model : nullptr;
}

bool Verifier::BootstrapComplete() const {
  const int64_t n = static_cast<int64_t>(base_->size());
  const int64_t need_total = std::max(options_.bootstrap_min_total, options_.k);
  const int64_t need_class = options_.min_per_class();
  return n >= need_total && positives_ >= need_class && n - positives_ >= need_class;
}

std::string Verifier::BootstrapReason(int64_t n, int64_t positives) const {
  const int64_t need_total = std::max(options_.bootstrap_min_total, options_.k);
  const int64_t need_class = options_.min_per_class();
  return "bootstrap: base " + std::to_string(n) + "/" + std::to_string(need_total) +
         ", positives " + std::to_string(positives) + "/" + std::to_string(need_class) +
         ", negatives " + std::to_string(n - positives) + "/" + std::to_string(need_class);
}

Decision Verifier::Decide(const Trace& trace) const {
  try {
    auto features = ExtractFeatures(trace, options_.features);
    if (!features) return Uncertain("error: " + features.error().ToString());
    return DecideFeatures(*features);
  } catch (const std::exception& e) {
    return Uncertain(std::string("error: exception: ") + e.what());
  } catch (...) {
    return Uncertain("error: unknown exception");
  }
}

Decision Verifier::DecideFeatures(std::span<const double> features) const {
  try {
    std::shared_ptr<const Snapshot> snap;
    int64_t base = 0, positives = 0;
    {
      std::lock_guard<std::mutex> lock(*snapshot_mutex_);
      snap = snapshot_;
      base = progress_base_;
      positives = progress_positives_;
    }
    if (!snap) return Uncertain(BootstrapReason(base, positives));
    if (!snap->fit_error.empty()) return Uncertain("error: rule fit: " + snap->fit_error);
    auto neighbors = snap->model->Search(features, options_.k);
    if (!neighbors) return Uncertain("error: " + neighbors.error().ToString());
    Decision d = snap->rule->Decide(std::move(*neighbors));
    if (d.verdict != Verdict::kUncertain && d.verdict != Verdict::kPositive &&
        d.verdict != Verdict::kNegative) {
      return Uncertain("error: rule returned an invalid verdict");
    }
    return d;
  } catch (const std::exception& e) {
    return Uncertain(std::string("error: exception: ") + e.what());
  } catch (...) {
    return Uncertain("error: unknown exception");
  }
}

Status Verifier::Record(const Outcome& outcome) {
  const std::string where = "record trial " + std::to_string(outcome.trial_id) + ": ";
  const bool uncertain = outcome.decision.verdict == Verdict::kUncertain;
  const bool was_bootstrapping = bootstrapping();
  // Validate everything first: no state changes on error.
  if (uncertain) {
    if (!outcome.verified) {
      return InvalidArgument(where + "an uncertain decision needs a verified label");
    }
    if (outcome.features.empty()) return InvalidArgument(where + "a verified trial needs features");
    if (base_->size() > 0 && outcome.features.size() != base_->dim()) {
      return InvalidArgument(where + "features have " + std::to_string(outcome.features.size()) +
                             " values, the base set " + std::to_string(base_->dim()));
    }
    for (size_t i = 0; i < outcome.features.size(); ++i) {
      if (!std::isfinite(outcome.features[i])) {
        return InvalidArgument(where + "feature " + std::to_string(i) + " is not finite (" +
                               std::to_string(outcome.features[i]) + ")");
      }
    }
  } else {
    if (outcome.verified) {
      return InvalidArgument(where + "a decided instance (" +
                             std::string(VerdictName(outcome.decision.verdict)) +
                             ") carries no verified label; pass an audit label as truth");
    }
    if (was_bootstrapping) {
      return InvalidArgument(where + "a decided verdict (" +
                             std::string(VerdictName(outcome.decision.verdict)) +
                             ") cannot be recorded before the model is fitted");
    }
  }

  if (uncertain) {
    if (base_->size() == 0)
      base_ = std::make_shared<NeighborIndex>(options_.metric, outcome.features.size());
    if (auto s = base_->Add(outcome.trial_id, outcome.features, outcome.verified->label); !s) {
      return InvalidArgument(where + s.error().message);
    }
    if (outcome.verified->label == Label::kPositive) ++positives_;
    std::lock_guard<std::mutex> lock(*snapshot_mutex_);
    progress_base_ = static_cast<int64_t>(base_->size());
    progress_positives_ = positives_;
  }

  ++counters_.processed;
  std::optional<Label> truth = outcome.truth;
  if (uncertain) {
    if (!truth) truth = outcome.verified->label;
    if (was_bootstrapping) {
      ++counters_.bootstrap_verifications;
    } else {
      ++counters_.uncertain_verifications;
    }
    counters_.base_size = static_cast<int64_t>(base_->size());
  } else {
    ++counters_.decided;
    if (truth) {
      const bool said_pos = outcome.decision.verdict == Verdict::kPositive;
      const bool is_pos = *truth == Label::kPositive;
      if (said_pos && is_pos) ++counters_.tp;
      if (said_pos && !is_pos) ++counters_.fp;
      if (!said_pos && !is_pos) ++counters_.tn;
      if (!said_pos && is_pos) ++counters_.fn;
    }
  }
  WindowEntry entry{uncertain, std::nullopt, truth};
  if (!uncertain) entry.decided = outcome.decision.verdict;
  window_.push_back(entry);
  while (window_.size() > static_cast<size_t>(options_.window)) window_.pop_front();

  if (was_bootstrapping) {
    if (BootstrapComplete()) Refit();
  } else if (options_.refit == RefitPolicy::kImmediate) {
    if (uncertain) Refit();
  } else {
    if (++since_refit_ >= options_.refit_every) Refit();
  }
  return {};
}

void Verifier::Refit() {
  auto snap = std::make_shared<Snapshot>();
  // A snapshot shares the base's append-only blocks: O(base / block), not a copy of the rows.
  // Later Add()s to the base write only rows past the snapshot's size, so Decide() threads may
  // search it while Record() keeps adding (see neighbors.h).
  snap->model = std::make_shared<const NeighborIndex>(base_->Snapshot());
  snap->rule = rule_;
  try {
    if (auto fitted = rule_->Fit(*snap->model, options_.k)) snap->rule = std::move(fitted);
  } catch (const std::exception& e) {
    snap->fit_error = e.what();
  } catch (...) {
    snap->fit_error = "unknown exception";
  }
  {
    std::lock_guard<std::mutex> lock(*snapshot_mutex_);
    snapshot_ = std::move(snap);
  }
  since_refit_ = 0;
  ++counters_.refits;
}

WindowStats Verifier::window() const {
  WindowStats w;
  w.size = static_cast<int64_t>(window_.size());
  int64_t tp = 0, fp = 0, fn = 0, verified = 0;
  for (const WindowEntry& e : window_) {
    if (e.verified) {
      ++verified;
      continue;
    }
    if (!e.decided || !e.truth) continue;
    const bool said_pos = *e.decided == Verdict::kPositive;
    const bool is_pos = *e.truth == Label::kPositive;
    if (said_pos && is_pos) ++tp;
    if (said_pos && !is_pos) ++fp;
    if (!said_pos && is_pos) ++fn;
  }
  w.precision = Ratio(tp, tp + fp);
  w.recall = Ratio(tp, tp + fn);
  w.uncertain_share = Ratio(verified, w.size);
  w.mean_cycle_time_s = w.size > 0 ? options_.cycle_time_s - options_.verification_time_s *
                                                                 Ratio(w.size - verified, w.size)
                                   : kNaN;
  return w;
}

Result<Decision> ProcessOne(Verifier& verifier, VerificationOracle& oracle, int64_t trial_id,
                            const Trace& trace, std::optional<Label> truth) {
  auto features = ExtractFeatures(trace, verifier.options().features);
  if (!features) return std::unexpected(features.error());
  Outcome outcome;
  outcome.trial_id = trial_id;
  outcome.decision = verifier.DecideFeatures(*features);
  outcome.truth = truth;
  if (outcome.decision.verdict == Verdict::kUncertain) {
    Result<VerifiedLabel> verified = Internal("oracle did not run");
    try {
      verified = oracle.Verify(trial_id, trace);
    } catch (const std::exception& e) {
      return Internal("verification of trial " + std::to_string(trial_id) + " threw: " + e.what());
    }
    if (!verified) return std::unexpected(verified.error());
    outcome.verified = *verified;
    outcome.features = std::move(*features);
  }
  if (auto s = verifier.Record(outcome); !s) return std::unexpected(s.error());
  return outcome.decision;
}

}  // namespace forceverify
