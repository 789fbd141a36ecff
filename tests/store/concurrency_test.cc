// Concurrency: one writer process and several reader processes on one store, in parallel,
// without errors (WAL + busy timeout).
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <string>
#include <vector>

#include <sqlite3.h>

#include <gtest/gtest.h>

#include "forceverify/store.h"
#include "store/store_test_util.h"

namespace forceverify {
namespace {

using testing::TempDir;

constexpr int kTrials = 200;
constexpr int kReaders = 3;

// Child bodies return an exit code; they print the first error to stderr.
int WriterMain(const std::string& db) {
  auto store = TrialStore::Open(db);
  if (!store) return std::fprintf(stderr, "writer: %s\n", store.error().ToString().c_str()), 10;
  auto task = store->GetTask("conc");
  if (!task) return std::fprintf(stderr, "writer: %s\n", task.error().ToString().c_str()), 11;
  for (int i = 0; i < kTrials; ++i) {
    TrialRecord r;
    r.decision = StoredDecision{Verdict::kUncertain, 5, 11, i, "votes"};
    auto id = store->InsertTrial(task->id, testing::RandomTrace("w" + std::to_string(i), 200, i), r);
    if (!id) return std::fprintf(stderr, "writer: %s\n", id.error().ToString().c_str()), 12;
    auto s = store->RecordLabel(*id, i % 2 ? Label::kPositive : Label::kNegative,
                                LabelSource::kHeightCheck, NowUnixMs());
    if (!s) return std::fprintf(stderr, "writer: %s\n", s.error().ToString().c_str()), 13;
  }
  return 0;
}

int ReaderMain(const std::string& db, int reader) {
  StoreOpenOptions o;
  o.read_only = reader % 2 == 0;  // read-only and read-write connections alike
  int64_t last = -1;
  for (int iteration = 0; iteration < 100000; ++iteration) {
    // Reopen now and then: opening must also work while the writer is busy.
    auto store = TrialStore::Open(db, o);
    if (!store) return std::fprintf(stderr, "reader %d: %s\n", reader, store.error().ToString().c_str()), 20;
    for (int j = 0; j < 10; ++j) {
      auto stats = store->Stats();
      if (!stats) return std::fprintf(stderr, "reader %d: %s\n", reader, stats.error().ToString().c_str()), 21;
      if (stats->trials < last) {
        return std::fprintf(stderr, "reader %d: trials went from %lld to %lld\n", reader,
                            static_cast<long long>(last), static_cast<long long>(stats->trials)), 22;
      }
      last = stats->trials;
      auto list = store->ListTrials(stats->tasks.at(0).task.id, std::max<int64_t>(0, last - 5), 5);
      if (!list) return std::fprintf(stderr, "reader %d: %s\n", reader, list.error().ToString().c_str()), 23;
      for (const auto& s : *list) {
        auto t = store->GetTrial(s.id);
        if (!t) return std::fprintf(stderr, "reader %d: %s\n", reader, t.error().ToString().c_str()), 24;
        if (t->trace.num_samples() != 200 || t->trace.channels.size() != 7) {
          return std::fprintf(stderr, "reader %d: trial %lld incomplete\n", reader,
                              static_cast<long long>(s.id)), 25;
        }
      }
      if (stats->labels == kTrials) return 0;  // the writer is done and every label is visible
    }
  }
  return std::fprintf(stderr, "reader %d: never saw the writer finish\n", reader), 26;
}

TEST(StoreConcurrencyTest, OneWriterAndSeveralReaderProcesses) {
  TempDir dir;
  const std::string db = (dir / "conc.db").string();
  {
    auto store = TrialStore::Open(db);
    ASSERT_TRUE(store);
    ASSERT_TRUE(store->EnsureTask("conc", FeatureParams{}));
  }  // no connection may cross fork()
  std::vector<pid_t> pids;
  for (int r = 0; r < kReaders; ++r) {
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) _exit(ReaderMain(db, r));
    pids.push_back(pid);
  }
  const pid_t writer = fork();
  ASSERT_GE(writer, 0);
  if (writer == 0) _exit(WriterMain(db));
  int status = 0;
  ASSERT_EQ(waitpid(writer, &status, 0), writer);
  const bool writer_ok = WIFEXITED(status) && WEXITSTATUS(status) == 0;
  EXPECT_TRUE(writer_ok) << "writer exit status " << status;
  // A reader stops once it has seen every label; if the writer failed, it never will.
  for (size_t i = 0; i < pids.size(); ++i) {
    if (!writer_ok) kill(pids[i], SIGKILL);
    ASSERT_EQ(waitpid(pids[i], &status, 0), pids[i]);
    ASSERT_TRUE(WIFEXITED(status)) << "reader " << i << " status " << status;
    EXPECT_EQ(WEXITSTATUS(status), 0) << "reader " << i;
  }
  auto store = TrialStore::Open(db);
  ASSERT_TRUE(store);
  auto stats = store->Stats();
  EXPECT_EQ(stats->trials, kTrials);
  EXPECT_EQ(stats->labels, kTrials);
  EXPECT_EQ(*store->IntegrityCheck(), "ok");
}

TEST(StoreConcurrencyTest, AWriterBlockedBeyondTheBusyTimeoutIsUnavailable) {
  TempDir dir;
  const std::string db = (dir / "busy.db").string();
  auto holder = TrialStore::Open(db);
  ASSERT_TRUE(holder);
  auto task = holder->EnsureTask("t", FeatureParams{});
  StoreOpenOptions o;
  o.busy_timeout_ms = 50;
  auto other = TrialStore::Open(db, o);
  ASSERT_TRUE(other);
  // Hold the write lock from the first connection inside a ForEachTrial callback-free
  // path: a raw write transaction through a third connection.
  sqlite3* raw = nullptr;
  ASSERT_EQ(sqlite3_open(db.c_str(), &raw), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(raw, "BEGIN IMMEDIATE", nullptr, nullptr, nullptr), SQLITE_OK);
  auto r = other->InsertTrial(*task, testing::RandomTrace("x", 10, 1), {});
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kUnavailable) << r.error().ToString();
  sqlite3_exec(raw, "ROLLBACK", nullptr, nullptr, nullptr);
  sqlite3_close(raw);
  EXPECT_TRUE(other->InsertTrial(*task, testing::RandomTrace("x", 10, 1), {}));
}

}  // namespace
}  // namespace forceverify
