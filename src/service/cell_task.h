// One served task: its Verifier, its trials' in-memory state and its share of the store
// (private to the service).
#pragma once

#include <atomic>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <shared_mutex>
#include <string>
#include <unordered_map>
#include <vector>

#include <nlohmann/json.hpp>

#include "forceverify/service.h"
#include "forceverify/store.h"
#include "forceverify/verifier.h"
#include "service/request.h"

namespace forceverify::service {

struct SubmitResult {
  int64_t trial_id = 0;
  Decision decision;
  bool verify_required = true;
};

struct LabelResult {
  int64_t trial_id = 0;
  bool duplicate = false;    // the same label was already recorded (idempotent retry)
  bool joined_base = false;  // the trial was awaiting verification and joined the base set
  Verdict verdict = Verdict::kUncertain;
};

// Thread safety: every public member may be called concurrently.
class CellTask {
 public:
  using Logger = std::function<void(std::string_view)>;

  // Creates (or finds) the task in `store` and replays its stored trials: decided trials and
  // labelled uncertain ones go through Verifier::Record in the order they were recorded
  // (decided: at submission; uncertain: at labelling), unlabelled uncertain ones await a label.
  static Result<std::unique_ptr<CellTask>> Open(const TaskConfig& config, TrialStore* store,
                                                int recent_trials, Logger log);

  const TaskConfig& config() const { return config_; }
  int64_t task_id() const { return task_id_; }
  // The length every trace must have (0 until the first trial fixes it).
  int64_t expected_samples() const { return expected_samples_.load(); }

  // Decides `trace` (already validated by ParseSubmitBody), stores it, records decided
  // trials. Errors: InvalidArgument (length, features), the store's error (nothing decided).
  Result<SubmitResult> Submit(Trace trace);

  // Records the verified label of trial `trial_id`. NotFound when the trial is not this
  // task's; Conflict for a different second label.
  Result<LabelResult> SetLabel(int64_t trial_id, const LabelRequest& request);
  bool Owns(int64_t trial_id) const;

  // Counters, sliding-window metrics, chart series and the latest trials (GET .../stats).
  nlohmann::json Stats(int latest = 12) const;
  // Prometheus samples of this task, appended per metric family name (so the service can
  // print each family's samples of every task together, as the text format requires).
  void CollectMetrics(std::map<std::string, std::string>* families) const;

 private:
  struct TrialState {
    Verdict verdict = Verdict::kUncertain;
    bool labelling = false;
    std::optional<StoredLabel> label;
  };
  struct Pending {
    std::vector<double> features;
    Decision decision;
  };
  struct Recent {
    int64_t id = 0;
    Verdict verdict = Verdict::kUncertain;
    int positive_votes = 0;
    int k = 0;
    std::optional<Label> truth;
    std::vector<double> preview;  // the trace's features (the processed fz curve)
    int64_t time_unix_ms = 0;
    std::string reason;
  };
  struct WindowPoint {
    int64_t size = 0;
    double precision = 0, recall = 0, uncertain_share = 0, cycle_time_s = 0;
  };

  CellTask(TaskConfig config, TrialStore* store, int recent_trials, Logger log);
  WindowPoint WindowAt(size_t end) const;  // over recent_[end - window, end); state_mu_ held
  void Remember(Recent entry);              // state_mu_ held

  TaskConfig config_;
  TrialStore* store_;
  int recent_trials_;
  Logger log_;
  int64_t task_id_ = 0;
  std::atomic<int64_t> expected_samples_{0};

  // Decisions run without a lock beside one Record() (verifier.h); record_mu_ serialises
  // Record() and the reads of counters()/bootstrapping().
  mutable std::mutex record_mu_;
  std::optional<Verifier> verifier_;
  std::atomic<int64_t> base_size_{0};  // counters().base_size after the last Record()

  mutable std::mutex state_mu_;
  std::unordered_map<int64_t, TrialState> trials_;
  std::unordered_map<int64_t, Pending> pending_;
  std::deque<Recent> recent_;
  int64_t submitted_ = 0, decided_ = 0, uncertain_ = 0, positive_verdicts_ = 0, negative_verdicts_ = 0;
  int64_t labels_ = 0, audit_labels_ = 0, decide_errors_ = 0, record_errors_ = 0;
  int64_t tp_ = 0, fp_ = 0, tn_ = 0, fn_ = 0;  // audited decided trials
};

}  // namespace forceverify::service
