#include "forceverify/neighbors.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <thread>
#include <vector>

#include "core/core_fixture_util.h"
#include "forceverify/decision.h"

namespace forceverify {
namespace {

using ::forceverify::testing::Doubles;
using ::forceverify::testing::LoadCoreFixture;

// --- sklearn fixtures: KNeighborsClassifier(algorithm='brute') ------------------------------

TEST(KnnFixture, NeighbourSetsDistancesAndVotesEqualSklearn) {
  const auto fixture = LoadCoreFixture("knn.json");
  size_t checked = 0;
  for (const auto& ds : fixture["datasets"]) {
    const std::string name = ds["name"];
    std::vector<std::vector<double>> train_x;
    for (const auto& r : ds["train_x"]) train_x.push_back(Doubles(r));
    const auto train_y = ds["train_y"].get<std::vector<int>>();
    std::vector<std::vector<double>> query_x;
    for (const auto& r : ds["query_x"]) query_x.push_back(Doubles(r));
    ASSERT_GE(train_x.size(), 200u);

    for (const auto& run : ds["runs"]) {
      auto metric = Metric::Parse(run["metric"].get<std::string>());
      ASSERT_TRUE(metric) << metric.error().ToString();
      const int k = run["k"];
      NeighborIndex index(*metric, train_x.front().size());
      for (size_t i = 0; i < train_x.size(); ++i) {
        ASSERT_TRUE(index.Add(static_cast<int64_t>(1000 + i), train_x[i],
                              train_y[i] == 1 ? Label::kPositive : Label::kNegative));
      }
      const auto queries = run["queries"].get<std::vector<size_t>>();
      ASSERT_GE(queries.size(), 25u) << "too many near-tie queries dropped";
      for (size_t qi = 0; qi < queries.size(); ++qi) {
        const std::string where = name + " " + metric->ToString() + " k=" + std::to_string(k) +
                                  " query " + std::to_string(queries[qi]);
        auto found = index.Search(query_x[queries[qi]], k);
        ASSERT_TRUE(found) << where << ": " << found.error().ToString();
        const auto indices = run["indices"][qi].get<std::vector<size_t>>();
        const auto distances = Doubles(run["distances"][qi]);
        ASSERT_EQ(found->size(), indices.size()) << where;
        for (size_t r = 0; r < indices.size(); ++r) {
          EXPECT_EQ((*found)[r].index, indices[r]) << where << " rank " << r;
          EXPECT_EQ((*found)[r].id, static_cast<int64_t>(1000 + indices[r])) << where;
          EXPECT_NEAR((*found)[r].distance, distances[r], 1e-9 * (1.0 + distances[r]))
              << where << " rank " << r;
          // Metric::Distance agrees with the index.
          EXPECT_NEAR(metric->Distance(query_x[queries[qi]], train_x[indices[r]]), distances[r],
                      1e-9 * (1.0 + distances[r]))
              << where;
        }
        const Decision votes = CountVotes(*found);
        EXPECT_EQ(votes.positive_votes, run["positive_votes"][qi].get<int>()) << where;
        EXPECT_EQ(votes.majority() == Label::kPositive ? 1 : 0, run["predict"][qi].get<int>())
            << where;
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 1000u);
}

TEST(KnnFixture, ZeroVectorIsAtCosineDistanceOneAsInSklearn) {
  const auto fixture = LoadCoreFixture("knn.json");
  const auto& zero = fixture["zero_cosine"];
  const auto x = Doubles(zero["x"]);
  const auto expected = Doubles(zero["distances"]);
  const Metric cosine;
  for (size_t i = 0; i < expected.size(); ++i) {
    EXPECT_EQ(cosine.Distance(x, Doubles(zero["others"][i])), expected[i]) << i;
  }
}

// --- Metric ------------------------------------------------------------------------------------

TEST(Metric, ParsesAndPrints) {
  struct Case {
    std::string text;
    MetricKind kind;
    double p;
    std::string printed;
  };
  const std::vector<Case> cases = {
      {"cosine", MetricKind::kCosine, 2.0, "cosine"},
      {"Euclidean", MetricKind::kEuclidean, 2.0, "euclidean"},
      {"manhattan", MetricKind::kManhattan, 1.0, "manhattan"},
      {"minkowski", MetricKind::kMinkowski, 2.0, "minkowski:2"},
      {"minkowski:3", MetricKind::kMinkowski, 3.0, "minkowski:3"},
      {"minkowski:1.5", MetricKind::kMinkowski, 1.5, "minkowski:1.5"},
  };
  for (const auto& c : cases) {
    auto m = Metric::Parse(c.text);
    ASSERT_TRUE(m) << c.text;
    EXPECT_EQ(m->kind, c.kind) << c.text;
    EXPECT_EQ(m->p, c.p) << c.text;
    EXPECT_EQ(m->ToString(), c.printed);
    auto again = Metric::Parse(m->ToString());
    ASSERT_TRUE(again);
    EXPECT_EQ(*again, *m);
  }
}

TEST(Metric, ParseErrors) {
  auto unknown = Metric::Parse("chebyshev");
  ASSERT_FALSE(unknown);
  EXPECT_EQ(unknown.error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(unknown.error().message,
            "unknown metric 'chebyshev' (expected cosine, euclidean, manhattan or minkowski:P)");
  for (const std::string bad : {"minkowski:0.5", "minkowski:x", "minkowski:", "minkowski:inf"}) {
    auto m = Metric::Parse(bad);
    ASSERT_FALSE(m) << bad;
    EXPECT_EQ(m.error().message, "metric '" + bad + "': minkowski p must be a finite number >= 1");
  }
}

TEST(Metric, DistancesByHand) {
  const std::vector<double> a = {1, 2, 3}, b = {4, 0, 3};
  EXPECT_DOUBLE_EQ((Metric{MetricKind::kEuclidean}).Distance(a, b), std::sqrt(13.0));
  EXPECT_DOUBLE_EQ((Metric{MetricKind::kManhattan}).Distance(a, b), 5.0);
  EXPECT_DOUBLE_EQ((Metric{MetricKind::kMinkowski, 3.0}).Distance(a, b), std::cbrt(35.0));
  EXPECT_DOUBLE_EQ((Metric{MetricKind::kMinkowski, 2.5}).Distance(a, b),
                   std::pow(std::pow(3.0, 2.5) + std::pow(2.0, 2.5), 1.0 / 2.5));
  EXPECT_NEAR((Metric{MetricKind::kCosine}).Distance(a, b),
              1.0 - 13.0 / (std::sqrt(14.0) * 5.0), 1e-15);
  // Opposite vectors: 2; identical: 0 (clipped, never negative).
  const std::vector<double> c = {-1, -2, -3};
  EXPECT_NEAR((Metric{MetricKind::kCosine}).Distance(a, c), 2.0, 1e-15);
  EXPECT_LE((Metric{MetricKind::kCosine}).Distance(c, c), 2.0);
  EXPECT_GE((Metric{MetricKind::kCosine}).Distance(a, a), 0.0);
}

// --- NeighborIndex -----------------------------------------------------------------------------

TEST(NeighborIndex, RefusesKGreaterThanN) {
  NeighborIndex index(Metric{}, 2);
  for (int i = 0; i < 5; ++i) {
    ASSERT_TRUE(index.Add(i, std::vector<double>{1.0 + i, 1.0}, Label::kPositive));
  }
  auto found = index.Search(std::vector<double>{1, 1}, 11);
  ASSERT_FALSE(found);
  EXPECT_EQ(found.error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(found.error().message,
            "Expected n_neighbors <= n_samples, but n_samples = 5, n_neighbors = 11");
  auto zero_k = index.Search(std::vector<double>{1, 1}, 0);
  ASSERT_FALSE(zero_k);
  EXPECT_EQ(zero_k.error().message, "Expected n_neighbors > 0. Got 0");
  EXPECT_TRUE(index.Search(std::vector<double>{1, 1}, 5));
  NeighborIndex empty(Metric{}, 2);
  auto none = empty.Search(std::vector<double>{1, 1}, 1);
  ASSERT_FALSE(none);
  EXPECT_EQ(none.error().message,
            "Expected n_neighbors <= n_samples, but n_samples = 0, n_neighbors = 1");
}

TEST(NeighborIndex, RefusesWrongSizeAndNonFinite) {
  NeighborIndex index(Metric{MetricKind::kEuclidean}, 3);
  auto wrong = index.Add(7, std::vector<double>{1, 2}, Label::kNegative);
  ASSERT_FALSE(wrong);
  EXPECT_EQ(wrong.error().message, "trial 7 has 2 features, the index 3");
  auto nan = index.Add(8, std::vector<double>{1, std::nan(""), 2}, Label::kNegative);
  ASSERT_FALSE(nan);
  EXPECT_EQ(nan.error().message, "trial 8: feature 1 is not finite: nan");
  EXPECT_EQ(index.size(), 0u);
  ASSERT_TRUE(index.Add(9, std::vector<double>{1, 2, 3}, Label::kNegative));
  auto inf_query =
      index.Search(std::vector<double>{1, 2, std::numeric_limits<double>::infinity()}, 1);
  ASSERT_FALSE(inf_query);
  EXPECT_EQ(inf_query.error().message, "query: feature 2 is not finite: inf");
  auto short_query = index.Search(std::vector<double>{1, 2}, 1);
  ASSERT_FALSE(short_query);
  EXPECT_EQ(short_query.error().message, "query has 2 features, the index 3");
}

TEST(NeighborIndex, RefusesMinkowskiBelowOne) {
  NeighborIndex index(Metric{MetricKind::kMinkowski, 0.5}, 1);
  auto added = index.Add(1, std::vector<double>{1}, Label::kNegative);
  ASSERT_FALSE(added);
  EXPECT_EQ(added.error().message, "metric minkowski: p must be finite and >= 1, got 0.5");
}

TEST(NeighborIndex, TiesGoToTheLowerInsertionIndex) {
  for (MetricKind kind : {MetricKind::kCosine, MetricKind::kEuclidean, MetricKind::kManhattan,
                          MetricKind::kMinkowski}) {
    NeighborIndex index(Metric{kind, 3.0}, 2);
    // Rows 0..9 alternate between two points; 2 and 4 (same point) tie, etc.
    for (int i = 0; i < 10; ++i) {
      const std::vector<double> x = i % 2 == 0 ? std::vector<double>{1, 0} : std::vector<double>{0, 1};
      ASSERT_TRUE(index.Add(100 + i, x, Label::kNegative));
    }
    auto found = index.Search(std::vector<double>{2, 0}, 7);
    ASSERT_TRUE(found);
    const std::vector<size_t> expected = {0, 2, 4, 6, 8, 1, 3};
    for (size_t r = 0; r < expected.size(); ++r) {
      EXPECT_EQ((*found)[r].index, expected[r]) << static_cast<int>(kind) << " rank " << r;
    }
  }
}

TEST(NeighborIndex, ZeroVectorIsAtCosineDistanceOneFromEverything) {
  NeighborIndex index(Metric{}, 3);
  ASSERT_TRUE(index.Add(1, std::vector<double>{1, 2, 3}, Label::kPositive));
  ASSERT_TRUE(index.Add(2, std::vector<double>{0, 0, 0}, Label::kNegative));
  ASSERT_TRUE(index.Add(3, std::vector<double>{-3, 0.5, 1e-300}, Label::kPositive));
  auto found = index.Search(std::vector<double>{0, 0, 0}, 3);
  ASSERT_TRUE(found);
  for (size_t r = 0; r < 3; ++r) {
    EXPECT_EQ((*found)[r].distance, 1.0);
    EXPECT_EQ((*found)[r].index, r);  // all tie -> insertion order
  }
  // A stored zero row is at 1 from any query.
  auto from_x = index.Search(std::vector<double>{1, 2, 3}, 3);
  ASSERT_TRUE(from_x);
  EXPECT_EQ((*from_x)[0].index, 0u);
  EXPECT_NEAR((*from_x)[0].distance, 0.0, 1e-15);
  EXPECT_EQ((*from_x)[1].index, 1u);
  EXPECT_EQ((*from_x)[1].distance, 1.0);
}

TEST(NeighborIndex, KeepsRowsAsAddedAndGrowsIncrementally) {
  NeighborIndex index(Metric{}, 2);
  ASSERT_TRUE(index.Add(42, std::vector<double>{3, 4}, Label::kPositive));
  EXPECT_EQ(index.size(), 1u);
  EXPECT_EQ(index.row(0)[0], 3.0);
  EXPECT_EQ(index.row(0)[1], 4.0);
  EXPECT_EQ(index.id(0), 42);
  EXPECT_EQ(index.label(0), Label::kPositive);
  auto one = index.Search(std::vector<double>{6, 8}, 1);
  ASSERT_TRUE(one);
  EXPECT_EQ((*one)[0].id, 42);
  EXPECT_EQ((*one)[0].label, Label::kPositive);
  ASSERT_TRUE(index.Add(43, std::vector<double>{-4, 3}, Label::kNegative));
  auto two = index.Search(std::vector<double>{-8, 6.1}, 2);
  ASSERT_TRUE(two);
  EXPECT_EQ((*two)[0].id, 43);
  EXPECT_EQ((*two)[1].id, 42);
}

TEST(NeighborIndex, ConcurrentSearchesAgree) {
  NeighborIndex index(Metric{}, 8);
  for (int i = 0; i < 500; ++i) {
    std::vector<double> x(8);
    for (int j = 0; j < 8; ++j) x[j] = std::sin(0.37 * i + 1.3 * j) + 0.01 * j;
    ASSERT_TRUE(index.Add(i, x, i % 3 == 0 ? Label::kPositive : Label::kNegative));
  }
  const std::vector<double> q = {0.1, 0.2, -0.3, 0.4, 0.5, -0.6, 0.7, 0.8};
  const auto reference = index.Search(q, 11);
  ASSERT_TRUE(reference);
  std::vector<std::thread> threads;
  std::vector<int> mismatches(4, 0);
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      for (int rep = 0; rep < 50; ++rep) {
        auto found = index.Search(q, 11);
        if (!found || found->size() != reference->size()) {
          ++mismatches[t];
          continue;
        }
        for (size_t r = 0; r < found->size(); ++r) {
          if ((*found)[r].index != (*reference)[r].index) ++mismatches[t];
        }
      }
    });
  }
  for (auto& th : threads) th.join();
  for (int t = 0; t < 4; ++t) EXPECT_EQ(mismatches[t], 0) << "thread " << t;
}

// Deterministic rows in dim 7 (odd: exercises the kernels' tails), with near-ties.
std::vector<double> SnapshotRow(int i, size_t dim) {
  std::vector<double> x(dim);
  for (size_t j = 0; j < dim; ++j) {
    x[j] = std::sin(0.731 * i + 1.7 * static_cast<double>(j)) + 0.001 * (i % 13);
  }
  return x;
}

Label SnapshotLabel(int i) { return i % 3 == 0 ? Label::kPositive : Label::kNegative; }

void ExpectSameNeighbors(const std::vector<Neighbor>& a, const std::vector<Neighbor>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t r = 0; r < a.size(); ++r) {
    EXPECT_EQ(a[r].id, b[r].id) << "rank " << r;
    EXPECT_EQ(a[r].index, b[r].index) << "rank " << r;
    EXPECT_EQ(a[r].distance, b[r].distance) << "rank " << r;  // bit for bit
    EXPECT_EQ(a[r].label, b[r].label) << "rank " << r;
  }
}

class NeighborSnapshot : public ::testing::TestWithParam<MetricKind> {};

TEST_P(NeighborSnapshot, SeesOnlyItsPrefixAndSearchesLikeAFreshIndex) {
  const Metric metric{GetParam(), 2.0};
  constexpr size_t kDim = 7;
  constexpr size_t kB = NeighborIndex::kBlockRows;
  const std::vector<size_t> cuts = {1, 11, kB - 1, kB, kB + 1, kB + 300};
  const size_t total = 2 * kB + 500;  // > 2 blocks after the last snapshot
  NeighborIndex index(metric, kDim);
  std::vector<NeighborIndex> snapshots;
  for (size_t i = 0; i < total; ++i) {
    if (std::find(cuts.begin(), cuts.end(), i) != cuts.end()) snapshots.push_back(index.Snapshot());
    ASSERT_TRUE(index.Add(1000 + static_cast<int64_t>(i), SnapshotRow(static_cast<int>(i), kDim),
                          SnapshotLabel(static_cast<int>(i))));
  }
  ASSERT_EQ(index.size(), total);
  ASSERT_EQ(snapshots.size(), cuts.size());
  const std::vector<std::vector<double>> queries = {SnapshotRow(5, kDim), SnapshotRow(4000, kDim),
                                                    {1, -2, 3, -4, 5, -6, 7}};
  for (size_t s = 0; s < cuts.size(); ++s) {
    const NeighborIndex& snap = snapshots[s];
    const size_t n = cuts[s];
    ASSERT_EQ(snap.size(), n);
    EXPECT_EQ(snap.dim(), kDim);
    EXPECT_EQ(snap.metric(), metric);
    NeighborIndex fresh(metric, kDim);
    for (size_t i = 0; i < n; ++i) {
      const auto x = SnapshotRow(static_cast<int>(i), kDim);
      ASSERT_TRUE(fresh.Add(1000 + static_cast<int64_t>(i), x, SnapshotLabel(static_cast<int>(i))));
      ASSERT_EQ(snap.id(i), 1000 + static_cast<int64_t>(i));
      ASSERT_EQ(snap.label(i), SnapshotLabel(static_cast<int>(i)));
      ASSERT_TRUE(std::equal(x.begin(), x.end(), snap.row(i).begin(), snap.row(i).end()));
    }
    for (const auto& q : queries) {
      for (int k : {1, 11}) {
        if (static_cast<size_t>(k) > n) continue;
        auto a = snap.Search(q, k);
        auto b = fresh.Search(q, k);
        ASSERT_TRUE(a && b);
        ExpectSameNeighbors(*a, *b);
        for (const Neighbor& nb : *a) EXPECT_LT(nb.index, n);
      }
    }
    // A snapshot refuses k beyond its own prefix, not the original's size.
    EXPECT_FALSE(snap.Search(queries[0], static_cast<int>(n) + 1));
  }
}

INSTANTIATE_TEST_SUITE_P(CosineAndEuclidean, NeighborSnapshot,
                         ::testing::Values(MetricKind::kCosine, MetricKind::kEuclidean));

TEST(NeighborSnapshot, CopiesAppendIndependently) {
  // Copy on write: a copy and its original both appending must not overwrite each other's
  // rows in the shared partial block.
  NeighborIndex a(Metric{MetricKind::kEuclidean, 2.0}, 3);
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(a.Add(i, SnapshotRow(i, 3), Label::kNegative));
  NeighborIndex b = a.Snapshot();
  NeighborIndex c(a);
  ASSERT_TRUE(b.Add(100, std::vector<double>{1, 1, 1}, Label::kPositive));
  ASSERT_TRUE(a.Add(200, std::vector<double>{2, 2, 2}, Label::kNegative));
  ASSERT_TRUE(c.Add(300, std::vector<double>{3, 3, 3}, Label::kPositive));
  EXPECT_EQ(a.id(5), 200);
  EXPECT_EQ(b.id(5), 100);
  EXPECT_EQ(c.id(5), 300);
  EXPECT_EQ(a.row(5)[0], 2.0);
  EXPECT_EQ(b.row(5)[0], 1.0);
  EXPECT_EQ(c.row(5)[0], 3.0);
  for (const NeighborIndex* x : {&a, &b, &c}) {
    ASSERT_EQ(x->size(), 6u);
    for (int i = 0; i < 5; ++i) EXPECT_EQ(x->id(i), i);
  }
  NeighborIndex moved = std::move(b);
  EXPECT_EQ(moved.size(), 6u);
  EXPECT_EQ(moved.id(5), 100);
}

TEST(NeighborSnapshot, CosineDistancesEqualOneContiguousEigenProduct) {
  // The blocked search computes the same dots, bit for bit, as the former single Eigen
  // matrix-vector product over all n contiguous normalised rows.
  constexpr size_t kDim = 9;
  const size_t n = 2 * NeighborIndex::kBlockRows + 1;  // a last block of one row
  NeighborIndex index(Metric{}, kDim);
  std::vector<double> normalized;
  for (size_t i = 0; i < n; ++i) {
    const auto x = SnapshotRow(static_cast<int>(i), kDim);
    ASSERT_TRUE(index.Add(static_cast<int64_t>(i), x, Label::kNegative));
    double acc = 0.0;
    for (double v : x) acc += v * v;
    const double norm = std::sqrt(acc);
    for (double v : x) normalized.push_back(v / norm);
  }
  std::vector<double> q = SnapshotRow(77, kDim);
  q[0] += 0.25;
  double acc = 0.0;
  for (double v : q) acc += v * v;
  std::vector<double> qn;
  for (double v : q) qn.push_back(v / std::sqrt(acc));
  const Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>
      rows(normalized.data(), static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(kDim));
  const Eigen::Map<const Eigen::VectorXd> qv(qn.data(), static_cast<Eigen::Index>(kDim));
  const Eigen::VectorXd dots = rows * qv;
  auto all = index.Search(q, static_cast<int>(n));
  ASSERT_TRUE(all);
  for (const Neighbor& nb : *all) {
    const double expect =
        std::clamp(1.0 - dots[static_cast<Eigen::Index>(nb.index)], 0.0, 2.0);
    ASSERT_EQ(nb.distance, expect) << "row " << nb.index;
  }
}

TEST(NeighborSnapshot, SearchesWhileTheOriginalKeepsAdding) {
  constexpr size_t kDim = 8;
  NeighborIndex index(Metric{}, kDim);
  for (int i = 0; i < 1000; ++i) ASSERT_TRUE(index.Add(i, SnapshotRow(i, kDim), SnapshotLabel(i)));
  const NeighborIndex snap = index.Snapshot();
  const auto q = SnapshotRow(3, kDim);
  const auto reference = snap.Search(q, 11);
  ASSERT_TRUE(reference);
  std::vector<int> mismatches(2, 0);
  std::vector<std::thread> readers;
  for (int t = 0; t < 2; ++t) {
    readers.emplace_back([&, t] {
      for (int r = 0; r < 200; ++r) {
        auto got = snap.Search(q, 11);
        if (!got || got->size() != reference->size()) {
          ++mismatches[t];
          continue;
        }
        for (size_t j = 0; j < got->size(); ++j) {
          if ((*got)[j].index != (*reference)[j].index ||
              (*got)[j].distance != (*reference)[j].distance) {
            ++mismatches[t];
          }
        }
      }
    });
  }
  for (int i = 1000; i < 3000; ++i) ASSERT_TRUE(index.Add(i, SnapshotRow(i, kDim), SnapshotLabel(i)));
  for (auto& th : readers) th.join();
  for (int t = 0; t < 2; ++t) EXPECT_EQ(mismatches[t], 0) << "thread " << t;
  EXPECT_EQ(snap.size(), 1000u);
  EXPECT_EQ(index.size(), 3000u);
}

}  // namespace
}  // namespace forceverify
