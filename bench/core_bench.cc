// Benchmarks of the numeric core: features of one trace, and one decision
// (features + exact k-NN + l-Value vote) against bases of 1k, 10k and 100k trials.
// Run: build-*/bench/fv_core_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdlib>
#include <random>
#include <vector>

#include "forceverify/decision.h"
#include "forceverify/neighbors.h"
#include "forceverify/signal.h"

namespace forceverify {
namespace {

// A force-shaped Fz trace of `n` samples at 500 Hz: contact ramp, peak, relaxation, noise.
Trace MakeTrace(size_t n, uint32_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.4);
  Trace trace;
  trace.id = "bench";
  trace.sample_rate_hz = 500.0;
  std::vector<double> fz(n);
  for (size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / trace.sample_rate_hz;
    const double ramp = t < 0.5 ? 0.0 : (t < 1.2 ? -25.0 * std::pow((t - 0.5) / 0.7, 1.5) : 0.0);
    const double relax = t < 1.2 ? 0.0 : -25.0 * std::exp(-(t - 1.2) / 0.05) - 2.0;
    fz[i] = ramp + relax + noise(rng);
  }
  if (!trace.SetChannel("fz", std::move(fz))) std::abort();
  return trace;
}

// A base of `n` trials with the features of perturbed traces (dimension 100).
NeighborIndex MakeBase(Metric metric, size_t n) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0.0, 1.0);
  const Trace proto = MakeTrace(1000, 1);
  const std::vector<double> base = *ExtractFeatures(proto, FeatureParams{});
  NeighborIndex index(metric, base.size());
  std::vector<double> x(base.size());
  for (size_t i = 0; i < n; ++i) {
    for (size_t j = 0; j < x.size(); ++j) x[j] = base[j] + noise(rng);
    if (!index.Add(static_cast<int64_t>(i), x, i % 3 == 0 ? Label::kNegative : Label::kPositive)) {
      std::abort();
    }
  }
  return index;
}

void BM_FeaturesOneTrace1000(benchmark::State& state) {
  const Trace trace = MakeTrace(1000, 3);
  const FeatureParams params;  // fz, whole trace, savgol 15:2, reduce 10 -> 100 features
  for (auto _ : state) {
    auto features = ExtractFeatures(trace, params);
    benchmark::DoNotOptimize(features);
  }
}
BENCHMARK(BM_FeaturesOneTrace1000);

// One decision: features of a 1000-sample trace, k = 11 search, l = 100% vote.
void BM_Decision(benchmark::State& state, MetricKind kind) {
  const NeighborIndex index = MakeBase(Metric{kind, 2.0}, static_cast<size_t>(state.range(0)));
  const Trace trace = MakeTrace(1000, 5);
  const LValueRule rule(100.0);
  for (auto _ : state) {
    auto features = ExtractFeatures(trace, FeatureParams{});
    auto neighbors = index.Search(*features, 11);
    Decision decision = rule.Decide(std::move(*neighbors));
    benchmark::DoNotOptimize(decision);
  }
  state.counters["base"] = static_cast<double>(index.size());
}
BENCHMARK_CAPTURE(BM_Decision, cosine, MetricKind::kCosine)
    ->Arg(1000)->Arg(10000)->Arg(100000)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_Decision, euclidean, MetricKind::kEuclidean)
    ->Arg(1000)->Arg(10000)->Arg(100000)->Unit(benchmark::kMicrosecond);

// The search alone (no features, no vote), to split the decision's time.
void BM_SearchOnly(benchmark::State& state, MetricKind kind) {
  const NeighborIndex index = MakeBase(Metric{kind, 2.0}, static_cast<size_t>(state.range(0)));
  const std::vector<double> query = *ExtractFeatures(MakeTrace(1000, 5), FeatureParams{});
  for (auto _ : state) {
    auto neighbors = index.Search(query, 11);
    benchmark::DoNotOptimize(neighbors);
  }
}
BENCHMARK_CAPTURE(BM_SearchOnly, cosine, MetricKind::kCosine)
    ->Arg(10000)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_SearchOnly, euclidean, MetricKind::kEuclidean)
    ->Arg(10000)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace forceverify

BENCHMARK_MAIN();
