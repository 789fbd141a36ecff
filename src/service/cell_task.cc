#include "service/cell_task.h"

#include <algorithm>
#include <cmath>
#include <exception>
#include <limits>

#include <fmt/format.h>

#include "forceverify/signal.h"

namespace forceverify::service {
namespace {

using nlohmann::json;

json NumberOrNull(double x) { return std::isfinite(x) ? json(x) : json(nullptr); }

void Count(Verdict verdict, Label truth, int64_t* tp, int64_t* fp, int64_t* tn, int64_t* fn) {
  if (verdict == Verdict::kPositive) {
    ++*(truth == Label::kPositive ? tp : fp);
  } else if (verdict == Verdict::kNegative) {
    ++*(truth == Label::kNegative ? tn : fn);
  }
}

}  // namespace

CellTask::CellTask(TaskConfig config, TrialStore* store, int recent_trials, Logger log)
    : config_(std::move(config)), store_(store), recent_trials_(recent_trials), log_(std::move(log)) {}

Result<std::unique_ptr<CellTask>> CellTask::Open(const TaskConfig& config, TrialStore* store,
                                                 int recent_trials, Logger log) {
  std::unique_ptr<CellTask> task(new CellTask(config, store, recent_trials, std::move(log)));
  auto verifier = Verifier::Create(config.verifier);
  if (!verifier) {
    return InvalidArgument(fmt::format("task '{}': {}", config.name, verifier.error().message));
  }
  task->verifier_.emplace(std::move(*verifier));
  auto task_id = store->EnsureTask(config.name, config.verifier.features);
  if (!task_id) {
    return MakeError(task_id.error().code,
                     fmt::format("task '{}' in {}: {}", config.name, store->path().string(),
                                 task_id.error().message));
  }
  task->task_id_ = *task_id;
  task->expected_samples_ = config.num_samples;

  // Replay. Each event is one Record() call, ordered by the time it happened live.
  struct Event {
    int64_t time_ms, seq;
    Outcome outcome;
  };
  std::vector<Event> events;
  std::vector<Recent> recent_all;
  Status replay = store->ForEachTrial(*task_id, [&](const StoredTrial& st) -> Status {
    const int64_t n = static_cast<int64_t>(st.trace.num_samples());
    if (task->expected_samples_ == 0) task->expected_samples_ = n;
    auto features = ExtractFeatures(st.trace, config.verifier.features);
    if (!features) {
      return InvalidArgument(fmt::format("task '{}': stored trial {}: {}", config.name, st.id,
                                         features.error().message));
    }
    TrialState state;
    state.verdict = st.decision ? st.decision->verdict : Verdict::kUncertain;
    state.label = st.label;
    std::optional<Label> truth = st.truth;
    if (!truth && st.label) truth = st.label->label;
    Outcome outcome;
    outcome.trial_id = st.id;
    outcome.features = *features;
    outcome.truth = truth;
    Decision decision;
    if (st.decision) {
      decision = st.decision->ToDecision();
    } else {
      decision.verdict = Verdict::kUncertain;
      decision.reason = "imported";
    }
    outcome.decision = decision;
    ++task->submitted_;
    if (decision.verdict == Verdict::kUncertain) {
      ++task->uncertain_;
      if (st.label) {
        ++task->labels_;
        outcome.verified = VerifiedLabel{st.label->label, st.label->source};
        events.push_back({st.label->time_unix_ms, st.seq, std::move(outcome)});
      } else if (st.decision) {
        task->pending_[st.id] = Pending{*features, decision};
      }
    } else {
      ++task->decided_;
      ++*(decision.verdict == Verdict::kPositive ? &task->positive_verdicts_ : &task->negative_verdicts_);
      if (st.label) {
        ++task->labels_;
        ++task->audit_labels_;
        Count(decision.verdict, st.label->label, &task->tp_, &task->fp_, &task->tn_, &task->fn_);
      }
      events.push_back({st.created_unix_ms, st.seq, std::move(outcome)});
    }
    task->trials_[st.id] = std::move(state);
    Recent r;
    r.id = st.id;
    r.verdict = decision.verdict;
    r.positive_votes = decision.positive_votes;
    r.k = decision.k;
    r.truth = truth;
    r.preview = std::move(*features);
    r.time_unix_ms = st.created_unix_ms;
    r.reason = decision.reason;
    recent_all.push_back(std::move(r));
    const size_t keep = static_cast<size_t>(recent_trials + config.verifier.window);
    if (recent_all.size() > 2 * keep) recent_all.erase(recent_all.begin(), recent_all.end() - keep);
    return {};
  });
  if (!replay) return std::unexpected(replay.error());
  std::stable_sort(events.begin(), events.end(), [](const Event& a, const Event& b) {
    return a.time_ms != b.time_ms ? a.time_ms < b.time_ms : a.seq < b.seq;
  });
  for (const Event& e : events) {
    if (auto s = task->verifier_->Record(e.outcome); !s) {
      return InvalidArgument(fmt::format("task '{}': replaying stored trial {}: {}", config.name,
                                         e.outcome.trial_id, s.error().message));
    }
  }
  task->base_size_ = task->verifier_->counters().base_size;
  for (auto& r : recent_all) task->Remember(std::move(r));
  return task;
}

void CellTask::Remember(Recent entry) {
  recent_.push_back(std::move(entry));
  const size_t keep = static_cast<size_t>(recent_trials_ + config_.verifier.window);
  while (recent_.size() > keep) recent_.pop_front();
}

bool CellTask::Owns(int64_t trial_id) const {
  std::lock_guard lock(state_mu_);
  return trials_.contains(trial_id);
}

Result<SubmitResult> CellTask::Submit(Trace trace) {
  const int64_t n = static_cast<int64_t>(trace.num_samples());
  int64_t expected = expected_samples_.load();
  if (expected == 0) {
    // The first trace fixes the task's length; a concurrent first trace of another length loses.
    if (!expected_samples_.compare_exchange_strong(expected, n)) {
      if (expected != n) {
        return InvalidArgument(fmt::format("samples: {} samples, but task '{}' takes {}", n, config_.name, expected));
      }
    }
  } else if (n != expected) {
    return InvalidArgument(fmt::format("samples: {} samples, but task '{}' takes {}", n, config_.name, expected));
  }
  auto features = ExtractFeatures(trace, config_.verifier.features);
  if (!features) {
    return InvalidArgument(fmt::format("task '{}': features: {}", config_.name, features.error().message));
  }
  Decision decision;
  int64_t base_size = 0;
  try {
    // Lock-free: decisions may run beside one Record() (verifier.h, thread safety).
    base_size = base_size_.load();
    decision = verifier_->DecideFeatures(*features);
  } catch (const std::exception& e) {
    decision = Decision{};
    decision.verdict = Verdict::kUncertain;
    decision.reason = fmt::format("error: {}", e.what());
  }
  // A decision the rule could not vouch for is never turned into a positive one.
  if (decision.verdict != Verdict::kUncertain && decision.k == 0) {
    decision.verdict = Verdict::kUncertain;
    decision.reason = "error: a verdict without neighbours";
  }
  bool decide_error = decision.reason.starts_with("error");
  TrialRecord record;
  record.decision = StoredDecision::From(decision, base_size);
  auto id = store_->InsertTrial(task_id_, trace, record);
  if (!id) {
    if (log_) log_(fmt::format("task '{}': storing a trial failed: {}", config_.name, id.error().ToString()));
    return MakeError(id.error().code, fmt::format("storing the trial failed (verify this insertion): {}",
                                                  id.error().message));
  }
  if (decision.verdict != Verdict::kUncertain) {
    Outcome outcome;
    outcome.trial_id = *id;
    outcome.features = *features;
    outcome.decision = decision;
    Status s;
    {
      std::lock_guard lock(record_mu_);
      s = verifier_->Record(outcome);
      base_size_ = verifier_->counters().base_size;
    }
    if (!s && log_) log_(fmt::format("task '{}': recording trial {} failed: {}", config_.name, *id, s.error().ToString()));
    std::lock_guard lock(state_mu_);
    if (!s) ++record_errors_;
  }
  {
    std::lock_guard lock(state_mu_);
    ++submitted_;
    if (decide_error) ++decide_errors_;
    if (decision.verdict == Verdict::kUncertain) {
      ++uncertain_;
      pending_[*id] = Pending{*features, decision};
    } else {
      ++decided_;
      ++*(decision.verdict == Verdict::kPositive ? &positive_verdicts_ : &negative_verdicts_);
    }
    trials_[*id] = TrialState{decision.verdict, false, std::nullopt};
    Recent r;
    r.id = *id;
    r.verdict = decision.verdict;
    r.positive_votes = decision.positive_votes;
    r.k = decision.k;
    r.preview = std::move(*features);
    r.time_unix_ms = NowUnixMs();
    r.reason = decision.reason;
    Remember(std::move(r));
  }
  if (decide_error && log_) log_(fmt::format("task '{}': trial {}: {}", config_.name, *id, decision.reason));
  SubmitResult result;
  result.trial_id = *id;
  result.verify_required = decision.verdict == Verdict::kUncertain;
  result.decision = std::move(decision);
  return result;
}

Result<LabelResult> CellTask::SetLabel(int64_t trial_id, const LabelRequest& request) {
  LabelResult result;
  result.trial_id = trial_id;
  {
    std::lock_guard lock(state_mu_);
    auto it = trials_.find(trial_id);
    if (it == trials_.end()) return NotFound(fmt::format("trial {}: not a trial of task '{}'", trial_id, config_.name));
    TrialState& state = it->second;
    result.verdict = state.verdict;
    if (state.label) {
      if (state.label->label == request.label && state.label->source == request.source) {
        result.duplicate = true;
        return result;
      }
      return Conflict(fmt::format("trial {}: already labelled {} ({}); a second label is refused "
                                  "(corrections: forceverify store, with a note)",
                                  trial_id, LabelName(state.label->label), LabelSourceName(state.label->source)));
    }
    if (state.labelling) return Conflict(fmt::format("trial {}: another label for it is being written", trial_id));
    state.labelling = true;
  }
  const int64_t now = NowUnixMs();
  Status stored = store_->RecordLabel(trial_id, request.label, request.source, now, request.note);
  std::optional<Pending> pending;
  {
    std::lock_guard lock(state_mu_);
    TrialState& state = trials_[trial_id];
    state.labelling = false;
    if (!stored) return std::unexpected(stored.error());
    state.label = StoredLabel{request.label, request.source, now, request.note};
    ++labels_;
    if (auto p = pending_.find(trial_id); p != pending_.end()) {
      pending = std::move(p->second);
      pending_.erase(p);
    } else if (state.verdict != Verdict::kUncertain) {
      ++audit_labels_;
      Count(state.verdict, request.label, &tp_, &fp_, &tn_, &fn_);
    }
    for (auto& r : recent_) {
      if (r.id == trial_id) r.truth = request.label;
    }
  }
  if (pending) {
    Outcome outcome;
    outcome.trial_id = trial_id;
    outcome.features = std::move(pending->features);
    outcome.decision = std::move(pending->decision);
    outcome.verified = VerifiedLabel{request.label, request.source};
    outcome.truth = request.label;
    Status s;
    {
      std::lock_guard lock(record_mu_);
      s = verifier_->Record(outcome);
      base_size_ = verifier_->counters().base_size;
    }
    if (!s) {
      if (log_) log_(fmt::format("task '{}': recording label of trial {} failed: {}", config_.name, trial_id, s.error().ToString()));
      std::lock_guard lock(state_mu_);
      ++record_errors_;
    } else {
      result.joined_base = true;
    }
  }
  return result;
}

CellTask::WindowPoint CellTask::WindowAt(size_t end) const {
  const size_t w = static_cast<size_t>(config_.verifier.window);
  const size_t begin = end > w ? end - w : 0;
  int64_t tp = 0, fp = 0, tn = 0, fn = 0, uncertain = 0;
  for (size_t i = begin; i < end; ++i) {
    const Recent& r = recent_[i];
    if (r.verdict == Verdict::kUncertain) {
      ++uncertain;
    } else if (r.truth) {
      Count(r.verdict, *r.truth, &tp, &fp, &tn, &fn);
    }
  }
  WindowPoint p;
  p.size = static_cast<int64_t>(end - begin);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  p.precision = tp + fp > 0 ? static_cast<double>(tp) / static_cast<double>(tp + fp) : nan;
  p.recall = tp + fn > 0 ? static_cast<double>(tp) / static_cast<double>(tp + fn) : nan;
  p.uncertain_share = p.size > 0 ? static_cast<double>(uncertain) / static_cast<double>(p.size) : nan;
  const double skipped_share = p.size > 0 ? 1.0 - p.uncertain_share : 0.0;
  p.cycle_time_s = config_.verifier.cycle_time_s - config_.verifier.verification_time_s * skipped_share;
  return p;
}

json CellTask::Stats(int latest) const {
  json j;
  j["task"] = config_.name;
  Counters vc;
  bool bootstrapping = true;
  {
    std::lock_guard lock(record_mu_);
    vc = verifier_->counters();
    bootstrapping = verifier_->bootstrapping();
  }
  std::lock_guard lock(state_mu_);
  const auto& o = config_.verifier;
  j["counters"] = {
      {"submitted", submitted_},          {"decided", decided_},
      {"uncertain", uncertain_},          {"positive_verdicts", positive_verdicts_},
      {"negative_verdicts", negative_verdicts_},
      {"pending_verification", static_cast<int64_t>(pending_.size())},
      {"labels", labels_},                {"audit_labels", audit_labels_},
      {"decide_errors", decide_errors_},  {"record_errors", record_errors_},
      {"processed", vc.processed},        {"base_size", vc.base_size},
      {"refits", vc.refits},              {"bootstrapping", bootstrapping},
      {"tp", tp_}, {"fp", fp_}, {"tn", tn_}, {"fn", fn_},
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  j["precision"] = NumberOrNull(tp_ + fp_ > 0 ? static_cast<double>(tp_) / static_cast<double>(tp_ + fp_) : nan);
  j["recall"] = NumberOrNull(tp_ + fn_ > 0 ? static_cast<double>(tp_) / static_cast<double>(tp_ + fn_) : nan);
  j["verifications_skipped"] = decided_;
  j["seconds_saved"] = static_cast<double>(decided_) * o.verification_time_s;
  WindowPoint now = WindowAt(recent_.size());
  j["window"] = {{"length", o.window},
                 {"size", now.size},
                 {"precision", NumberOrNull(now.precision)},
                 {"recall", NumberOrNull(now.recall)},
                 {"uncertain_share", NumberOrNull(now.uncertain_share)},
                 {"mean_cycle_time_s", NumberOrNull(now.cycle_time_s)}};
  json series = {{"trial_id", json::array()}, {"precision", json::array()}, {"recall", json::array()},
                 {"uncertain_share", json::array()}, {"cycle_time_s", json::array()}};
  const size_t first = recent_.size() > static_cast<size_t>(recent_trials_) ? recent_.size() - recent_trials_ : 0;
  for (size_t end = first + 1; end <= recent_.size(); ++end) {
    WindowPoint p = WindowAt(end);
    series["trial_id"].push_back(recent_[end - 1].id);
    series["precision"].push_back(NumberOrNull(p.precision));
    series["recall"].push_back(NumberOrNull(p.recall));
    series["uncertain_share"].push_back(NumberOrNull(p.uncertain_share));
    series["cycle_time_s"].push_back(NumberOrNull(p.cycle_time_s));
  }
  j["series"] = std::move(series);
  json last = json::array();
  for (size_t i = recent_.size(); i > 0 && last.size() < static_cast<size_t>(latest); --i) {
    const Recent& r = recent_[i - 1];
    json e = {{"trial_id", r.id}, {"verdict", VerdictName(r.verdict)}, {"positive_votes", r.positive_votes},
              {"k", r.k}, {"reason", r.reason}, {"time_unix_ms", r.time_unix_ms}, {"features", r.preview}};
    e["label"] = r.truth ? json(LabelName(*r.truth)) : json(nullptr);
    last.push_back(std::move(e));
  }
  j["latest"] = std::move(last);
  j["config"] = {{"sample_rate_hz", config_.sample_rate_hz}, {"num_samples", expected_samples_.load()},
                 {"features", o.features.ToString()}, {"k", o.k}, {"metric", o.metric.ToString()},
                 {"rule", o.rule}, {"window", o.window}, {"cycle_time_s", o.cycle_time_s},
                 {"verification_time_s", o.verification_time_s}};
  return j;
}

void CellTask::CollectMetrics(std::map<std::string, std::string>* families) const {
  json s = Stats(0);
  const std::string& t = config_.name;
  const auto& c = s["counters"];
  auto line = [&](std::string_view name, std::string_view labels, const json& v) {
    std::string value = v.is_null() ? "NaN" : v.dump();
    if (v.is_boolean()) value = v.get<bool>() ? "1" : "0";
    (*families)[std::string(name)] += fmt::format("{}{{task=\"{}\"{}}} {}\n", name, t, labels, value);
  };
  line("forceverify_trials_total", ",verdict=\"positive\"", c["positive_verdicts"]);
  line("forceverify_trials_total", ",verdict=\"negative\"", c["negative_verdicts"]);
  line("forceverify_trials_total", ",verdict=\"uncertain\"", c["uncertain"]);
  line("forceverify_labels_total", "", c["labels"]);
  line("forceverify_pending_verifications", "", c["pending_verification"]);
  line("forceverify_base_size", "", c["base_size"]);
  line("forceverify_refits_total", "", c["refits"]);
  line("forceverify_decide_errors_total", "", c["decide_errors"]);
  line("forceverify_bootstrapping", "", c["bootstrapping"]);
  line("forceverify_verifications_skipped_total", "", s["verifications_skipped"]);
  line("forceverify_seconds_saved_total", "", s["seconds_saved"]);
  line("forceverify_window_precision", "", s["window"]["precision"]);
  line("forceverify_window_recall", "", s["window"]["recall"]);
  line("forceverify_window_uncertain_share", "", s["window"]["uncertain_share"]);
  line("forceverify_window_cycle_time_seconds", "", s["window"]["mean_cycle_time_s"]);
}

}  // namespace forceverify::service
