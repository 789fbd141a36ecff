// TrialStore: schema, identity checks, migrations, trials, labels and audit.
#include "forceverify/store.h"

#include <sqlite3.h>

#include <bit>
#include <cstring>
#include <fstream>
#include <iterator>

#include <fmt/format.h>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "store/schema.h"
#include "store/sqlite.h"
#include "store/store_test_util.h"

namespace forceverify {
namespace {

using ::testing::HasSubstr;
using testing::RandomTrace;
using testing::TempDir;

std::string ReadBytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

void WriteBytes(const std::filesystem::path& p, const std::string& bytes) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out << bytes;
}

// Runs SQL on a raw connection (outside the TrialStore), for building foreign / old files.
void RawExec(const std::filesystem::path& p, const std::string& sql) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(p.c_str(), &db), SQLITE_OK);
  char* err = nullptr;
  const int rc = sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &err);
  EXPECT_EQ(rc, SQLITE_OK) << (err ? err : "") << " in " << sql;
  sqlite3_free(err);
  sqlite3_close(db);
}

int64_t RawInt(const std::filesystem::path& p, const std::string& sql) {
  sqlite3* db = nullptr;
  EXPECT_EQ(sqlite3_open(p.c_str(), &db), SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  EXPECT_EQ(sqlite3_prepare_v2(db, sql.c_str(), -1, &st, nullptr), SQLITE_OK) << sql;
  int64_t v = -1;
  if (sqlite3_step(st) == SQLITE_ROW) v = sqlite3_column_int64(st, 0);
  sqlite3_finalize(st);
  sqlite3_close(db);
  return v;
}

void ExpectBitEqual(const Trace& a, const Trace& b) {
  EXPECT_EQ(a.id, b.id);
  EXPECT_EQ(std::bit_cast<uint64_t>(a.sample_rate_hz), std::bit_cast<uint64_t>(b.sample_rate_hz));
  EXPECT_EQ(std::bit_cast<uint64_t>(a.start_time_s), std::bit_cast<uint64_t>(b.start_time_s));
  ASSERT_EQ(a.channel_names, b.channel_names);
  ASSERT_EQ(a.channels.size(), b.channels.size());
  for (size_t c = 0; c < a.channels.size(); ++c) {
    ASSERT_EQ(a.channels[c].size(), b.channels[c].size()) << a.channel_names[c];
    EXPECT_EQ(std::memcmp(a.channels[c].data(), b.channels[c].data(), 8 * a.channels[c].size()), 0)
        << "channel " << a.channel_names[c];
  }
}

TEST(TrialStoreTest, CreatesAnEmptyStoreWithIdentityAndWal) {
  TempDir dir;
  auto store = TrialStore::Open(dir / "cell.db");
  ASSERT_TRUE(store) << store.error().ToString();
  EXPECT_EQ(store->schema_version(), kStoreSchemaVersion);
  auto stats = store->Stats();
  ASSERT_TRUE(stats);
  EXPECT_EQ(stats->trials, 0);
  EXPECT_TRUE(stats->tasks.empty());
  EXPECT_EQ(RawInt(dir / "cell.db", "PRAGMA application_id"), kStoreApplicationId);
  EXPECT_EQ(RawInt(dir / "cell.db", "PRAGMA user_version"), kStoreSchemaVersion);
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open((dir / "cell.db").c_str(), &db), SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  ASSERT_EQ(sqlite3_prepare_v2(db, "PRAGMA journal_mode", -1, &st, nullptr), SQLITE_OK);
  ASSERT_EQ(sqlite3_step(st), SQLITE_ROW);
  EXPECT_STREQ(reinterpret_cast<const char*>(sqlite3_column_text(st, 0)), "wal");
  sqlite3_finalize(st);
  sqlite3_close(db);
}

TEST(TrialStoreTest, MissingFileWithoutCreateIsNotFound) {
  TempDir dir;
  StoreOpenOptions o;
  o.create_if_missing = false;
  auto store = TrialStore::Open(dir / "none.db", o);
  ASSERT_FALSE(store);
  EXPECT_EQ(store.error().code, ErrorCode::kNotFound);
  EXPECT_THAT(store.error().message, HasSubstr("none.db"));
  EXPECT_FALSE(std::filesystem::exists(dir / "none.db"));
}

TEST(TrialStoreTest, RefusesATextFileAndLeavesItUntouched) {
  TempDir dir;
  const std::string text = "Timestamp,FX_Base\n0.0,1.0\n";
  WriteBytes(dir / "notes.db", text);
  auto store = TrialStore::Open(dir / "notes.db");
  ASSERT_FALSE(store);
  EXPECT_EQ(store.error().code, ErrorCode::kCorruption);
  EXPECT_THAT(store.error().message, HasSubstr("not a forceverify store"));
  EXPECT_EQ(ReadBytes(dir / "notes.db"), text);
  EXPECT_FALSE(std::filesystem::exists(dir / "notes.db-wal"));
}

TEST(TrialStoreTest, RefusesAForeignSqliteDatabaseAndLeavesItUntouched) {
  TempDir dir;
  RawExec(dir / "other.db", "CREATE TABLE customers(id INTEGER PRIMARY KEY, name TEXT);"
                            "INSERT INTO customers(name) VALUES('ada');");
  const std::string before = ReadBytes(dir / "other.db");
  auto store = TrialStore::Open(dir / "other.db");
  ASSERT_FALSE(store);
  EXPECT_EQ(store.error().code, ErrorCode::kCorruption);
  EXPECT_THAT(store.error().message, HasSubstr("not a forceverify store (application_id 0"));
  EXPECT_EQ(ReadBytes(dir / "other.db"), before);

  RawExec(dir / "app.db", "PRAGMA application_id = 1234; CREATE TABLE t(x);");
  auto other_app = TrialStore::Open(dir / "app.db");
  ASSERT_FALSE(other_app);
  EXPECT_THAT(other_app.error().message, HasSubstr("application_id 0x4d2"));
}

TEST(TrialStoreTest, RefusesACorruptStoreAndLeavesItUntouched) {
  TempDir dir;
  {
    auto store = TrialStore::Open(dir / "cell.db");
    ASSERT_TRUE(store);
    auto task = store->EnsureTask("t", FeatureParams{});
    ASSERT_TRUE(task);
    ASSERT_TRUE(store->InsertTrial(*task, RandomTrace("a", 2000, 1), {}));
  }  // closing checkpoints the WAL into the main file
  std::string bytes = ReadBytes(dir / "cell.db");
  ASSERT_GT(bytes.size(), 8192u);
  // Damage the header's page size and every byte of page 2 onwards' first 64 bytes.
  bytes[16] = 0x7;
  bytes[17] = 0x3;
  WriteBytes(dir / "cell.db", bytes);
  auto store = TrialStore::Open(dir / "cell.db");
  ASSERT_FALSE(store);
  EXPECT_EQ(store.error().code, ErrorCode::kCorruption) << store.error().ToString();
  EXPECT_THAT(store.error().message, HasSubstr("cell.db"));
  EXPECT_EQ(ReadBytes(dir / "cell.db"), bytes);
}

TEST(TrialStoreTest, DamagedPagesAreReportedAsCorruption) {
  TempDir dir;
  {
    auto store = TrialStore::Open(dir / "cell.db");
    ASSERT_TRUE(store);
    auto task = store->EnsureTask("t", FeatureParams{});
    for (int i = 0; i < 5; ++i) ASSERT_TRUE(store->InsertTrial(*task, RandomTrace("a", 2000, i), {}));
  }
  std::string bytes = ReadBytes(dir / "cell.db");
  for (size_t i = 4096; i < bytes.size(); i += 4096) {
    for (size_t j = 0; j < 64 && i + j < bytes.size(); ++j) bytes[i + j] = static_cast<char>(0xA5);
  }
  WriteBytes(dir / "cell.db", bytes);
  StoreOpenOptions o;
  o.check_integrity = true;
  auto store = TrialStore::Open(dir / "cell.db", o);
  ASSERT_FALSE(store);
  EXPECT_EQ(store.error().code, ErrorCode::kCorruption) << store.error().ToString();
  EXPECT_EQ(ReadBytes(dir / "cell.db"), bytes);
}

TEST(TrialStoreTest, RefusesAStoreFromANewerVersion) {
  TempDir dir;
  { ASSERT_TRUE(TrialStore::Open(dir / "cell.db")); }
  RawExec(dir / "cell.db", "PRAGMA user_version = " + std::to_string(kStoreSchemaVersion + 1));
  auto store = TrialStore::Open(dir / "cell.db");
  ASSERT_FALSE(store);
  EXPECT_EQ(store.error().code, ErrorCode::kConflict);
  EXPECT_THAT(store.error().message, HasSubstr("is newer than this forceverify"));
}

// Builds a store at `version` with the migrations of that time, as an older build would.
void MakeStoreAtVersion(const std::filesystem::path& p, int version) {
  store::Connection c;
  ASSERT_TRUE(c.Open(p.string(), SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE));
  ASSERT_TRUE(c.Exec("PRAGMA journal_mode = WAL; BEGIN"));
  auto s = store::Migrate(c, 0, version);
  ASSERT_TRUE(s) << s.error().ToString();
  ASSERT_TRUE(c.Exec("COMMIT"));
}

TEST(TrialStoreMigrationTest, EveryEarlierVersionMigratesToTheCurrentOne) {
  for (int version = 0; version < kStoreSchemaVersion; ++version) {
    SCOPED_TRACE("from v" + std::to_string(version));
    TempDir dir;
    const auto path = dir / ("v" + std::to_string(version) + ".db");
    if (version > 0) MakeStoreAtVersion(path, version);
    if (version == 1) {
      // Data written by a v1 build: a task, a trial with one channel, a label and its audit row.
      const auto blob = store::EncodeF64(std::vector<double>{1.5, -2.25, 3.0});
      std::string hex;
      for (unsigned char b : blob) hex += fmt::format("{:02X}", b);
      RawExec(path,
              "INSERT INTO tasks VALUES(1, 'peg', 'axis=fz window=0:inf savgol=15:2 reduce=10', 7);"
              "INSERT INTO trials(id, task_id, seq, trace_id, sample_rate_hz, start_time_s, "
              "num_samples, feature_params, verdict, positive_votes, k, base_size, reason, "
              "created_unix_ms) VALUES(1, 1, 0, 'old', 500, 0, 3, 'axis=fz window=0:inf "
              "savgol=15:2 reduce=10', 'uncertain', 0, 0, 0, 'bootstrap', 8);"
              "INSERT INTO channels VALUES(1, 0, 'fz', X'" + hex + "');"
              "INSERT INTO labels VALUES(1, 'positive', 'height_check', 9, '');"
              "INSERT INTO label_audit(trial_id, old_label, new_label, source, time_unix_ms) "
              "VALUES(1, NULL, 'positive', 'height_check', 9);");
      EXPECT_EQ(RawInt(path, "SELECT count(*) FROM sqlite_master WHERE name = 'label_audit_by_trial'"), 0);
    }
    auto store = TrialStore::Open(path);
    ASSERT_TRUE(store) << store.error().ToString();
    EXPECT_EQ(store->schema_version(), kStoreSchemaVersion);
    EXPECT_EQ(RawInt(path, "PRAGMA user_version"), kStoreSchemaVersion);
    EXPECT_EQ(RawInt(path, "PRAGMA application_id"), kStoreApplicationId);
    // v2's index and column exist.
    EXPECT_EQ(RawInt(path, "SELECT count(*) FROM sqlite_master WHERE name = 'label_audit_by_trial'"), 1);
    EXPECT_EQ(RawInt(path, "SELECT count(*) FROM pragma_table_info('trials') WHERE name = 'truth'"), 1);
    if (version == 1) {
      auto t = store->GetTrial(1);
      ASSERT_TRUE(t) << t.error().ToString();
      EXPECT_EQ(t->trace.id, "old");
      ASSERT_EQ(t->trace.channels.size(), 1u);
      EXPECT_EQ(t->trace.channels[0], (std::vector<double>{1.5, -2.25, 3.0}));
      ASSERT_TRUE(t->label);
      EXPECT_EQ(t->label->label, Label::kPositive);
      EXPECT_FALSE(t->truth);  // the new column is empty for old rows
      auto history = store->LabelHistory(1);
      ASSERT_TRUE(history);
      EXPECT_EQ(history->size(), 1u);
      // The migrated store takes new v2 data.
      TrialRecord r;
      r.truth = Label::kNegative;
      auto id = store->InsertTrial(1, RandomTrace("new", 10, 3), r);
      ASSERT_TRUE(id) << id.error().ToString();
      EXPECT_EQ(store->GetTrial(*id)->truth, Label::kNegative);
      EXPECT_EQ(store->GetTrial(*id)->seq, 1);
    }
    EXPECT_EQ(*store->IntegrityCheck(), "ok");
  }
}

TEST(TrialStoreMigrationTest, ReadOnlyOpenOfAnOldStoreAsksForMigration) {
  TempDir dir;
  MakeStoreAtVersion(dir / "v1.db", 1);
  StoreOpenOptions o;
  o.read_only = true;
  auto store = TrialStore::Open(dir / "v1.db", o);
  ASSERT_FALSE(store);
  EXPECT_EQ(store.error().code, ErrorCode::kUnavailable);
  EXPECT_THAT(store.error().message, HasSubstr("needs migrating to v2"));
  EXPECT_EQ(RawInt(dir / "v1.db", "PRAGMA user_version"), 1);
}

TEST(TrialStoreTest, TrialsRoundTripBitExactInTaskOrder) {
  TempDir dir;
  auto store = TrialStore::Open(dir / "cell.db");
  ASSERT_TRUE(store);
  auto a = store->EnsureTask("peg/a", FeatureParams{});
  auto b = store->EnsureTask("peg/b", FeatureParams{});
  ASSERT_TRUE(a && b);
  EXPECT_NE(*a, *b);
  EXPECT_EQ(*store->EnsureTask("peg/a", FeatureParams{}), *a);
  std::vector<Trace> traces;
  std::vector<int64_t> ids;
  for (int i = 0; i < 6; ++i) {
    traces.push_back(RandomTrace("t" + std::to_string(i), 257, 100 + i));
    TrialRecord r;
    r.decision = StoredDecision{i % 2 ? Verdict::kPositive : Verdict::kUncertain, 9 + i % 2, 11,
                                20 + i, i % 2 ? "" : "votes 9/11 < l=100%"};
    if (i % 2 == 0) r.label = StoredLabel{Label::kNegative, LabelSource::kHeightCheck, 1000 + i, ""};
    r.truth = Label::kNegative;
    auto id = store->InsertTrial(i < 4 ? *a : *b, traces.back(), r);
    ASSERT_TRUE(id) << id.error().ToString();
    ids.push_back(*id);
  }
  for (int i = 0; i < 6; ++i) {
    auto t = store->GetTrial(ids[i]);
    ASSERT_TRUE(t) << t.error().ToString();
    ExpectBitEqual(t->trace, traces[i]);
    EXPECT_EQ(t->task_id, i < 4 ? *a : *b);
    EXPECT_EQ(t->seq, i < 4 ? i : i - 4);
    ASSERT_TRUE(t->decision);
    EXPECT_EQ(t->decision->verdict, i % 2 ? Verdict::kPositive : Verdict::kUncertain);
    EXPECT_EQ(t->decision->positive_votes, 9 + i % 2);
    EXPECT_EQ(t->decision->k, 11);
    EXPECT_EQ(t->decision->base_size, 20 + i);
    EXPECT_EQ(t->feature_params, FeatureParams{}.ToString());
    EXPECT_EQ(t->label.has_value(), i % 2 == 0);
    EXPECT_EQ(t->truth, Label::kNegative);
  }
  auto list = store->ListTrials(*a, 1, 2);
  ASSERT_TRUE(list);
  ASSERT_EQ(list->size(), 2u);
  EXPECT_EQ((*list)[0].trace_id, "t1");
  EXPECT_EQ((*list)[1].trace_id, "t2");
  EXPECT_EQ((*list)[0].num_samples, 257);
  std::vector<std::string> order;
  ASSERT_TRUE(store->ForEachTrial(*b, [&](const StoredTrial& t) -> Status {
    order.push_back(t.trace.id);
    return {};
  }));
  EXPECT_EQ(order, (std::vector<std::string>{"t4", "t5"}));

  auto stats = store->Stats();
  ASSERT_TRUE(stats);
  EXPECT_EQ(stats->trials, 6);
  EXPECT_EQ(stats->labels, 3);
  ASSERT_EQ(stats->tasks.size(), 2u);
  EXPECT_EQ(stats->tasks[0].trials, 4);
  EXPECT_EQ(stats->tasks[0].labelled, 2);
  EXPECT_EQ(stats->tasks[0].by_verdict.at("uncertain"), 2);
  EXPECT_EQ(stats->tasks[0].by_verdict.at("positive"), 2);
  EXPECT_EQ(stats->tasks[0].by_label_source.at("height_check"), 2);
  EXPECT_EQ(stats->tasks[1].by_label.at("negative"), 1);
}

TEST(TrialStoreTest, TaskWithOtherFeatureParamsIsAConflict) {
  TempDir dir;
  auto store = TrialStore::Open(dir / "cell.db");
  ASSERT_TRUE(store->EnsureTask("peg", FeatureParams{}));
  FeatureParams other;
  other.reduce = 5;
  auto again = store->EnsureTask("peg", other);
  ASSERT_FALSE(again);
  EXPECT_EQ(again.error().code, ErrorCode::kConflict);
  EXPECT_THAT(again.error().message, HasSubstr("reduce=5"));
  auto unknown = store->GetTask("nope");
  ASSERT_FALSE(unknown);
  EXPECT_EQ(unknown.error().code, ErrorCode::kNotFound);
  EXPECT_THAT(unknown.error().message, HasSubstr("'nope'"));
}

TEST(TrialStoreTest, InvalidTracesAreRefusedNamingTheFault) {
  TempDir dir;
  auto store = TrialStore::Open(dir / "cell.db");
  auto task = store->EnsureTask("peg", FeatureParams{});
  Trace t = RandomTrace("bad", 10, 1);
  t.channels[3].pop_back();
  auto r = store->InsertTrial(*task, t, {});
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(r.error().message, "trace bad: channel 'mx' has 9 samples, expected 10");
  Trace rate = RandomTrace("r", 10, 1);
  rate.sample_rate_hz = 0;
  EXPECT_THAT(store->InsertTrial(*task, rate, {}).error().message, HasSubstr("sample_rate_hz"));
  auto missing = store->InsertTrial(*task + 99, RandomTrace("x", 10, 1), {});
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.error().code, ErrorCode::kNotFound);
}

TEST(TrialStoreTest, InsertTrialsIsAllOrNothing) {
  TempDir dir;
  auto store = TrialStore::Open(dir / "cell.db");
  auto task = store->EnsureTask("peg", FeatureParams{});
  std::vector<Trial> trials(3);
  for (int i = 0; i < 3; ++i) {
    trials[i].trace = RandomTrace("t" + std::to_string(i), 20, i);
    trials[i].label = Label::kPositive;
  }
  trials[2].trace.channel_names[1] = "fx";  // duplicate channel name
  auto r = store->InsertTrials(*task, trials, LabelSource::kImport, "batch");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
  EXPECT_THAT(r.error().message, HasSubstr("trial 3 of 3 ('t2')"));
  EXPECT_THAT(r.error().message, HasSubstr("'fx' appears twice"));
  EXPECT_EQ(*store->CountTrials(*task), 0);
  trials[2].trace.channel_names[1] = "fy";
  auto ok = store->InsertTrials(*task, trials, LabelSource::kImport, "batch");
  ASSERT_TRUE(ok) << ok.error().ToString();
  EXPECT_EQ(ok->size(), 3u);
  auto t = store->GetTrial((*ok)[1]);
  EXPECT_EQ(t->label->source, LabelSource::kImport);
  EXPECT_EQ(t->label->note, "batch");
  EXPECT_FALSE(t->decision);
}

TEST(TrialStoreLabelTest, LabelsAreAuditedAndNeverSilentlyOverwritten) {
  TempDir dir;
  auto store = TrialStore::Open(dir / "cell.db");
  auto task = store->EnsureTask("peg", FeatureParams{});
  auto id = store->InsertTrial(*task, RandomTrace("t", 10, 1), {});
  ASSERT_TRUE(id);
  ASSERT_TRUE(store->RecordLabel(*id, Label::kPositive, LabelSource::kHeightCheck, 100));
  // The same label again is an idempotent acknowledgement.
  ASSERT_TRUE(store->RecordLabel(*id, Label::kPositive, LabelSource::kHeightCheck, 101));
  auto conflict = store->RecordLabel(*id, Label::kNegative, LabelSource::kOperator, 102);
  ASSERT_FALSE(conflict);
  EXPECT_EQ(conflict.error().code, ErrorCode::kConflict);
  EXPECT_THAT(conflict.error().message, HasSubstr("already labelled positive (height_check)"));
  EXPECT_EQ(store->GetTrial(*id)->label->label, Label::kPositive);

  auto no_note = store->CorrectLabel(*id, Label::kNegative, LabelSource::kOperator, 103, "");
  ASSERT_FALSE(no_note);
  EXPECT_EQ(no_note.error().code, ErrorCode::kInvalidArgument);
  ASSERT_TRUE(store->CorrectLabel(*id, Label::kNegative, LabelSource::kOperator, 104,
                                  "height sensor was miscalibrated"));
  auto t = store->GetTrial(*id);
  EXPECT_EQ(t->label->label, Label::kNegative);
  EXPECT_EQ(t->label->source, LabelSource::kOperator);
  EXPECT_EQ(t->label->time_unix_ms, 104);
  auto history = store->LabelHistory(*id);
  ASSERT_TRUE(history);
  ASSERT_EQ(history->size(), 2u);
  EXPECT_FALSE((*history)[0].old_label);
  EXPECT_EQ((*history)[0].new_label, Label::kPositive);
  EXPECT_EQ((*history)[0].time_unix_ms, 100);
  EXPECT_EQ((*history)[1].old_label, Label::kPositive);
  EXPECT_EQ((*history)[1].new_label, Label::kNegative);
  EXPECT_EQ((*history)[1].note, "height sensor was miscalibrated");

  auto unknown = store->RecordLabel(*id + 5, Label::kPositive, LabelSource::kOperator, 1);
  ASSERT_FALSE(unknown);
  EXPECT_EQ(unknown.error().code, ErrorCode::kNotFound);
}

TEST(TrialStoreLabelTest, AuditTableIsAppendOnly) {
  TempDir dir;
  {
    auto store = TrialStore::Open(dir / "cell.db");
    auto task = store->EnsureTask("peg", FeatureParams{});
    auto id = store->InsertTrial(*task, RandomTrace("t", 10, 1), {});
    ASSERT_TRUE(store->RecordLabel(*id, Label::kPositive, LabelSource::kHeightCheck, 100));
  }
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open((dir / "cell.db").c_str(), &db), SQLITE_OK);
  char* err = nullptr;
  EXPECT_NE(sqlite3_exec(db, "UPDATE label_audit SET new_label = 'negative'", nullptr, nullptr, &err),
            SQLITE_OK);
  EXPECT_THAT(std::string(err ? err : ""), HasSubstr("append-only"));
  sqlite3_free(err);
  err = nullptr;
  EXPECT_NE(sqlite3_exec(db, "DELETE FROM label_audit", nullptr, nullptr, &err), SQLITE_OK);
  sqlite3_free(err);
  sqlite3_close(db);
}

TEST(TrialStoreTest, ReadOnlyStoreRefusesWrites) {
  TempDir dir;
  {
    auto store = TrialStore::Open(dir / "cell.db");
    ASSERT_TRUE(store->EnsureTask("peg", FeatureParams{}));
  }
  StoreOpenOptions o;
  o.read_only = true;
  auto store = TrialStore::Open(dir / "cell.db", o);
  ASSERT_TRUE(store) << store.error().ToString();
  auto task = store->GetTask("peg");
  ASSERT_TRUE(task);
  auto r = store->InsertTrial(task->id, RandomTrace("t", 10, 1), {});
  ASSERT_FALSE(r);
  EXPECT_THAT(r.error().message, HasSubstr("read-only"));
}

TEST(TrialStoreTest, SamplesAreLittleEndianFloat64) {
  const auto bytes = store::EncodeF64(std::vector<double>{1.0});
  // 1.0 = 0x3FF0000000000000, least significant byte first.
  EXPECT_EQ(bytes, (std::vector<unsigned char>{0, 0, 0, 0, 0, 0, 0xF0, 0x3F}));
  auto bad = store::DecodeF64(std::span<const unsigned char>(bytes.data(), 7), 1, "trial 3 fz");
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().code, ErrorCode::kCorruption);
  EXPECT_THAT(bad.error().message, HasSubstr("trial 3 fz"));
}

}  // namespace
}  // namespace forceverify
