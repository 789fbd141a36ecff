// Durability: a writer process is SIGKILLed at random points while it commits 1,000 labels;
// every label it acknowledged must be in the store afterwards, and the file must pass
// PRAGMA integrity_check.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <random>
#include <set>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "forceverify/store.h"
#include "store/store_test_util.h"

extern char** environ;

namespace forceverify {
namespace {

using testing::TempDir;

constexpr int kLabels = 1000;

struct Child {
  pid_t pid = -1;
  FILE* out = nullptr;
};

Child SpawnWriter(const std::string& db) {
  int fds[2];
  EXPECT_EQ(pipe(fds), 0);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, fds[1], STDOUT_FILENO);
  posix_spawn_file_actions_addclose(&actions, fds[0]);
  posix_spawn_file_actions_addclose(&actions, fds[1]);
  const std::string exe = FV_STORE_CRASH_WRITER;
  char* argv[] = {const_cast<char*>(exe.c_str()), const_cast<char*>(db.c_str()), nullptr};
  Child c;
  EXPECT_EQ(posix_spawn(&c.pid, exe.c_str(), &actions, nullptr, argv, environ), 0) << exe;
  posix_spawn_file_actions_destroy(&actions);
  close(fds[1]);
  c.out = fdopen(fds[0], "r");
  return c;
}

TEST(StoreCrashTest, EveryAcknowledgedLabelSurvivesSigkill) {
  TempDir dir;
  const std::string db = (dir / "crash.db").string();
  {
    auto store = TrialStore::Open(db);
    ASSERT_TRUE(store) << store.error().ToString();
    auto task = store->EnsureTask("crash", FeatureParams{});
    ASSERT_TRUE(task);
    std::vector<Trial> trials(kLabels);
    for (int i = 0; i < kLabels; ++i) trials[i].trace = testing::RandomTrace("c" + std::to_string(i), 16, i);
    ASSERT_TRUE(store->InsertTrials(*task, trials, LabelSource::kImport));
  }

  std::mt19937_64 rng(20261213);
  std::set<long long> acked;
  int kills = 0;
  bool done = false;
  for (int round = 0; round < 40 && !done; ++round) {
    Child c = SpawnWriter(db);
    ASSERT_NE(c.out, nullptr);
    // Kill after a random number of acks, then a random extra delay so the kill also lands
    // inside a commit, between commits, or during open / WAL recovery.
    const int acks_before_kill = kills < 20 ? static_cast<int>(rng() % 60) : 1 << 30;
    const int delay_us = static_cast<int>(rng() % 4000);
    int seen = 0;
    char line[64];
    while (seen < acks_before_kill && std::fgets(line, sizeof line, c.out) != nullptr) {
      long long id = 0;
      if (std::sscanf(line, "ack %lld", &id) == 1) {
        acked.insert(id);
        ++seen;
      } else if (std::string(line) == "done\n") {
        done = true;
        break;
      }
    }
    if (!done && kills < 20) {
      std::this_thread::sleep_for(std::chrono::microseconds(delay_us));
      kill(c.pid, SIGKILL);
      ++kills;
      // Acks printed before the kill took effect count too: drain the pipe.
      while (std::fgets(line, sizeof line, c.out) != nullptr) {
        long long id = 0;
        if (std::sscanf(line, "ack %lld", &id) == 1) acked.insert(id);
        if (std::string(line) == "done\n") done = true;
      }
    }
    fclose(c.out);
    int status = 0;
    waitpid(c.pid, &status, 0);
    if (!WIFSIGNALED(status)) {
      ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "writer failed, status " << status;
    }
  }
  EXPECT_EQ(kills, 20);
  ASSERT_TRUE(done) << "the writer never finished";

  auto store = TrialStore::Open(db);
  ASSERT_TRUE(store) << store.error().ToString();
  auto check = store->IntegrityCheck();
  ASSERT_TRUE(check);
  EXPECT_EQ(*check, "ok");
  // A kill between a commit and its "ack" line leaves a stored label that was never
  // acknowledged (the next writer skips it): at most one per kill.
  EXPECT_LE(acked.size(), static_cast<size_t>(kLabels));
  EXPECT_GE(acked.size(), static_cast<size_t>(kLabels - kills));
  int missing = 0;
  for (long long id : acked) {
    auto t = store->GetTrial(id);
    ASSERT_TRUE(t) << t.error().ToString();
    if (!t->label) {
      ++missing;
      continue;
    }
    EXPECT_EQ(t->label->label, id % 3 == 0 ? Label::kPositive : Label::kNegative) << id;
    auto history = store->LabelHistory(id);
    ASSERT_TRUE(history);
    EXPECT_EQ(history->size(), 1u) << "trial " << id << " labelled twice";
  }
  EXPECT_EQ(missing, 0);
  auto stats = store->Stats();
  ASSERT_TRUE(stats);
  EXPECT_EQ(stats->labels, kLabels);      // the imported trials had no label
  EXPECT_EQ(stats->audit_rows, kLabels);  // and no label was written twice
}

}  // namespace
}  // namespace forceverify
