// Helper of crash_test.cc: labels the unlabelled trials of task "crash" in id order and
// prints "ack <trial id>" (flushed) after each RecordLabel returned, i.e. after its commit
// is durable. The test SIGKILLs it at random points and checks every acknowledged label.
// Usage: store_crash_writer DB
#include <cstdio>

#include "forceverify/store.h"

int main(int argc, char** argv) {
  using namespace forceverify;
  if (argc != 2) {
    std::fprintf(stderr, "usage: store_crash_writer DB\n");
    return 2;
  }
  auto store = TrialStore::Open(argv[1]);
  if (!store) {
    std::fprintf(stderr, "store_crash_writer: %s\n", store.error().ToString().c_str());
    return 1;
  }
  auto task = store->GetTask("crash");
  if (!task) {
    std::fprintf(stderr, "store_crash_writer: %s\n", task.error().ToString().c_str());
    return 1;
  }
  auto trials = store->ListTrials(task->id);
  if (!trials) {
    std::fprintf(stderr, "store_crash_writer: %s\n", trials.error().ToString().c_str());
    return 1;
  }
  for (const StoredTrialSummary& t : *trials) {
    if (t.label) continue;
    // The label is a function of the id, so the test knows what each ack must have stored.
    const Label label = t.id % 3 == 0 ? Label::kPositive : Label::kNegative;
    auto s = store->RecordLabel(t.id, label, LabelSource::kHeightCheck, NowUnixMs(), "crash test");
    if (!s) {
      std::fprintf(stderr, "store_crash_writer: %s\n", s.error().ToString().c_str());
      return 1;
    }
    std::printf("ack %lld\n", static_cast<long long>(t.id));
    std::fflush(stdout);
  }
  std::printf("done\n");
  std::fflush(stdout);
  return 0;
}
