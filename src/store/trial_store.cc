#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <mutex>
#include <set>
#include <system_error>

#include <fmt/format.h>

#include "forceverify/store.h"
#include "store/schema.h"
#include "store/sqlite.h"

namespace forceverify {

using store::Connection;
using store::Statement;
using store::Transaction;

int64_t NowUnixMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

Decision StoredDecision::ToDecision() const {
  Decision d;
  d.verdict = verdict;
  d.positive_votes = positive_votes;
  d.k = k;
  d.reason = reason;
  return d;
}

StoredDecision StoredDecision::From(const Decision& decision, int64_t base_size) {
  StoredDecision s;
  s.verdict = decision.verdict;
  s.positive_votes = decision.positive_votes;
  s.k = decision.k;
  s.base_size = base_size;
  s.reason = decision.reason;
  return s;
}

#define FV_TRY(expr)                                    \
  do {                                                  \
    auto fv_try_status_ = (expr);                       \
    if (!fv_try_status_) return std::unexpected(fv_try_status_.error()); \
  } while (0)

struct TrialStore::Impl {
  std::filesystem::path path;
  StoreOpenOptions options;
  int schema_version = 0;
  std::mutex mu;
  Connection c;

  Result<Statement*> Prep(const std::string& sql) { return c.Prepare(sql); }
  std::string Where() const { return path.string(); }

  Status CheckWritable() const {
    if (options.read_only) {
      return MakeError(ErrorCode::kIOError, fmt::format("{}: store opened read-only", Where()));
    }
    return {};
  }

  Result<TaskInfo> ReadTask(Statement* st) {
    auto row = st->Step();
    if (!row) return std::unexpected(row.error());
    if (!*row) return NotFound("");
    TaskInfo t;
    t.id = st->Int(0);
    t.name = st->Text(1);
    t.feature_params = st->Text(2);
    t.created_unix_ms = st->Int(3);
    return t;
  }

  Result<TaskInfo> TaskById(int64_t id) {
    auto st = Prep("SELECT id, name, feature_params, created_unix_ms FROM tasks WHERE id = ?");
    if (!st) return std::unexpected(st.error());
    (*st)->Bind(1, id);
    auto t = ReadTask(*st);
    (*st)->Reset();
    if (!t && t.error().code == ErrorCode::kNotFound) {
      return NotFound(fmt::format("{}: no task with id {}", Where(), id));
    }
    return t;
  }

  // NotFound naming the store when no trial has id `trial_id`.
  Status CheckTrialExists(int64_t trial_id) {
    auto exists = Prep("SELECT 1 FROM trials WHERE id = ?");
    if (!exists) return std::unexpected(exists.error());
    (*exists)->Bind(1, trial_id);
    auto row = (*exists)->Step();
    if (!row) return std::unexpected(row.error());
    (*exists)->Reset();
    if (!*row) return NotFound(fmt::format("{}: no trial with id {}", Where(), trial_id));
    return {};
  }

  Result<std::optional<StoredLabel>> CurrentLabel(int64_t trial_id) {
    auto st = Prep("SELECT label, source, time_unix_ms, note FROM labels WHERE trial_id = ?");
    if (!st) return std::unexpected(st.error());
    (*st)->Bind(1, trial_id);
    auto row = (*st)->Step();
    if (!row) return std::unexpected(row.error());
    if (!*row) return std::optional<StoredLabel>();
    auto l = ParseStoredLabel(**st, 0, trial_id);
    (*st)->Reset();
    if (!l) return std::unexpected(l.error());
    return std::optional<StoredLabel>(*l);
  }

  Result<StoredLabel> ParseStoredLabel(const Statement& st, int col, int64_t trial_id) {
    StoredLabel l;
    auto label = ParseLabel(st.Text(col));
    if (!label) {
      return Corruption(fmt::format("{}: trial {}: labels.label: {}", Where(), trial_id,
                                    label.error().message));
    }
    auto source = ParseLabelSource(st.Text(col + 1));
    if (!source) {
      return Corruption(fmt::format("{}: trial {}: labels.source: {}", Where(), trial_id,
                                    source.error().message));
    }
    l.label = *label;
    l.source = *source;
    l.time_unix_ms = st.Int(col + 2);
    l.note = st.Text(col + 3);
    return l;
  }

  // Columns: verdict, positive_votes, k, base_size, reason.
  Result<std::optional<StoredDecision>> ParseDecision(const Statement& st, int col,
                                                      int64_t trial_id) {
    if (st.IsNull(col)) return std::optional<StoredDecision>();
    auto v = ParseVerdict(st.Text(col));
    if (!v) {
      return Corruption(fmt::format("{}: trial {}: trials.verdict: {}", Where(), trial_id,
                                    v.error().message));
    }
    StoredDecision d;
    d.verdict = *v;
    d.positive_votes = static_cast<int>(st.Int(col + 1));
    d.k = static_cast<int>(st.Int(col + 2));
    d.base_size = st.Int(col + 3);
    d.reason = st.Text(col + 4);
    return std::optional<StoredDecision>(d);
  }

  // Writes the label row (insert or replace) and its audit row. Inside a transaction.
  Status WriteLabel(int64_t trial_id, std::optional<Label> old_label, const StoredLabel& l) {
    auto st = Prep(
        "INSERT INTO labels(trial_id, label, source, time_unix_ms, note) VALUES(?,?,?,?,?) "
        "ON CONFLICT(trial_id) DO UPDATE SET label = excluded.label, source = excluded.source, "
        "time_unix_ms = excluded.time_unix_ms, note = excluded.note");
    if (!st) return std::unexpected(st.error());
    (*st)->Bind(1, trial_id);
    (*st)->Bind(2, LabelName(l.label));
    (*st)->Bind(3, LabelSourceName(l.source));
    (*st)->Bind(4, l.time_unix_ms);
    (*st)->Bind(5, std::string_view(l.note));
    FV_TRY((*st)->Run());
    auto au = Prep(
        "INSERT INTO label_audit(trial_id, old_label, new_label, source, time_unix_ms, note) "
        "VALUES(?,?,?,?,?,?)");
    if (!au) return std::unexpected(au.error());
    (*au)->Bind(1, trial_id);
    if (old_label) (*au)->Bind(2, LabelName(*old_label)); else (*au)->BindNull(2);
    (*au)->Bind(3, LabelName(l.label));
    (*au)->Bind(4, LabelSourceName(l.source));
    (*au)->Bind(5, l.time_unix_ms);
    (*au)->Bind(6, std::string_view(l.note));
    return (*au)->Run();
  }

  Status ValidateTrace(const Trace& trace) const {
    const std::string id = trace.id.empty() ? std::string("(no id)") : trace.id;
    if (!(trace.sample_rate_hz > 0) || !std::isfinite(trace.sample_rate_hz)) {
      return InvalidArgument(fmt::format("trace {}: sample_rate_hz must be > 0 and finite, got {}",
                                         id, trace.sample_rate_hz));
    }
    if (!std::isfinite(trace.start_time_s)) {
      return InvalidArgument(fmt::format("trace {}: start_time_s is not finite", id));
    }
    if (trace.channel_names.size() != trace.channels.size()) {
      return InvalidArgument(fmt::format("trace {}: {} channel names for {} channels", id,
                                         trace.channel_names.size(), trace.channels.size()));
    }
    std::set<std::string> seen;
    for (size_t i = 0; i < trace.channels.size(); ++i) {
      if (trace.channel_names[i].empty()) {
        return InvalidArgument(fmt::format("trace {}: channel {} has no name", id, i));
      }
      if (!seen.insert(trace.channel_names[i]).second) {
        return InvalidArgument(
            fmt::format("trace {}: channel '{}' appears twice", id, trace.channel_names[i]));
      }
      if (trace.channels[i].size() != trace.num_samples()) {
        return InvalidArgument(fmt::format("trace {}: channel '{}' has {} samples, expected {}",
                                           id, trace.channel_names[i], trace.channels[i].size(),
                                           trace.num_samples()));
      }
    }
    return {};
  }

  // Inside a transaction.
  Result<int64_t> InsertOne(int64_t task_id, const std::string& task_features, const Trace& trace,
                            const TrialRecord& record, int64_t now_ms) {
    FV_TRY(ValidateTrace(trace));
    auto seq_st = Prep("SELECT COALESCE(MAX(seq) + 1, 0) FROM trials WHERE task_id = ?");
    if (!seq_st) return std::unexpected(seq_st.error());
    (*seq_st)->Bind(1, task_id);
    auto row = (*seq_st)->Step();
    if (!row) return std::unexpected(row.error());
    const int64_t seq = (*seq_st)->Int(0);
    (*seq_st)->Reset();

    auto st = Prep(
        "INSERT INTO trials(task_id, seq, trace_id, sample_rate_hz, start_time_s, num_samples, "
        "feature_params, verdict, positive_votes, k, base_size, reason, created_unix_ms, truth) "
        "VALUES(?,?,?,?,?,?,?,?,?,?,?,?,?,?)");
    if (!st) return std::unexpected(st.error());
    Statement& s = **st;
    s.Bind(1, task_id);
    s.Bind(2, seq);
    s.Bind(3, std::string_view(trace.id));
    s.Bind(4, trace.sample_rate_hz);
    s.Bind(5, trace.start_time_s);
    s.Bind(6, static_cast<int64_t>(trace.num_samples()));
    s.Bind(7, std::string_view(record.feature_params.empty() ? task_features
                                                             : record.feature_params));
    if (record.decision) {
      s.Bind(8, VerdictName(record.decision->verdict));
      s.Bind(9, record.decision->positive_votes);
      s.Bind(10, record.decision->k);
      s.Bind(11, record.decision->base_size);
      s.Bind(12, std::string_view(record.decision->reason));
    } else {
      for (int i = 8; i <= 12; ++i) s.BindNull(i);
    }
    s.Bind(13, now_ms);
    if (record.truth) s.Bind(14, LabelName(*record.truth)); else s.BindNull(14);
    FV_TRY(s.Run());
    const int64_t trial_id = c.LastInsertRowId();

    auto ch = Prep("INSERT INTO channels(trial_id, position, name, samples) VALUES(?,?,?,?)");
    if (!ch) return std::unexpected(ch.error());
    for (size_t i = 0; i < trace.channels.size(); ++i) {
      (*ch)->Reset();
      (*ch)->Bind(1, trial_id);
      (*ch)->Bind(2, static_cast<int64_t>(i));
      (*ch)->Bind(3, std::string_view(trace.channel_names[i]));
      auto bytes = store::EncodeF64(trace.channels[i]);
      (*ch)->BindBlob(4, bytes);
      FV_TRY((*ch)->Run());
    }
    if (record.label) FV_TRY(WriteLabel(trial_id, std::nullopt, *record.label));
    return trial_id;
  }

  static constexpr const char* kTrialColumns =
      "t.id, t.task_id, t.seq, t.trace_id, t.sample_rate_hz, t.start_time_s, t.num_samples, "
      "t.feature_params, t.verdict, t.positive_votes, t.k, t.base_size, t.reason, "
      "t.created_unix_ms, t.truth, l.label, l.source, l.time_unix_ms, l.note";
  // Column indices of kTrialColumns.
  enum { kId, kTask, kSeq, kTraceId, kRate, kStart, kSamples, kFeatures, kVerdict = 8,
         kCreated = 13, kTruth = 14, kLabel = 15 };

  Result<StoredTrialSummary> ReadSummary(const Statement& s) {
    StoredTrialSummary t;
    t.id = s.Int(kId);
    t.task_id = s.Int(kTask);
    t.seq = s.Int(kSeq);
    t.trace_id = s.Text(kTraceId);
    t.num_samples = s.Int(kSamples);
    t.sample_rate_hz = s.Real(kRate);
    auto d = ParseDecision(s, kVerdict, t.id);
    if (!d) return std::unexpected(d.error());
    t.decision = *d;
    if (!s.IsNull(kLabel)) {
      auto l = ParseStoredLabel(s, kLabel, t.id);
      if (!l) return std::unexpected(l.error());
      t.label = *l;
    }
    t.created_unix_ms = s.Int(kCreated);
    return t;
  }

  // The full trial from a kTrialColumns row (reads its channels with a second statement).
  Result<StoredTrial> ReadTrial(const Statement& s) {
    auto sum = ReadSummary(s);
    if (!sum) return std::unexpected(sum.error());
    StoredTrial t;
    t.id = sum->id;
    t.task_id = sum->task_id;
    t.seq = sum->seq;
    t.decision = std::move(sum->decision);
    t.label = std::move(sum->label);
    t.created_unix_ms = sum->created_unix_ms;
    t.feature_params = s.Text(kFeatures);
    if (!s.IsNull(kTruth)) {
      auto truth = ParseLabel(s.Text(kTruth));
      if (!truth) {
        return Corruption(fmt::format("{}: trial {}: trials.truth: {}", Where(), t.id,
                                      truth.error().message));
      }
      t.truth = *truth;
    }
    t.trace.id = sum->trace_id;
    t.trace.sample_rate_hz = sum->sample_rate_hz;
    t.trace.start_time_s = s.Real(kStart);
    auto ch = Prep("SELECT position, name, samples FROM channels WHERE trial_id = ? ORDER BY position");
    if (!ch) return std::unexpected(ch.error());
    (*ch)->Bind(1, t.id);
    while (true) {
      auto row = (*ch)->Step();
      if (!row) return std::unexpected(row.error());
      if (!*row) break;
      std::string name = (*ch)->Text(1);
      auto samples = store::DecodeF64((*ch)->Blob(2), sum->num_samples,
                                      fmt::format("{}: trial {} channel '{}'", Where(), t.id, name));
      if (!samples) {
        (*ch)->Reset();
        return std::unexpected(samples.error());
      }
      t.trace.channel_names.push_back(std::move(name));
      t.trace.channels.push_back(std::move(*samples));
    }
    (*ch)->Reset();
    return t;
  }
};

namespace {

Result<bool> LooksLikeSqlite(const std::filesystem::path& path, uintmax_t size) {
  if (size == 0) return true;  // SQLite treats a zero-length file as an empty database
  std::ifstream in(path, std::ios::binary);
  if (!in) return IOError(fmt::format("{}: cannot read", path.string()));
  char header[16] = {};
  in.read(header, sizeof header);
  return in.gcount() == 16 && std::memcmp(header, "SQLite format 3\0", 16) == 0;
}

}  // namespace

TrialStore::TrialStore(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
TrialStore::TrialStore(TrialStore&&) noexcept = default;
TrialStore& TrialStore::operator=(TrialStore&&) noexcept = default;
TrialStore::~TrialStore() = default;

const std::filesystem::path& TrialStore::path() const { return impl_->path; }
int TrialStore::schema_version() const { return impl_->schema_version; }

Result<TrialStore> TrialStore::Open(const std::filesystem::path& path,
                                    const StoreOpenOptions& options) {
  const std::string where = path.string();
  if (options.busy_timeout_ms < 0) {
    return InvalidArgument(fmt::format("{}: busy_timeout_ms must be >= 0, got {}", where,
                                       options.busy_timeout_ms));
  }
  std::error_code ec;
  const bool exists = std::filesystem::exists(path, ec);
  if (exists && std::filesystem::is_directory(path, ec)) {
    return InvalidArgument(fmt::format("{}: is a directory, not a store file", where));
  }
  if (!exists && (!options.create_if_missing || options.read_only)) {
    return NotFound(fmt::format("{}: no such store", where));
  }
  if (exists) {
    const uintmax_t size = std::filesystem::file_size(path, ec);
    if (ec) return IOError(fmt::format("{}: {}", where, ec.message()));
    auto sqlite = LooksLikeSqlite(path, size);
    if (!sqlite) return std::unexpected(sqlite.error());
    if (!*sqlite) {
      return Corruption(fmt::format("{}: not a forceverify store (not an SQLite database); "
                                    "refusing to open it",
                                    where));
    }
  }

  auto impl = std::make_unique<Impl>();
  impl->path = path;
  impl->options = options;
  Connection& c = impl->c;
  const int flags = options.read_only ? SQLITE_OPEN_READONLY
                                      : (SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE);
  FV_TRY(c.Open(where, flags));
  sqlite3_busy_timeout(c.db(), options.busy_timeout_ms);

  // Identify the file before writing anything to it.
  auto app_id = c.QueryInt("PRAGMA application_id");
  if (!app_id) {
    return MakeError(app_id.error().code,
                     fmt::format("{}: cannot read the database header: {}", where,
                                 app_id.error().message));
  }
  auto version = c.QueryInt("PRAGMA user_version");
  if (!version) return std::unexpected(version.error());
  auto objects = c.QueryInt("SELECT count(*) FROM sqlite_master");
  if (!objects) {
    return MakeError(objects.error().code, fmt::format("{}: cannot read the schema: {}", where,
                                                       objects.error().message));
  }
  const bool fresh = *app_id == 0 && *version == 0 && *objects == 0;
  if (!fresh && *app_id != kStoreApplicationId) {
    return Corruption(fmt::format(
        "{}: not a forceverify store (application_id {:#x}, expected {:#x}; {} schema objects); "
        "refusing to open it",
        where, static_cast<uint32_t>(*app_id), static_cast<uint32_t>(kStoreApplicationId),
        *objects));
  }
  if (*version > kStoreSchemaVersion) {
    return Conflict(fmt::format("{}: store schema v{} is newer than this forceverify (v{})", where,
                                *version, kStoreSchemaVersion));
  }
  if (options.check_integrity) {
    auto check = c.QueryText("PRAGMA quick_check");
    if (!check) return std::unexpected(check.error());
    if (*check != "ok") {
      return Corruption(fmt::format("{}: integrity check failed: {}", where, *check));
    }
  }

  if (options.read_only) {
    if (fresh) return NotFound(fmt::format("{}: empty file, not a store yet", where));
    if (*version < kStoreSchemaVersion) {
      return Unavailable(fmt::format("{}: store schema v{} needs migrating to v{}; open it "
                                     "read-write once",
                                     where, *version, kStoreSchemaVersion));
    }
    impl->schema_version = static_cast<int>(*version);
    return TrialStore(std::move(impl));
  }

  // WAL: readers proceed beside the one writer; FULL: every commit is fsync'd.
  auto mode = c.QueryText("PRAGMA journal_mode = WAL");
  if (!mode) return std::unexpected(mode.error());
  if (*mode != "wal") {
    return IOError(fmt::format("{}: cannot switch to WAL (journal_mode is {})", where, *mode));
  }
  FV_TRY(c.Exec("PRAGMA synchronous = FULL; PRAGMA foreign_keys = ON;"));

  if (*version < kStoreSchemaVersion) {
    Transaction tx(c);
    FV_TRY(tx.Begin());
    // Another process may have migrated between our check and the lock.
    auto v = c.QueryInt("PRAGMA user_version");
    if (!v) return std::unexpected(v.error());
    if (*v < kStoreSchemaVersion) {
      FV_TRY(store::Migrate(c, static_cast<int>(*v), kStoreSchemaVersion));
    }
    FV_TRY(tx.Commit());
  }
  impl->schema_version = kStoreSchemaVersion;
  return TrialStore(std::move(impl));
}

Result<int64_t> TrialStore::EnsureTask(std::string_view name, const FeatureParams& features) {
  std::lock_guard lock(impl_->mu);
  if (name.empty()) return InvalidArgument("task name must not be empty");
  FV_TRY(features.Validate());
  FV_TRY(impl_->CheckWritable());
  const std::string wanted = features.ToString();
  Transaction tx(impl_->c);
  FV_TRY(tx.Begin());
  auto st = impl_->Prep("SELECT id, name, feature_params, created_unix_ms FROM tasks WHERE name = ?");
  if (!st) return std::unexpected(st.error());
  (*st)->Bind(1, name);
  auto t = impl_->ReadTask(*st);
  (*st)->Reset();
  if (t) {
    if (t->feature_params != wanted) {
      return Conflict(fmt::format("{}: task '{}' uses features '{}', not '{}'", impl_->Where(),
                                  name, t->feature_params, wanted));
    }
    return t->id;
  }
  if (t.error().code != ErrorCode::kNotFound) return std::unexpected(t.error());
  auto ins = impl_->Prep("INSERT INTO tasks(name, feature_params, created_unix_ms) VALUES(?,?,?)");
  if (!ins) return std::unexpected(ins.error());
  (*ins)->Bind(1, name);
  (*ins)->Bind(2, std::string_view(wanted));
  (*ins)->Bind(3, NowUnixMs());
  FV_TRY((*ins)->Run());
  const int64_t id = impl_->c.LastInsertRowId();
  FV_TRY(tx.Commit());
  return id;
}

Result<TaskInfo> TrialStore::GetTask(std::string_view name) {
  std::lock_guard lock(impl_->mu);
  auto st = impl_->Prep("SELECT id, name, feature_params, created_unix_ms FROM tasks WHERE name = ?");
  if (!st) return std::unexpected(st.error());
  (*st)->Bind(1, name);
  auto t = impl_->ReadTask(*st);
  (*st)->Reset();
  if (!t && t.error().code == ErrorCode::kNotFound) {
    return NotFound(fmt::format("{}: no task '{}'", impl_->Where(), name));
  }
  return t;
}

Result<TaskInfo> TrialStore::GetTask(int64_t task_id) {
  std::lock_guard lock(impl_->mu);
  return impl_->TaskById(task_id);
}

Result<std::vector<TaskInfo>> TrialStore::ListTasks() {
  std::lock_guard lock(impl_->mu);
  auto st = impl_->Prep("SELECT id, name, feature_params, created_unix_ms FROM tasks ORDER BY id");
  if (!st) return std::unexpected(st.error());
  std::vector<TaskInfo> out;
  while (true) {
    auto t = impl_->ReadTask(*st);
    if (!t) {
      if (t.error().code == ErrorCode::kNotFound) break;
      return std::unexpected(t.error());
    }
    out.push_back(*t);
  }
  return out;
}

Status TrialStore::SetTaskFeatures(int64_t task_id, const FeatureParams& features) {
  std::lock_guard lock(impl_->mu);
  FV_TRY(features.Validate());
  FV_TRY(impl_->CheckWritable());
  Transaction tx(impl_->c);
  FV_TRY(tx.Begin());
  FV_TRY(impl_->TaskById(task_id));
  auto st = impl_->Prep("UPDATE tasks SET feature_params = ? WHERE id = ?");
  if (!st) return std::unexpected(st.error());
  (*st)->Bind(1, features.ToString());
  (*st)->Bind(2, task_id);
  FV_TRY((*st)->Run());
  return tx.Commit();
}

Result<int64_t> TrialStore::InsertTrial(int64_t task_id, const Trace& trace,
                                        const TrialRecord& record) {
  std::lock_guard lock(impl_->mu);
  FV_TRY(impl_->CheckWritable());
  // synchronous is a per-connection setting read at commit time; every other writer sets
  // nothing, so restore FULL before returning on every path.
  const bool relaxed = impl_->options.fast_trial_inserts;
  if (relaxed) FV_TRY(impl_->c.Exec("PRAGMA synchronous = NORMAL"));
  struct RestoreFull {
    store::Connection& c;
    bool active;
    ~RestoreFull() {
      if (active) (void)c.Exec("PRAGMA synchronous = FULL");
    }
  } restore{impl_->c, relaxed};
  Transaction tx(impl_->c);
  FV_TRY(tx.Begin());
  auto task = impl_->TaskById(task_id);
  if (!task) return std::unexpected(task.error());
  auto id = impl_->InsertOne(task_id, task->feature_params, trace, record, NowUnixMs());
  if (!id) return id;
  FV_TRY(tx.Commit());
  return id;
}

Result<std::vector<int64_t>> TrialStore::InsertTrials(int64_t task_id,
                                                      std::span<const Trial> trials,
                                                      LabelSource source, std::string_view note) {
  std::lock_guard lock(impl_->mu);
  FV_TRY(impl_->CheckWritable());
  Transaction tx(impl_->c);
  FV_TRY(tx.Begin());
  auto task = impl_->TaskById(task_id);
  if (!task) return std::unexpected(task.error());
  const int64_t now = NowUnixMs();
  std::vector<int64_t> ids;
  ids.reserve(trials.size());
  for (size_t i = 0; i < trials.size(); ++i) {
    TrialRecord record;
    if (trials[i].label) {
      record.label = StoredLabel{*trials[i].label, source, now, std::string(note)};
    }
    auto id = impl_->InsertOne(task_id, task->feature_params, trials[i].trace, record, now);
    if (!id) {
      return MakeError(id.error().code, fmt::format("trial {} of {} ('{}'): {}; nothing stored",
                                                    i + 1, trials.size(), trials[i].trace.id,
                                                    id.error().message));
    }
    ids.push_back(*id);
  }
  FV_TRY(tx.Commit());
  return ids;
}

Result<std::vector<int64_t>> TrialStore::InsertTrialRecords(int64_t task_id,
                                                            std::span<const Trace> traces,
                                                            std::span<const TrialRecord> records) {
  std::lock_guard lock(impl_->mu);
  if (traces.size() != records.size()) {
    return InvalidArgument(fmt::format("InsertTrialRecords: {} traces but {} records",
                                       traces.size(), records.size()));
  }
  FV_TRY(impl_->CheckWritable());
  Transaction tx(impl_->c);
  FV_TRY(tx.Begin());
  auto task = impl_->TaskById(task_id);
  if (!task) return std::unexpected(task.error());
  const int64_t now = NowUnixMs();
  std::vector<int64_t> ids;
  ids.reserve(traces.size());
  for (size_t i = 0; i < traces.size(); ++i) {
    auto id = impl_->InsertOne(task_id, task->feature_params, traces[i], records[i], now);
    if (!id) {
      return MakeError(id.error().code, fmt::format("trial {} of {} ('{}'): {}; nothing stored",
                                                    i + 1, traces.size(), traces[i].id,
                                                    id.error().message));
    }
    ids.push_back(*id);
  }
  FV_TRY(tx.Commit());
  return ids;
}

Result<StoredTrial> TrialStore::GetTrial(int64_t trial_id) {
  std::lock_guard lock(impl_->mu);
  auto st = impl_->Prep(fmt::format("SELECT {} FROM trials t LEFT JOIN labels l ON l.trial_id = t.id "
                                    "WHERE t.id = ?",
                                    Impl::kTrialColumns));
  if (!st) return std::unexpected(st.error());
  (*st)->Bind(1, trial_id);
  auto row = (*st)->Step();
  if (!row) return std::unexpected(row.error());
  if (!*row) return NotFound(fmt::format("{}: no trial with id {}", impl_->Where(), trial_id));
  auto t = impl_->ReadTrial(**st);
  (*st)->Reset();
  return t;
}

Result<std::vector<StoredTrialSummary>> TrialStore::ListTrials(int64_t task_id, int64_t offset,
                                                               int64_t limit) {
  std::lock_guard lock(impl_->mu);
  if (offset < 0) return InvalidArgument(fmt::format("offset must be >= 0, got {}", offset));
  FV_TRY(impl_->TaskById(task_id));
  auto st = impl_->Prep(fmt::format("SELECT {} FROM trials t LEFT JOIN labels l ON l.trial_id = t.id "
                                    "WHERE t.task_id = ? ORDER BY t.seq LIMIT ? OFFSET ?",
                                    Impl::kTrialColumns));
  if (!st) return std::unexpected(st.error());
  (*st)->Bind(1, task_id);
  (*st)->Bind(2, limit < 0 ? int64_t{-1} : limit);
  (*st)->Bind(3, offset);
  std::vector<StoredTrialSummary> out;
  while (true) {
    auto row = (*st)->Step();
    if (!row) return std::unexpected(row.error());
    if (!*row) break;
    auto s = impl_->ReadSummary(**st);
    if (!s) {
      (*st)->Reset();
      return std::unexpected(s.error());
    }
    out.push_back(std::move(*s));
  }
  return out;
}

Status TrialStore::ForEachTrial(int64_t task_id,
                                const std::function<Status(const StoredTrial&)>& fn) {
  std::lock_guard lock(impl_->mu);
  FV_TRY(impl_->TaskById(task_id));
  // A read transaction gives the callback one consistent snapshot.
  FV_TRY(impl_->c.Exec("BEGIN"));
  struct EndRead {
    Connection& c;
    ~EndRead() { (void)c.Exec("COMMIT"); }
  } end_read{impl_->c};
  auto st = impl_->Prep(fmt::format("SELECT {} FROM trials t LEFT JOIN labels l ON l.trial_id = t.id "
                                    "WHERE t.task_id = ? ORDER BY t.seq",
                                    Impl::kTrialColumns));
  if (!st) return std::unexpected(st.error());
  (*st)->Bind(1, task_id);
  while (true) {
    auto row = (*st)->Step();
    if (!row) return std::unexpected(row.error());
    if (!*row) break;
    auto t = impl_->ReadTrial(**st);
    if (!t) {
      (*st)->Reset();
      return std::unexpected(t.error());
    }
    if (auto s = fn(*t); !s) {
      (*st)->Reset();
      return s;
    }
  }
  return {};
}

Result<int64_t> TrialStore::CountTrials(int64_t task_id) {
  std::lock_guard lock(impl_->mu);
  FV_TRY(impl_->TaskById(task_id));
  auto st = impl_->Prep("SELECT count(*) FROM trials WHERE task_id = ?");
  if (!st) return std::unexpected(st.error());
  (*st)->Bind(1, task_id);
  auto row = (*st)->Step();
  if (!row) return std::unexpected(row.error());
  const int64_t n = (*st)->Int(0);
  (*st)->Reset();
  return n;
}

Status TrialStore::RecordLabel(int64_t trial_id, Label label, LabelSource source,
                               int64_t time_unix_ms, std::string_view note) {
  std::lock_guard lock(impl_->mu);
  FV_TRY(impl_->CheckWritable());
  Transaction tx(impl_->c);
  FV_TRY(tx.Begin());
  FV_TRY(impl_->CheckTrialExists(trial_id));
  auto current = impl_->CurrentLabel(trial_id);
  if (!current) return std::unexpected(current.error());
  if (*current) {
    if ((*current)->label == label) return {};  // idempotent re-acknowledgement
    return Conflict(fmt::format(
        "{}: trial {} is already labelled {} ({}); a different label needs CorrectLabel with a "
        "note",
        impl_->Where(), trial_id, LabelName((*current)->label),
        LabelSourceName((*current)->source)));
  }
  FV_TRY(impl_->WriteLabel(trial_id, std::nullopt,
                           StoredLabel{label, source, time_unix_ms, std::string(note)}));
  return tx.Commit();
}

Status TrialStore::CorrectLabel(int64_t trial_id, Label label, LabelSource source,
                                int64_t time_unix_ms, std::string_view note) {
  std::lock_guard lock(impl_->mu);
  if (note.empty()) {
    return InvalidArgument(fmt::format("correcting the label of trial {} needs a note saying why",
                                       trial_id));
  }
  FV_TRY(impl_->CheckWritable());
  Transaction tx(impl_->c);
  FV_TRY(tx.Begin());
  FV_TRY(impl_->CheckTrialExists(trial_id));
  auto current = impl_->CurrentLabel(trial_id);
  if (!current) return std::unexpected(current.error());
  std::optional<Label> old;
  if (*current) old = (*current)->label;
  FV_TRY(impl_->WriteLabel(trial_id, old,
                           StoredLabel{label, source, time_unix_ms, std::string(note)}));
  return tx.Commit();
}

Result<std::vector<LabelAuditEntry>> TrialStore::LabelHistory(int64_t trial_id) {
  std::lock_guard lock(impl_->mu);
  auto st = impl_->Prep(
      "SELECT id, trial_id, old_label, new_label, source, time_unix_ms, note FROM label_audit "
      "WHERE trial_id = ? ORDER BY id");
  if (!st) return std::unexpected(st.error());
  (*st)->Bind(1, trial_id);
  std::vector<LabelAuditEntry> out;
  while (true) {
    auto row = (*st)->Step();
    if (!row) return std::unexpected(row.error());
    if (!*row) break;
    Statement& s = **st;
    LabelAuditEntry e;
    e.id = s.Int(0);
    e.trial_id = s.Int(1);
    if (!s.IsNull(2)) {
      auto l = ParseLabel(s.Text(2));
      if (!l) return Corruption(fmt::format("{}: label_audit {}: old_label: {}", impl_->Where(), e.id, l.error().message));
      e.old_label = *l;
    }
    auto nl = ParseLabel(s.Text(3));
    auto src = ParseLabelSource(s.Text(4));
    if (!nl || !src) {
      s.Reset();
      return Corruption(fmt::format("{}: label_audit {}: bad label or source '{}'/'{}'",
                                    impl_->Where(), e.id, s.Text(3), s.Text(4)));
    }
    e.new_label = *nl;
    e.source = *src;
    e.time_unix_ms = s.Int(5);
    e.note = s.Text(6);
    out.push_back(std::move(e));
  }
  return out;
}

Result<StoreStats> TrialStore::Stats() {
  std::lock_guard lock(impl_->mu);
  Connection& c = impl_->c;
  FV_TRY(c.Exec("BEGIN"));
  struct EndRead {
    Connection& c;
    ~EndRead() { (void)c.Exec("COMMIT"); }
  } end_read{c};
  StoreStats stats;
  stats.schema_version = impl_->schema_version;
  auto n = c.QueryInt("SELECT count(*) FROM trials");
  if (!n) return std::unexpected(n.error());
  stats.trials = *n;
  n = c.QueryInt("SELECT count(*) FROM labels");
  if (!n) return std::unexpected(n.error());
  stats.labels = *n;
  n = c.QueryInt("SELECT count(*) FROM label_audit");
  if (!n) return std::unexpected(n.error());
  stats.audit_rows = *n;

  auto tasks = impl_->Prep("SELECT id, name, feature_params, created_unix_ms FROM tasks ORDER BY id");
  if (!tasks) return std::unexpected(tasks.error());
  while (true) {
    auto t = impl_->ReadTask(*tasks);
    if (!t) {
      if (t.error().code == ErrorCode::kNotFound) break;
      return std::unexpected(t.error());
    }
    TaskStats ts;
    ts.task = *t;
    stats.tasks.push_back(std::move(ts));
  }
  auto group = [&](const std::string& sql, auto&& add) -> Status {
    auto st = impl_->Prep(sql);
    if (!st) return std::unexpected(st.error());
    for (TaskStats& ts : stats.tasks) {
      (*st)->Reset();
      (*st)->Bind(1, ts.task.id);
      while (true) {
        auto row = (*st)->Step();
        if (!row) return std::unexpected(row.error());
        if (!*row) break;
        add(ts, (*st)->IsNull(0) ? std::string("none") : (*st)->Text(0), (*st)->Int(1));
      }
    }
    return {};
  };
  FV_TRY(group("SELECT verdict, count(*) FROM trials WHERE task_id = ? GROUP BY verdict",
               [](TaskStats& ts, std::string key, int64_t count) {
                 ts.by_verdict[key] = count;
                 ts.trials += count;
               }));
  FV_TRY(group("SELECT l.source, count(*) FROM labels l JOIN trials t ON t.id = l.trial_id "
               "WHERE t.task_id = ? GROUP BY l.source",
               [](TaskStats& ts, std::string key, int64_t count) {
                 ts.by_label_source[key] = count;
                 ts.labelled += count;
               }));
  FV_TRY(group("SELECT l.label, count(*) FROM labels l JOIN trials t ON t.id = l.trial_id "
               "WHERE t.task_id = ? GROUP BY l.label",
               [](TaskStats& ts, std::string key, int64_t count) { ts.by_label[key] = count; }));
  return stats;
}

Result<std::string> TrialStore::IntegrityCheck() {
  std::lock_guard lock(impl_->mu);
  return impl_->c.QueryText("PRAGMA integrity_check");
}

Result<Verifier> TrialStore::RebuildVerifier(int64_t task_id, const VerifierOptions& options,
                                             RebuildInfo* info) {
  auto verifier = Verifier::Create(options);
  if (!verifier) return std::unexpected(verifier.error());
  RebuildInfo local;
  const std::string where = impl_->Where();
  auto s = ForEachTrial(task_id, [&](const StoredTrial& t) -> Status {
    local.next_seq = t.seq + 1;
    const bool decided = t.decision && t.decision->verdict != Verdict::kUncertain;
    if (!decided && !t.label) {
      if (t.decision) ++local.skipped_pending; else ++local.skipped_unlabelled;
      return {};
    }
    Outcome outcome;
    outcome.trial_id = t.id;
    if (!decided) {  // only verified trials join the base set (as in ProcessOne)
      auto features = ExtractFeatures(t.trace, options.features);
      if (!features) {
        return MakeError(features.error().code,
                         fmt::format("{}: rebuilding from trial {} (seq {}): {}", where, t.id,
                                     t.seq, features.error().message));
      }
      outcome.features = std::move(*features);
    }
    if (t.decision) {
      outcome.decision = t.decision->ToDecision();
    } else {
      outcome.decision.verdict = Verdict::kUncertain;
      outcome.decision.reason = "imported";
    }
    if (!decided) outcome.verified = VerifiedLabel{t.label->label, t.label->source};
    if (t.truth) {
      outcome.truth = t.truth;
    } else if (t.label) {
      outcome.truth = t.label->label;
    }
    if (auto r = verifier->Record(outcome); !r) {
      return MakeError(r.error().code, fmt::format("{}: rebuilding from trial {} (seq {}): {}",
                                                   where, t.id, t.seq, r.error().message));
    }
    ++local.replayed;
    return {};
  });
  if (!s) return std::unexpected(s.error());
  if (info != nullptr) *info = local;
  return std::move(*verifier);
}

}  // namespace forceverify
