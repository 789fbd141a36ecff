// The durable trial store: one SQLite file (e.g. cell.db) holding, per task, every processed
// insertion in order with its raw samples, the decision made at the time and the verified
// label with its provenance. A verifier restarted on the store replays it (RebuildVerifier)
// and makes exactly the decisions it would have made without the restart.
//
// Durability: journal_mode=WAL, synchronous=FULL. Every mutating call is one transaction;
// it returns only after COMMIT returned, so an acknowledged write survives a crash (SIGKILL,
// power loss within what the disk's fsync promises). StoreOpenOptions::fast_trial_inserts
// relaxes this for unlabelled trial rows only (never for labels).
//
// Safety: a file that is not a forceverify store (a foreign SQLite database: other
// application_id, or any other file) is refused with kCorruption "not a forceverify store",
// a damaged one with kCorruption naming SQLite's complaint; neither is ever written to.
// A store written by a newer forceverify (user_version > kSchemaVersion) is refused too.
//
// Thread safety: a TrialStore owns one SQLite connection guarded by an internal mutex, so
// one object may be shared by threads (calls are serialised). For parallel reads open one
// TrialStore per thread or process: WAL lets readers run beside one writer; a writer that
// finds the database locked waits up to busy_timeout_ms, then fails with kUnavailable.
//
// Persisted enums are stored by name (AxisName, LabelName, VerdictName, LabelSourceName).
// The schema is documented in docs/STORE.md.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "forceverify/decision.h"
#include "forceverify/signal.h"
#include "forceverify/status.h"
#include "forceverify/trace.h"
#include "forceverify/verifier.h"

namespace forceverify {

// PRAGMA application_id of every forceverify store ("FVst").
inline constexpr int32_t kStoreApplicationId = 0x46567374;
// PRAGMA user_version written by this build. Older stores are migrated on Open (unless
// read_only, then kUnavailable asks for a read-write open first).
inline constexpr int kStoreSchemaVersion = 2;

struct StoreOpenOptions {
  bool create_if_missing = true;  // a missing or zero-length file becomes an empty store
  int busy_timeout_ms = 5000;     // wait for a lock held by another connection, >= 0
  bool read_only = false;         // SQLITE_OPEN_READONLY: every mutating call fails
  bool check_integrity = false;   // run PRAGMA quick_check on open (O(file size))
  // Trial inserts (InsertTrial, unlabelled rows) commit with synchronous=NORMAL instead of
  // FULL: still atomic and durable against a crash of the process (SIGKILL), but a power loss
  // may lose the newest unlabelled trials. Label commits always stay FULL, and a FULL commit
  // makes every earlier row durable too, so a durable label never refers to a lost trial.
  // For the cell service, where an fsync per submitted trial would dominate the latency.
  bool fast_trial_inserts = false;
};

// Wall-clock time stamps are Unix epoch milliseconds (UTC).
int64_t NowUnixMs();

struct TaskInfo {
  int64_t id = 0;
  std::string name;            // unique in the store, e.g. "peg-12mm/fixture-a"
  std::string feature_params;  // FeatureParams::ToString() the task's decisions use
  int64_t created_unix_ms = 0;
};

// The model's decision at the time, as persisted (the neighbours are not stored).
struct StoredDecision {
  Verdict verdict = Verdict::kUncertain;
  int positive_votes = 0;
  int k = 0;
  int64_t base_size = 0;  // verified trials in the base set when it was made
  std::string reason;     // Decision::reason

  // The Decision as Verifier::Record needs it (no neighbours).
  Decision ToDecision() const;
  static StoredDecision From(const Decision& decision, int64_t base_size);
};

struct StoredLabel {
  Label label = Label::kNegative;
  LabelSource source = LabelSource::kHeightCheck;
  int64_t time_unix_ms = 0;
  std::string note;
};

// One row of the append-only label_audit table: every label set or changed.
struct LabelAuditEntry {
  int64_t id = 0;
  int64_t trial_id = 0;
  std::optional<Label> old_label;  // empty for the first label
  Label new_label = Label::kNegative;
  LabelSource source = LabelSource::kHeightCheck;
  int64_t time_unix_ms = 0;
  std::string note;
};

struct StoredTrial {
  int64_t id = 0;        // store-wide trial id (SQLite rowid), > 0
  int64_t task_id = 0;
  int64_t seq = 0;       // 0-based position of the trial in its task's processing order
  Trace trace;           // every recorded channel, bit-exact, with rate, start time and id
  std::string feature_params;  // FeatureParams::ToString() at the time of the decision
  std::optional<StoredDecision> decision;  // empty for imported trials (never decided)
  std::optional<StoredLabel> label;        // the current verified label, if any
  std::optional<Label> truth;              // ground truth for metrics when known (simulation)
  int64_t created_unix_ms = 0;
};

// A trial without its samples (listings, dashboards).
struct StoredTrialSummary {
  int64_t id = 0;
  int64_t task_id = 0;
  int64_t seq = 0;
  std::string trace_id;
  int64_t num_samples = 0;
  double sample_rate_hz = 0;
  std::optional<StoredDecision> decision;
  std::optional<StoredLabel> label;
  int64_t created_unix_ms = 0;
};

struct TaskStats {
  TaskInfo task;
  int64_t trials = 0;
  int64_t labelled = 0;
  std::map<std::string, int64_t> by_label_source;  // LabelSourceName -> trials
  std::map<std::string, int64_t> by_verdict;       // VerdictName, or "none" (imported)
  std::map<std::string, int64_t> by_label;         // LabelName -> trials
};

struct StoreStats {
  int schema_version = 0;
  int64_t trials = 0;
  int64_t labels = 0;
  int64_t audit_rows = 0;
  std::vector<TaskStats> tasks;  // ordered by task id
};

// What InsertTrial stores besides the trace.
struct TrialRecord {
  std::optional<StoredDecision> decision;  // what the verifier decided (empty: imported)
  std::optional<StoredLabel> label;        // a verified label known at insert time
  std::optional<Label> truth;              // ground truth for metrics, when known
  std::string feature_params;              // empty: the task's feature_params
};

class TrialStore {
 public:
  // Opens (creating and migrating when needed) the store at `path`. kCorruption for a
  // foreign or damaged file, kNotFound when missing and !create_if_missing, kUnavailable
  // when locked beyond busy_timeout_ms, kIOError when the file cannot be opened.
  static Result<TrialStore> Open(const std::filesystem::path& path,
                                 const StoreOpenOptions& options = {});

  TrialStore(TrialStore&&) noexcept;
  TrialStore& operator=(TrialStore&&) noexcept;
  ~TrialStore();

  const std::filesystem::path& path() const;
  int schema_version() const;  // kStoreSchemaVersion after a read-write Open

  // --- tasks ---
  // The id of task `name`, created with `features` if missing. kConflict when it exists
  // with other feature params (recompute with ...SetTaskFeatures, not silently).
  Result<int64_t> EnsureTask(std::string_view name, const FeatureParams& features);
  Result<TaskInfo> GetTask(std::string_view name);  // kNotFound naming the task
  Result<TaskInfo> GetTask(int64_t task_id);
  Result<std::vector<TaskInfo>> ListTasks();
  // Changes the params the task's future decisions use (trials keep theirs).
  Status SetTaskFeatures(int64_t task_id, const FeatureParams& features);

  // --- trials ---
  // Appends a processed (or imported) trial to its task's order, with the label if given
  // (source/time recorded, one audit row). Durable on return. The new trial id.
  Result<int64_t> InsertTrial(int64_t task_id, const Trace& trace, const TrialRecord& record);
  // Appends many trials in ONE transaction: all or none. The new ids, in order.
  Result<std::vector<int64_t>> InsertTrials(int64_t task_id, std::span<const Trial> trials,
                                            LabelSource source, std::string_view note = "");
  // Appends traces[i] with records[i] for every i in ONE transaction: all or none
  // (InvalidArgument when the spans differ in length). The new ids, in order.
  Result<std::vector<int64_t>> InsertTrialRecords(int64_t task_id, std::span<const Trace> traces,
                                                  std::span<const TrialRecord> records);

  Result<StoredTrial> GetTrial(int64_t trial_id);  // kNotFound naming the id
  // Trials of a task in processing order, [offset, offset + limit); limit < 0 = all.
  Result<std::vector<StoredTrialSummary>> ListTrials(int64_t task_id, int64_t offset = 0,
                                                     int64_t limit = -1);
  // Streams a task's trials in processing order with their samples; stops at the first
  // error the callback returns (and returns it). Reads one snapshot; the callback must not
  // call this TrialStore (its mutex is held).
  Status ForEachTrial(int64_t task_id, const std::function<Status(const StoredTrial&)>& fn);
  Result<int64_t> CountTrials(int64_t task_id);

  // --- labels ---
  // Sets the verified label of an unlabelled trial; durable (fsync'd commit) on return.
  // Idempotent when the same label is recorded again (no new row). kConflict when the trial
  // already has a different label: use CorrectLabel. kNotFound for an unknown trial.
  Status RecordLabel(int64_t trial_id, Label label, LabelSource source, int64_t time_unix_ms,
                     std::string_view note = "");
  // Replaces a label explicitly; the old one stays in label_audit. `note` says why
  // (required, InvalidArgument when empty).
  Status CorrectLabel(int64_t trial_id, Label label, LabelSource source, int64_t time_unix_ms,
                      std::string_view note);
  Result<std::vector<LabelAuditEntry>> LabelHistory(int64_t trial_id);

  Result<StoreStats> Stats();
  // PRAGMA integrity_check: "ok" or SQLite's report.
  Result<std::string> IntegrityCheck();

  // --- restart ---
  // A verifier built by replaying the task's trials in order through Verifier::Record:
  // decided trials with their stored decision (truth: stored truth, else label), uncertain
  // and imported trials as verified with their current label; features are recomputed from
  // the raw samples of verified trials with options.features. Trials without a label that were uncertain
  // (verification pending: never Record()ed) or never decided (unlabelled imports) are
  // skipped and counted in `info`. kInvalidArgument naming the trial when its features
  // cannot be computed or Record refuses it. A label that arrives for a pending trial after
  // later trials were processed is replayed at the trial's position (documented in STORE.md).
  struct RebuildInfo {
    int64_t replayed = 0;
    int64_t skipped_pending = 0;     // uncertain, no label yet
    int64_t skipped_unlabelled = 0;  // imported without label
    int64_t next_seq = 0;            // seq the next inserted trial of the task gets
  };
  Result<Verifier> RebuildVerifier(int64_t task_id, const VerifierOptions& options,
                                   RebuildInfo* info = nullptr);

 private:
  struct Impl;
  explicit TrialStore(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace forceverify
