// The experiments' engines: distance table, online replay, Table I, Table II, heatmaps.
#include "forceverify/experiment.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <mutex>
#include <random>
#include <thread>

#include <fmt/format.h>

namespace forceverify {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

int ThreadCount(int requested, size_t work) {
  int t = requested > 0 ? requested : static_cast<int>(std::thread::hardware_concurrency());
  t = std::max(t, 1);
  return static_cast<int>(std::min<size_t>(static_cast<size_t>(t), std::max<size_t>(work, 1)));
}

// Runs fn(i) for i in [0, count) on `threads` threads; reports progress after each item.
void ParallelFor(size_t count, int threads, const std::function<void(size_t)>& fn,
                 const ProgressFn& progress = {}, size_t progress_offset = 0,
                 size_t progress_total = 0) {
  std::atomic<size_t> next{0};
  std::atomic<size_t> done{0};
  std::mutex progress_mutex;
  auto worker = [&] {
    for (size_t i = next++; i < count; i = next++) {
      fn(i);
      size_t d = ++done;
      if (progress) {
        std::lock_guard lock(progress_mutex);
        progress(progress_offset + d, progress_total ? progress_total : count);
      }
    }
  };
  int t = ThreadCount(threads, count);
  if (t == 1) {
    worker();
    return;
  }
  std::vector<std::thread> pool;
  for (int i = 0; i < t; ++i) pool.emplace_back(worker);
  for (auto& th : pool) th.join();
}

// Unbiased integer in [0, bound] from a 64-bit engine (rejection sampling).
uint64_t UniformUpTo(std::mt19937_64& rng, uint64_t bound) {
  if (bound == std::numeric_limits<uint64_t>::max()) return rng();
  const uint64_t range = bound + 1;
  const uint64_t limit = std::numeric_limits<uint64_t>::max() -
                         (std::numeric_limits<uint64_t>::max() % range + 1) % range;
  uint64_t v;
  do {
    v = rng();
  } while (v > limit);
  return v % range;
}

double NanMeanAdd(double sum, int count) { return count > 0 ? sum / count : kNaN; }

Result<double> LValueOf(const std::string& spec) {
  auto rule = ParseDecisionRule(spec);
  if (!rule) return std::unexpected(rule.error());
  const auto* lvalue = dynamic_cast<const LValueRule*>(rule->get());
  if (lvalue == nullptr) {
    return InvalidArgument(fmt::format(
        "experiment: rule '{}': the replay engine supports l-Value rules only (use the Verifier "
        "for calibrated gates)",
        spec));
  }
  return lvalue->l_percent();
}

std::string LSpec(double l) { return fmt::format("lvalue:{}", l); }

// Collects the k nearest members of a model (member position `pos_of(j)` in [0, size) or
// negative) to query q, ties at equal distance going to the lower position.
struct Candidate {
  double d;
  int64_t pos;
  uint32_t j;
};

template <typename PosOf>
void KNearest(const DistanceTable& table, uint32_t q, int k, PosOf pos_of,
              std::vector<Candidate>& cand) {
  cand.clear();
  double dk = std::numeric_limits<double>::infinity();
  int found = 0;
  for (uint32_t j : table.order(q)) {
    const double d = table.key(q, j);
    if (found >= k && d > dk) break;
    const int64_t p = pos_of(j);
    if (p < 0) continue;
    cand.push_back({d, p, j});
    if (++found == k) dk = d;
  }
  if (cand.size() > static_cast<size_t>(k)) {
    std::stable_sort(cand.begin(), cand.end(), [](const Candidate& a, const Candidate& b) {
      return a.d < b.d || (a.d == b.d && a.pos < b.pos);
    });
    cand.resize(static_cast<size_t>(k));
  }
}

}  // namespace

Verdict LValueVerdict(int positive_votes, int k, double l_percent) {
  if (k <= 0) return Verdict::kUncertain;
  const int majority = std::max(positive_votes, k - positive_votes);
  const double needed = l_percent * k;
  if (100.0 * majority >= needed - 1e-12 * std::abs(needed)) {
    return positive_votes > k - positive_votes ? Verdict::kPositive : Verdict::kNegative;
  }
  return Verdict::kUncertain;
}

size_t FeatureSet::positives() const {
  return static_cast<size_t>(std::count(y.begin(), y.end(), Label::kPositive));
}

Result<FeatureSet> ComputeFeatures(std::span<const Trial> trials, const FeatureParams& params,
                                   std::string source) {
  if (auto st = params.Validate(); !st) return std::unexpected(st.error());
  FeatureSet out;
  out.params = params;
  out.source = std::move(source);
  for (size_t i = 0; i < trials.size(); ++i) {
    const Trial& t = trials[i];
    if (!t.label) {
      return InvalidArgument(
          fmt::format("experiment: trial '{}' (#{}) has no label; experiments need labelled data",
                      t.trace.id, i));
    }
    auto f = ExtractFeatures(t.trace, params);
    if (!f) return std::unexpected(f.error());
    if (!out.x.empty() && f->size() != out.x.front().size()) {
      return InvalidArgument(fmt::format(
          "experiment: trial '{}' has {} features, trial '{}' has {}; all traces must give "
          "equally long feature vectors",
          t.trace.id, f->size(), out.ids.front(), out.x.front().size()));
    }
    out.ids.push_back(t.trace.id);
    out.x.push_back(std::move(*f));
    out.y.push_back(*t.label);
  }
  return out;
}

Result<DistanceTable> DistanceTable::Build(const FeatureSet& features, const Metric& metric,
                                           int threads) {
  const size_t n = features.size();
  if (n == 0) return InvalidArgument("experiment: the dataset has no trials");
  const size_t dim = features.dim();
  if (metric.kind == MetricKind::kMinkowski && !(metric.p >= 1.0)) {
    return InvalidArgument(fmt::format("experiment: minkowski p must be >= 1, got {}", metric.p));
  }
  for (size_t i = 0; i < n; ++i) {
    if (features.x[i].size() != dim) {
      return InvalidArgument(fmt::format("experiment: trial '{}' has {} features, expected {}",
                                         features.ids[i], features.x[i].size(), dim));
    }
    for (size_t c = 0; c < dim; ++c) {
      if (!std::isfinite(features.x[i][c])) {
        return InvalidArgument(fmt::format("experiment: trial '{}' feature {} is not finite ({})",
                                           features.ids[i], c, features.x[i][c]));
      }
    }
  }
  DistanceTable t;
  t.n_ = n;
  t.metric_ = metric;
  t.d_.assign(n * n, 0.0);
  t.order_.resize(n * n);

  // Cosine: rows scaled to unit norm as sklearn.preprocessing.normalize does (a row with
  // norm < 10*eps is left unscaled), distance 1 - dot clipped to [0, 2].
  std::vector<double> unit;
  if (metric.kind == MetricKind::kCosine) {
    unit.resize(n * dim);
    for (size_t i = 0; i < n; ++i) {
      double s = 0;
      for (double v : features.x[i]) s += v * v;
      double norm = std::sqrt(s);
      if (norm < 10 * std::numeric_limits<double>::epsilon()) norm = 1.0;
      for (size_t c = 0; c < dim; ++c) unit[i * dim + c] = features.x[i][c] / norm;
    }
  }
  // The same arithmetic as NeighborIndex's kernel (four accumulators), so keys are equal
  // bit for bit and neighbour order and ties match the Verifier's.
  const int ip = metric.p >= 1.0 && metric.p <= 8.0 && metric.p == std::floor(metric.p)
                     ? static_cast<int>(metric.p)
                     : 0;
  auto pair_distance = [&](size_t i, size_t j) {
    const bool cos = metric.kind == MetricKind::kCosine;
    const double* a = cos ? unit.data() + i * dim : features.x[i].data();
    const double* b = cos ? unit.data() + j * dim : features.x[j].data();
    double acc0 = 0.0, acc1 = 0.0, acc2 = 0.0, acc3 = 0.0;
    size_t c = 0;
    switch (metric.kind) {
      case MetricKind::kCosine:
        for (; c + 4 <= dim; c += 4) {
          acc0 += a[c] * b[c];
          acc1 += a[c + 1] * b[c + 1];
          acc2 += a[c + 2] * b[c + 2];
          acc3 += a[c + 3] * b[c + 3];
        }
        for (; c < dim; ++c) acc0 += a[c] * b[c];
        return std::clamp(1.0 - ((acc0 + acc1) + (acc2 + acc3)), 0.0, 2.0);
      case MetricKind::kEuclidean:
        for (; c + 4 <= dim; c += 4) {
          const double d0 = a[c] - b[c], d1 = a[c + 1] - b[c + 1];
          const double d2 = a[c + 2] - b[c + 2], d3 = a[c + 3] - b[c + 3];
          acc0 += d0 * d0;
          acc1 += d1 * d1;
          acc2 += d2 * d2;
          acc3 += d3 * d3;
        }
        for (; c < dim; ++c) {
          const double d = a[c] - b[c];
          acc0 += d * d;
        }
        return (acc0 + acc1) + (acc2 + acc3);
      case MetricKind::kManhattan:
        for (; c + 4 <= dim; c += 4) {
          acc0 += std::abs(a[c] - b[c]);
          acc1 += std::abs(a[c + 1] - b[c + 1]);
          acc2 += std::abs(a[c + 2] - b[c + 2]);
          acc3 += std::abs(a[c + 3] - b[c + 3]);
        }
        for (; c < dim; ++c) acc0 += std::abs(a[c] - b[c]);
        return (acc0 + acc1) + (acc2 + acc3);
      case MetricKind::kMinkowski:
        for (; c < dim; ++c) {
          const double v = std::abs(a[c] - b[c]);
          if (ip == 0) {
            acc0 += std::pow(v, metric.p);
          } else {
            double r = v;
            for (int e = 1; e < ip; ++e) r *= v;
            acc0 += r;
          }
        }
        return acc0;
    }
    return acc0;
  };
  ParallelFor(n, threads, [&](size_t i) {
    for (size_t j = i; j < n; ++j) {
      const double d = pair_distance(i, j);
      t.d_[i * n + j] = d;
      t.d_[j * n + i] = d;
    }
  });
  ParallelFor(n, threads, [&](size_t i) {
    uint32_t* o = t.order_.data() + i * n;
    for (size_t j = 0; j < n; ++j) o[j] = static_cast<uint32_t>(j);
    const double* row = t.d_.data() + i * n;
    std::sort(o, o + n, [row](uint32_t a, uint32_t b) {
      return row[a] < row[b] || (row[a] == row[b] && a < b);
    });
  });
  return t;
}

double DistanceTable::distance(size_t i, size_t j) const {
  const double k = key(i, j);
  switch (metric_.kind) {
    case MetricKind::kEuclidean:
      return std::sqrt(k);
    case MetricKind::kMinkowski:
      return metric_.p == 1.0 ? k : std::pow(k, 1.0 / metric_.p);
    default:
      return k;
  }
}

std::vector<uint32_t> ShuffledOrder(size_t n, uint64_t seed) {
  std::vector<uint32_t> order(n);
  for (size_t i = 0; i < n; ++i) order[i] = static_cast<uint32_t>(i);
  std::mt19937_64 rng(seed);
  for (size_t i = n; i > 1; --i) {
    const size_t j = static_cast<size_t>(UniformUpTo(rng, i - 1));
    std::swap(order[i - 1], order[j]);
  }
  return order;
}

Result<OnlineRun> ReplayOnline(const DistanceTable& table, std::span<const Label> labels,
                               std::span<const uint32_t> order, const VerifierOptions& options) {
  if (auto st = options.Validate(); !st) return std::unexpected(st.error());
  if (!(options.metric == table.metric())) {
    return InvalidArgument(fmt::format("experiment: options metric {} != distance table metric {}",
                                       options.metric.ToString(), table.metric().ToString()));
  }
  if (labels.size() != table.size()) {
    return InvalidArgument(fmt::format("experiment: {} labels for a table of {} trials",
                                       labels.size(), table.size()));
  }
  auto l_or = LValueOf(options.rule);
  if (!l_or) return std::unexpected(l_or.error());
  const double l_percent = *l_or;

  const size_t n = table.size();
  const int k = options.k;
  const int64_t min_total = std::max(options.bootstrap_min_total, options.k);
  const int64_t min_class = options.min_per_class();

  OnlineRun run;
  run.order.assign(order.begin(), order.end());
  run.trials.reserve(order.size());
  run.window.reserve(order.size());

  std::vector<int64_t> base_pos(n, -1);  // position in the base (verification order)
  int64_t base_size = 0, model_size = 0, base_pos_count = 0, base_neg_count = 0;
  bool bootstrapping = true;
  int64_t since_refit = 0;
  std::vector<Candidate> cand;
  cand.reserve(static_cast<size_t>(k) + 8);

  // Sliding window sums.
  struct Entry {
    bool verified;
    int8_t decided;  // -1 none, 0 negative, 1 positive
    Label truth;
  };
  std::vector<Entry> ring(static_cast<size_t>(options.window));
  int64_t w_size = 0, w_verified = 0, w_tp = 0, w_fp = 0, w_fn = 0;
  size_t ring_head = 0;

  Counters& c = run.counters;
  for (uint32_t q : order) {
    if (q >= n) {
      return InvalidArgument(fmt::format("experiment: order index {} out of range (n = {})", q, n));
    }
    if (base_pos[q] >= 0) {
      return InvalidArgument(fmt::format("experiment: trial index {} repeated in the order", q));
    }
    ReplayTrial rt;
    rt.index = q;
    if (!bootstrapping && model_size >= k) {
      KNearest(table, q, k,
               [&](uint32_t j) { return base_pos[j] < model_size ? base_pos[j] : int64_t{-1}; },
               cand);
      int pos_votes = 0;
      for (const auto& cd : cand) pos_votes += labels[cd.j] == Label::kPositive;
      rt.positive_votes = pos_votes;
      rt.k = static_cast<int>(cand.size());
      rt.verdict = LValueVerdict(pos_votes, rt.k, l_percent);
    }
    rt.verified = rt.verdict == Verdict::kUncertain;
    rt.bootstrap = bootstrapping;
    const Label truth = labels[q];

    // Record().
    ++c.processed;
    int8_t decided = -1;
    if (rt.verified) {
      if (bootstrapping) {
        ++c.bootstrap_verifications;
      } else {
        ++c.uncertain_verifications;
      }
      base_pos[q] = base_size++;
      (truth == Label::kPositive ? base_pos_count : base_neg_count)++;
    } else {
      ++c.decided;
      const bool pos = rt.verdict == Verdict::kPositive;
      decided = pos ? 1 : 0;
      if (pos && truth == Label::kPositive) ++c.tp;
      if (pos && truth == Label::kNegative) ++c.fp;
      if (!pos && truth == Label::kNegative) ++c.tn;
      if (!pos && truth == Label::kPositive) ++c.fn;
    }
    c.base_size = base_size;
    ++since_refit;
    bool refit = false;
    if (bootstrapping) {
      if (base_size >= min_total && base_pos_count >= min_class && base_neg_count >= min_class) {
        bootstrapping = false;
        refit = true;
      }
    } else if (options.refit == RefitPolicy::kImmediate) {
      refit = rt.verified;
    } else {
      refit = since_refit >= options.refit_every;
    }
    if (refit) {
      model_size = base_size;
      since_refit = 0;
      ++c.refits;
    }

    // Window.
    Entry e{rt.verified, decided, truth};
    auto add = [&](const Entry& x, int sign) {
      w_size += sign;
      if (x.verified) w_verified += sign;
      if (x.decided == 1 && x.truth == Label::kPositive) w_tp += sign;
      if (x.decided == 1 && x.truth == Label::kNegative) w_fp += sign;
      if (x.decided == 0 && x.truth == Label::kPositive) w_fn += sign;
    };
    if (w_size == options.window) add(ring[ring_head], -1);
    ring[ring_head] = e;
    ring_head = (ring_head + 1) % ring.size();
    add(e, +1);
    WindowStats ws;
    ws.size = w_size;
    ws.precision = w_tp + w_fp > 0 ? static_cast<double>(w_tp) / (w_tp + w_fp) : kNaN;
    ws.recall = w_tp + w_fn > 0 ? static_cast<double>(w_tp) / (w_tp + w_fn) : kNaN;
    ws.uncertain_share = static_cast<double>(w_verified) / w_size;
    ws.mean_cycle_time_s =
        options.cycle_time_s -
        options.verification_time_s * static_cast<double>(w_size - w_verified) / w_size;
    run.window.push_back(ws);
    run.trials.push_back(rt);
  }
  run.bootstrap_completed = !bootstrapping;
  return run;
}

OnlineSummary Summarize(std::span<const OnlineRun> runs, const VerifierOptions& options,
                        double l_percent) {
  OnlineSummary s;
  s.l_percent = l_percent;
  s.k = options.k;
  s.metric = options.metric;
  s.runs = static_cast<int>(runs.size());
  if (runs.empty()) return s;
  double psum = 0, rsum = 0;
  size_t len = 0;
  for (const auto& r : runs) len = std::max(len, r.window.size());
  std::vector<double> wp(len, 0), wu(len, 0), wc(len, 0);
  std::vector<int> wpn(len, 0), wn(len, 0);
  for (const auto& r : runs) {
    const Counters& c = r.counters;
    s.samples += c.processed;
    s.base_size += c.base_size;
    s.verifications += c.verifications();
    s.bootstrap_verifications += c.bootstrap_verifications;
    s.uncertain_verifications += c.uncertain_verifications;
    s.decided += c.decided;
    s.tp += c.tp;
    s.fp += c.fp;
    s.tn += c.tn;
    s.fn += c.fn;
    if (c.tp + c.fp > 0) {
      psum += static_cast<double>(c.tp) / (c.tp + c.fp);
      ++s.precision_runs;
    }
    if (c.tp + c.fn > 0) {
      rsum += static_cast<double>(c.tp) / (c.tp + c.fn);
      ++s.recall_runs;
    }
    if (!r.bootstrap_completed) ++s.bootstrap_incomplete_runs;
    for (size_t t = 0; t < r.window.size(); ++t) {
      const auto& w = r.window[t];
      if (!std::isnan(w.precision)) {
        wp[t] += w.precision;
        ++wpn[t];
      }
      wu[t] += w.uncertain_share;
      wc[t] += w.mean_cycle_time_s;
      ++wn[t];
    }
  }
  const double nr = static_cast<double>(runs.size());
  for (double* v : {&s.samples, &s.base_size, &s.verifications, &s.bootstrap_verifications,
                    &s.uncertain_verifications, &s.decided, &s.tp, &s.fp, &s.tn, &s.fn}) {
    *v /= nr;
  }
  s.precision = NanMeanAdd(psum, s.precision_runs);
  s.recall = NanMeanAdd(rsum, s.recall_runs);
  s.skipped = s.decided;
  s.seconds_saved = s.decided * options.verification_time_s;
  s.window_precision.resize(len);
  s.window_uncertain.resize(len);
  s.window_cycle_time.resize(len);
  for (size_t t = 0; t < len; ++t) {
    s.window_precision[t] = NanMeanAdd(wp[t], wpn[t]);
    s.window_uncertain[t] = NanMeanAdd(wu[t], wn[t]);
    s.window_cycle_time[t] = NanMeanAdd(wc[t], wn[t]);
  }
  return s;
}

Result<OnlineExperiment> RunOnlineExperiment(const FeatureSet& features,
                                             const OnlineExperimentOptions& options,
                                             const ProgressFn& progress) {
  auto table = DistanceTable::Build(features, options.verifier.metric, options.threads);
  if (!table) return std::unexpected(table.error());
  return RunOnlineExperiment(*table, features.y, options, progress);
}

Result<OnlineExperiment> RunOnlineExperiment(const DistanceTable& table,
                                             std::span<const Label> labels,
                                             const OnlineExperimentOptions& options,
                                             const ProgressFn& progress) {
  if (options.l_values.empty()) return InvalidArgument("experiment online: no l values given");
  if (options.runs < 1 && !options.given_order) {
    return InvalidArgument(fmt::format("experiment online: --runs must be >= 1, got {}",
                                       options.runs));
  }
  std::vector<VerifierOptions> per_l;
  for (double l : options.l_values) {
    if (!(l >= 0 && l <= 100)) {
      return InvalidArgument(fmt::format("experiment online: l = {} is outside [0, 100]", l));
    }
    VerifierOptions v = options.verifier;
    v.rule = LSpec(l);
    if (auto st = v.Validate(); !st) return std::unexpected(st.error());
    per_l.push_back(std::move(v));
  }
  const size_t n = table.size();
  const int runs = options.given_order ? 1 : options.runs;
  OnlineExperiment exp;
  exp.options = options;
  exp.runs.assign(per_l.size(), std::vector<OnlineRun>(static_cast<size_t>(runs)));
  const size_t total = per_l.size() * static_cast<size_t>(runs);
  std::vector<Error> errors(total);
  std::vector<char> failed(total, 0);
  ParallelFor(
      total, options.threads,
      [&](size_t job) {
        const size_t li = job / static_cast<size_t>(runs);
        const size_t r = job % static_cast<size_t>(runs);
        std::vector<uint32_t> order;
        uint64_t seed = 0;
        if (options.given_order) {
          order.resize(n);
          for (size_t i = 0; i < n; ++i) order[i] = static_cast<uint32_t>(i);
        } else {
          seed = options.seed + r;
          order = ShuffledOrder(n, seed);
        }
        auto run = ReplayOnline(table, labels, order, per_l[li]);
        if (!run) {
          errors[job] = run.error();
          failed[job] = 1;
          return;
        }
        run->seed = seed;
        run->given_order = options.given_order;
        exp.runs[li][r] = std::move(*run);
      },
      progress);
  for (size_t j = 0; j < total; ++j) {
    if (failed[j]) return std::unexpected(errors[j]);
  }
  for (size_t li = 0; li < per_l.size(); ++li) {
    exp.summaries.push_back(Summarize(exp.runs[li], per_l[li], options.l_values[li]));
    const auto& s = exp.summaries.back();
    if (s.bootstrap_incomplete_runs > 0) {
      size_t pos = 0;
      for (Label y : labels) pos += y == Label::kPositive;
      exp.notes.push_back(fmt::format(
          "l={}: the bootstrap never completed in {} of {} runs: it needs >= {} trials and >= {} "
          "of each class; the dataset has {} trials ({} positive, {} negative), so every "
          "instance of those runs was verified",
          options.l_values[li], s.bootstrap_incomplete_runs, s.runs,
          std::max(options.verifier.bootstrap_min_total, options.verifier.k), options.verifier.min_per_class(), n, pos,
          n - pos));
    }
    if (s.precision_runs < s.runs) {
      exp.notes.push_back(fmt::format(
          "l={}: precision undefined (no positive verdict) in {} of {} runs; the mean is over "
          "the others",
          options.l_values[li], s.runs - s.precision_runs, s.runs));
    }
  }
  return exp;
}

std::vector<GridConfig> GridExperimentOptions::PaperConfigs(double minkowski_p) {
  std::vector<GridConfig> out;
  for (int k : {5, 11, 15, 21, 25}) out.push_back({k, Metric{MetricKind::kCosine, 2.0}});
  out.push_back({11, Metric{MetricKind::kEuclidean, 2.0}});
  out.push_back({11, Metric{MetricKind::kManhattan, 1.0}});
  out.push_back({11, Metric{MetricKind::kMinkowski, minkowski_p}});
  return out;
}

Result<GridExperiment> RunGridExperiment(const FeatureSet& features,
                                         const GridExperimentOptions& options,
                                         const ProgressFn& progress) {
  GridExperiment exp;
  exp.options = options;
  if (exp.options.configs.empty()) exp.options.configs = GridExperimentOptions::PaperConfigs();
  const auto& configs = exp.options.configs;
  // One table per distinct metric.
  std::vector<Metric> metrics;
  for (const auto& c : configs) {
    if (std::find(metrics.begin(), metrics.end(), c.metric) == metrics.end()) {
      metrics.push_back(c.metric);
    }
  }
  std::vector<DistanceTable> tables;
  for (const auto& m : metrics) {
    auto t = DistanceTable::Build(features, m, options.threads);
    if (!t) return std::unexpected(t.error());
    tables.push_back(std::move(*t));
  }
  const size_t runs = static_cast<size_t>(std::max(options.runs, 1));
  const size_t total = configs.size() * runs;
  std::vector<std::vector<OnlineRun>> all(configs.size(), std::vector<OnlineRun>(runs));
  std::vector<VerifierOptions> vopts;
  for (const auto& c : configs) {
    VerifierOptions v = options.verifier;
    v.k = c.k;
    v.metric = c.metric;
    v.rule = LSpec(options.l_percent);
    if (auto st = v.Validate(); !st) return std::unexpected(st.error());
    vopts.push_back(v);
  }
  std::vector<Error> errors(total);
  std::vector<char> failed(total, 0);
  ParallelFor(
      total, options.threads,
      [&](size_t job) {
        const size_t ci = job / runs, r = job % runs;
        const size_t ti = static_cast<size_t>(
            std::find(metrics.begin(), metrics.end(), configs[ci].metric) - metrics.begin());
        const uint64_t seed = options.seed + r;
        auto order = ShuffledOrder(features.size(), seed);
        auto run = ReplayOnline(tables[ti], features.y, order, vopts[ci]);
        if (!run) {
          errors[job] = run.error();
          failed[job] = 1;
          return;
        }
        run->seed = seed;
        all[ci][r] = std::move(*run);
      },
      progress);
  for (size_t j = 0; j < total; ++j) {
    if (failed[j]) return std::unexpected(errors[j]);
  }
  for (size_t ci = 0; ci < configs.size(); ++ci) {
    exp.rows.push_back(Summarize(all[ci], vopts[ci], options.l_percent));
    const auto& s = exp.rows.back();
    if (s.bootstrap_incomplete_runs > 0) {
      exp.notes.push_back(fmt::format(
          "k={} {}: the bootstrap never completed in {} of {} runs (needs >= {} trials and >= {} "
          "per class; dataset: {} trials, {} positive)",
          configs[ci].k, configs[ci].metric.ToString(), s.bootstrap_incomplete_runs, s.runs,
          std::max(vopts[ci].bootstrap_min_total, vopts[ci].k), vopts[ci].min_per_class(), features.size(),
          features.positives()));
    }
  }
  return exp;
}

std::vector<double> OfflineExperimentOptions::DefaultFractions() {
  std::vector<double> f;
  for (int i = 15; i <= 100; i += 5) f.push_back(i / 100.0);
  return f;
}

std::vector<double> OfflineExperimentOptions::DefaultLGrid(int k) {
  std::vector<double> l;
  for (int c = (k + 1) / 2; c <= k; ++c) l.push_back(100.0 * c / k);
  return l;
}

Result<OfflineExperiment> RunOfflineExperiment(const FeatureSet& features,
                                               const OfflineExperimentOptions& options_in,
                                               const ProgressFn& progress) {
  OfflineExperiment exp;
  exp.options = options_in;
  auto& o = exp.options;
  if (o.k < 1) return InvalidArgument(fmt::format("experiment offline: k must be >= 1, got {}", o.k));
  if (o.train_fractions.empty()) o.train_fractions = OfflineExperimentOptions::DefaultFractions();
  if (o.l_values.empty()) o.l_values = OfflineExperimentOptions::DefaultLGrid(o.k);
  for (double f : o.train_fractions) {
    if (!(f > 0 && f <= 1)) {
      return InvalidArgument(fmt::format("experiment offline: train fraction {} is outside (0, 1]", f));
    }
  }
  for (double l : o.l_values) {
    if (!(l >= 0 && l <= 100)) {
      return InvalidArgument(fmt::format("experiment offline: l = {} is outside [0, 100]", l));
    }
  }
  if (!(o.validation_share > 0 && o.validation_share < 1)) {
    return InvalidArgument(fmt::format(
        "experiment offline: validation share {} is outside (0, 1)", o.validation_share));
  }
  if (o.seeds < 1) return InvalidArgument(fmt::format("experiment offline: --seeds must be >= 1, got {}", o.seeds));
  if (o.test_size < 1) return InvalidArgument(fmt::format("experiment offline: --test-size must be >= 1, got {}", o.test_size));
  const size_t n = features.size();
  if (n < 3) {
    return InvalidArgument(fmt::format(
        "experiment offline: the dataset has {} trials; a train/validation/test split needs >= 3",
        n));
  }
  // The paper: 100 of 704 held out. On a small dataset keep that share (at least 1 trial).
  size_t test = static_cast<size_t>(o.test_size);
  if (test > n / 4) {
    const size_t reduced = std::max<size_t>(1, static_cast<size_t>(std::lround(n * 100.0 / 704.0)));
    exp.notes.push_back(fmt::format(
        "test set reduced from {} to {} trials: the dataset has only {} (the paper's 100 of 704)",
        test, reduced, n));
    test = reduced;
  }
  const size_t rest = n - test;
  size_t val = std::max<size_t>(1, static_cast<size_t>(std::lround(rest * o.validation_share)));
  if (val >= rest) val = rest - 1;
  const size_t train = rest - val;
  exp.test_size = static_cast<int>(test);
  exp.validation_size = static_cast<int>(val);
  exp.train_size = static_cast<int>(train);

  auto table = DistanceTable::Build(features, o.metric, o.threads);
  if (!table) return std::unexpected(table.error());

  const size_t nf = o.train_fractions.size(), nl = o.l_values.size();
  // Per seed, per cell, per split: tp fp tn fn unc.
  struct Counts {
    int64_t tp = 0, fp = 0, tn = 0, fn = 0, unc = 0;
  };
  std::vector<std::vector<Counts>> per_seed(static_cast<size_t>(o.seeds),
                                            std::vector<Counts>(nf * nl * 2));
  std::vector<std::vector<size_t>> train_sizes(static_cast<size_t>(o.seeds),
                                               std::vector<size_t>(nf));
  ParallelFor(
      static_cast<size_t>(o.seeds), o.threads,
      [&](size_t s) {
        auto order = ShuffledOrder(n, o.seed + s);
        std::vector<int64_t> train_pos(n, -1);
        for (size_t i = 0; i < train; ++i) train_pos[order[test + val + i]] = static_cast<int64_t>(i);
        std::vector<Candidate> cand;
        for (size_t fi = 0; fi < nf; ++fi) {
          const int64_t m = std::min<int64_t>(
              static_cast<int64_t>(train),
              std::max<int64_t>(1, std::llround(o.train_fractions[fi] * static_cast<double>(train))));
          train_sizes[s][fi] = static_cast<size_t>(m);
          for (int split = 0; split < 2; ++split) {
            const size_t begin = split == 0 ? test : 0;
            const size_t end = split == 0 ? test + val : test;
            for (size_t p = begin; p < end; ++p) {
              const uint32_t q = order[p];
              const Label truth = features.y[q];
              if (m < o.k) {
                for (size_t li = 0; li < nl; ++li) ++per_seed[s][(fi * nl + li) * 2 + split].unc;
                continue;
              }
              KNearest(*table, q, o.k,
                       [&](uint32_t j) { return train_pos[j] < m ? train_pos[j] : int64_t{-1}; },
                       cand);
              int pos_votes = 0;
              for (const auto& cd : cand) pos_votes += features.y[cd.j] == Label::kPositive;
              for (size_t li = 0; li < nl; ++li) {
                Counts& c = per_seed[s][(fi * nl + li) * 2 + split];
                const Verdict verdict =
                    LValueVerdict(pos_votes, static_cast<int>(cand.size()), o.l_values[li]);
                if (verdict == Verdict::kUncertain) {
                  ++c.unc;
                } else if (verdict == Verdict::kPositive) {
                  (truth == Label::kPositive ? c.tp : c.fp)++;
                } else {
                  (truth == Label::kNegative ? c.tn : c.fn)++;
                }
              }
            }
          }
        }
      },
      progress);
  bool small_model = false;
  for (size_t fi = 0; fi < nf; ++fi) {
    for (size_t li = 0; li < nl; ++li) {
      OfflineCell cell;
      cell.train_fraction = o.train_fractions[fi];
      cell.l_percent = o.l_values[li];
      for (int split = 0; split < 2; ++split) {
        double psum = 0, rsum = 0, usum = 0;
        int pn = 0, rn = 0;
        const double split_size = split == 0 ? static_cast<double>(val) : static_cast<double>(test);
        for (int s = 0; s < o.seeds; ++s) {
          const Counts& c = per_seed[static_cast<size_t>(s)][(fi * nl + li) * 2 + split];
          if (c.tp + c.fp > 0) {
            psum += static_cast<double>(c.tp) / (c.tp + c.fp);
            ++pn;
          }
          if (c.tp + c.fn > 0) {
            rsum += static_cast<double>(c.tp) / (c.tp + c.fn);
            ++rn;
          }
          usum += c.unc / split_size;
          cell.tp[split] += c.tp;
          cell.fp[split] += c.fp;
          cell.tn[split] += c.tn;
          cell.fn[split] += c.fn;
          cell.uncertain[split] += c.unc;
        }
        cell.precision[split] = NanMeanAdd(psum, pn);
        cell.recall[split] = NanMeanAdd(rsum, rn);
        cell.uncertain_share[split] = usum / o.seeds;
        for (double* v : {&cell.tp[split], &cell.fp[split], &cell.tn[split], &cell.fn[split],
                          &cell.uncertain[split]}) {
          *v /= o.seeds;
        }
      }
      double ts = 0;
      for (int s = 0; s < o.seeds; ++s) ts += static_cast<double>(train_sizes[static_cast<size_t>(s)][fi]);
      cell.train_size = ts / o.seeds;
      if (cell.train_size < o.k) small_model = true;
      exp.cells.push_back(cell);
    }
  }
  if (small_model) {
    exp.notes.push_back(fmt::format(
        "some train fractions give fewer than k = {} training trials (train set: {}); those "
        "models cannot answer and count every point as uncertain",
        o.k, train));
  }
  return exp;
}

}  // namespace forceverify
