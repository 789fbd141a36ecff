#include "forceverify/store_replay.h"

#include <fmt/format.h>

#include "forceverify/signal.h"

namespace forceverify {

Result<StoredOnlineResult> RunOnlineWithStore(TrialStore& store, std::span<const Trial> stream,
                                              VerificationOracle& oracle,
                                              const StoredOnlineOptions& options) {
  if (auto s = options.verifier.Validate(); !s) return std::unexpected(s.error());
  StoredOnlineResult result;
  auto task_id = store.EnsureTask(options.task, options.verifier.features);
  if (!task_id) return std::unexpected(task_id.error());
  result.task_id = *task_id;

  auto stored = store.ListTrials(*task_id);
  if (!stored) return std::unexpected(stored.error());
  if (stored->size() > stream.size()) {
    return Conflict(fmt::format("{}: task '{}' holds {} trials, more than the stream's {}: "
                                "not a resume of this stream",
                                store.path().string(), options.task, stored->size(),
                                stream.size()));
  }
  for (size_t i = 0; i < stored->size(); ++i) {
    if ((*stored)[i].trace_id != stream[i].trace.id) {
      return Conflict(fmt::format("{}: task '{}' position {} holds trial '{}', the stream has "
                                  "'{}': not a resume of this stream",
                                  store.path().string(), options.task, i, (*stored)[i].trace_id,
                                  stream[i].trace.id));
    }
  }

  auto verifier = store.RebuildVerifier(*task_id, options.verifier, &result.rebuild);
  if (!verifier) return std::unexpected(verifier.error());

  const size_t begin = stored->size();
  size_t end = stream.size();
  if (options.max_new >= 0) end = std::min(end, begin + static_cast<size_t>(options.max_new));
  result.resumed_at = static_cast<int64_t>(begin);
  for (size_t i = begin; i < end; ++i) {
    const Trial& trial = stream[i];
    auto features = ExtractFeatures(trial.trace, options.verifier.features);
    if (!features) return std::unexpected(features.error());
    Outcome outcome;
    outcome.decision = verifier->DecideFeatures(*features);
    outcome.truth = trial.label;
    TrialRecord record;
    record.decision = StoredDecision::From(outcome.decision, verifier->counters().base_size);
    record.truth = trial.label;
    record.feature_params = options.verifier.features.ToString();
    if (outcome.decision.verdict == Verdict::kUncertain) {
      auto verified = oracle.Verify(static_cast<int64_t>(i), trial.trace);
      if (!verified) return std::unexpected(verified.error());
      outcome.verified = *verified;
      outcome.features = std::move(*features);
      record.label = StoredLabel{verified->label, verified->source, NowUnixMs(), ""};
    }
    auto id = store.InsertTrial(*task_id, trial.trace, record);  // durable before going on
    if (!id) return std::unexpected(id.error());
    outcome.trial_id = *id;
    if (auto s = verifier->Record(outcome); !s) return std::unexpected(s.error());
    result.decisions.push_back(outcome.decision);
    result.trial_ids.push_back(*id);
    ++result.processed_now;
  }
  result.counters = verifier->counters();
  return result;
}

}  // namespace forceverify
