// Trial store throughput: durable single-trial inserts, durable label commits, batched
// imports, and the open-and-rebuild time of a store of 100k synthetic trials.
//
//   build/bench/fv_store_bench --benchmark_filter=. [--benchmark_min_time=...]
//
// Files go to $FV_BENCH_DIR (default /tmp). The 100k store is generated once and reused
// (fv_store_bench_<n>.db); delete it to regenerate. Results: docs/BENCHMARKS.md ("## Store").
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>

#include "forceverify/store.h"

namespace forceverify {
namespace {

std::filesystem::path BenchDir() {
  const char* d = std::getenv("FV_BENCH_DIR");
  return d != nullptr ? std::filesystem::path(d) : std::filesystem::temp_directory_path();
}

// A synthetic insertion: fz with a class-dependent step plus noise, `samples` long, plus
// (with six_axes) five further channels as a cell records them.
Trace SyntheticTrace(int64_t i, int samples, bool six_axes, Label* label) {
  std::mt19937_64 rng(static_cast<uint64_t>(i) * 0x9E3779B97F4A7C15ull + 1);
  std::normal_distribution<double> noise(0.0, 0.8);
  const bool positive = (rng() % 100) < 42;
  *label = positive ? Label::kPositive : Label::kNegative;
  Trace t;
  t.id = "syn_" + std::to_string(i);
  t.sample_rate_hz = 500.0;
  t.start_time_s = 1.7e9 + static_cast<double>(i) * 45.0;
  const double contact = samples * (positive ? 0.45 : 0.40);
  const double plateau = positive ? 2.0 : 12.0;
  const int channels = six_axes ? 6 : 1;
  const char* names[] = {"fz", "fx", "fy", "mx", "my", "mz"};
  for (int c = 0; c < channels; ++c) {
    std::vector<double> v(samples);
    for (int s = 0; s < samples; ++s) {
      const double level = c == 0 && s > contact ? plateau + 15.0 * std::exp(-(s - contact) / 20.0) : 0.0;
      v[s] = -3.2 + level + noise(rng);
    }
    t.channel_names.push_back(names[c]);
    t.channels.push_back(std::move(v));
  }
  return t;
}

TrialStore FreshStore(const std::string& name) {
  const auto path = BenchDir() / name;
  for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(path.string() + suffix);
  auto store = TrialStore::Open(path);
  if (!store) std::abort();
  return std::move(*store);
}

// One durable transaction per trial (6 axes x 1000 samples = 48 kB of samples).
void BM_InsertTrialDurable(benchmark::State& state) {
  TrialStore store = FreshStore("fv_store_bench_insert.db");
  const int64_t task = *store.EnsureTask("bench", FeatureParams{});
  Label label;
  const Trace trace = SyntheticTrace(1, 1000, true, &label);
  TrialRecord r;
  r.decision = StoredDecision{Verdict::kUncertain, 9, 11, 100, "votes 9/11 < l=100%"};
  r.label = StoredLabel{label, LabelSource::kHeightCheck, NowUnixMs(), ""};
  for (auto _ : state) {
    auto id = store.InsertTrial(task, trace, r);
    if (!id) state.SkipWithError(id.error().ToString().c_str());
  }
  state.SetItemsProcessed(state.iterations());
  state.SetBytesProcessed(state.iterations() * 6 * 1000 * 8);
}
BENCHMARK(BM_InsertTrialDurable)->Unit(benchmark::kMillisecond)->UseRealTime();

// One durable (fsync'd) commit per label.
void BM_RecordLabelDurable(benchmark::State& state) {
  TrialStore store = FreshStore("fv_store_bench_label.db");
  const int64_t task = *store.EnsureTask("bench", FeatureParams{});
  std::vector<Trial> trials(20000);
  Label label;
  for (size_t i = 0; i < trials.size(); ++i) trials[i].trace = SyntheticTrace(i, 50, false, &label);
  auto ids = store.InsertTrials(task, trials, LabelSource::kImport);
  if (!ids) std::abort();
  size_t next = 0;
  for (auto _ : state) {
    if (next == ids->size()) {
      state.SkipWithError("out of unlabelled trials");
      break;
    }
    auto s = store.RecordLabel((*ids)[next++], Label::kPositive, LabelSource::kHeightCheck,
                               NowUnixMs());
    if (!s) state.SkipWithError(s.error().ToString().c_str());
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_RecordLabelDurable)->Unit(benchmark::kMillisecond)->UseRealTime();

// An import: 1000 six-axis trials in one transaction.
void BM_InsertTrialsBatch1000(benchmark::State& state) {
  TrialStore store = FreshStore("fv_store_bench_batch.db");
  const int64_t task = *store.EnsureTask("bench", FeatureParams{});
  std::vector<Trial> trials(1000);
  for (size_t i = 0; i < trials.size(); ++i) {
    Label label;
    trials[i].trace = SyntheticTrace(i, 1000, true, &label);
    trials[i].label = label;
  }
  for (auto _ : state) {
    auto ids = store.InsertTrials(task, trials, LabelSource::kImport);
    if (!ids) state.SkipWithError(ids.error().ToString().c_str());
  }
  state.SetItemsProcessed(state.iterations() * trials.size());
}
BENCHMARK(BM_InsertTrialsBatch1000)->Unit(benchmark::kMillisecond)->UseRealTime();

// A store as a long-running cell leaves it: n processed instances (fz, 1000 samples =
// 2 s at 500 Hz), the first 20 and then every 4th one verified (uncertain + label), the
// others decided with the verifier's vote. Generated once.
std::filesystem::path CellStore(int64_t n) {
  const auto path = BenchDir() / ("fv_store_bench_" + std::to_string(n) + ".db");
  {
    auto existing = TrialStore::Open(path);
    if (existing) {
      auto task = existing->GetTask("cell");
      if (task && *existing->CountTrials(task->id) == n) return path;
    }
  }
  for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(path.string() + suffix);
  auto store = TrialStore::Open(path);
  if (!store) std::abort();
  const int64_t task = *store->EnsureTask("cell", FeatureParams{});
  int64_t base = 0;
  std::vector<Trace> traces;
  std::vector<TrialRecord> records;
  for (int64_t i = 0; i < n; ++i) {
    Label label;
    Trace trace = SyntheticTrace(i, 1000, false, &label);
    TrialRecord r;
    r.truth = label;
    const bool verified = i < 20 || i % 4 == 0;
    if (verified) {
      r.decision = StoredDecision{Verdict::kUncertain, 6, 11, base, "votes 6/11 < l=100%"};
      r.label = StoredLabel{label, LabelSource::kSimulator, 0, ""};
      ++base;
    } else {
      r.decision = StoredDecision{label == Label::kPositive ? Verdict::kPositive : Verdict::kNegative,
                                  label == Label::kPositive ? 11 : 0, 11, base, ""};
    }
    traces.push_back(std::move(trace));
    records.push_back(std::move(r));
    if (traces.size() == 5000 || i + 1 == n) {  // batched: generation is not what we measure
      if (!store->InsertTrialRecords(task, traces, records)) std::abort();
      traces.clear();
      records.clear();
    }
  }
  return path;
}

void BM_OpenAndRebuild(benchmark::State& state) {
  const int64_t n = state.range(0);
  const auto path = CellStore(n);
  VerifierOptions options;  // the paper's: fz, savgol 15:2, reduce 10, k = 11, refit every 20
  int64_t replayed = 0;
  for (auto _ : state) {
    auto store = TrialStore::Open(path);
    if (!store) {
      state.SkipWithError(store.error().ToString().c_str());
      break;
    }
    auto task = store->GetTask("cell");
    TrialStore::RebuildInfo info;
    auto verifier = store->RebuildVerifier(task->id, options, &info);
    if (!verifier) {
      state.SkipWithError(verifier.error().ToString().c_str());
      break;
    }
    replayed = info.replayed;
    benchmark::DoNotOptimize(verifier->base().size());
  }
  state.counters["trials"] = static_cast<double>(replayed);
  state.counters["file_MB"] = static_cast<double>(std::filesystem::file_size(path)) / 1e6;
}
BENCHMARK(BM_OpenAndRebuild)->Arg(10000)->Arg(100000)->Unit(benchmark::kSecond)->UseRealTime()->Iterations(1);

}  // namespace
}  // namespace forceverify

BENCHMARK_MAIN();
