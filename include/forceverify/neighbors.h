// Exact nearest-neighbour search over feature vectors (the truth for any faster index).
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "forceverify/status.h"
#include "forceverify/trace.h"

namespace forceverify {

enum class MetricKind { kCosine, kEuclidean, kManhattan, kMinkowski };

// A distance as scikit-learn defines it (sklearn.metrics.pairwise):
//   cosine     1 - x.y / (|x||y|), clipped to [0, 2]; a row with norm < 10*eps is left
//              unscaled, so a zero vector is at distance 1 from everything;
//   euclidean  sqrt(sum (x-y)^2);  manhattan sum |x-y|;  minkowski (sum |x-y|^p)^(1/p), p >= 1.
// Printed and parsed as "cosine", "euclidean", "manhattan", "minkowski:3".
struct Metric {
  MetricKind kind = MetricKind::kCosine;
  double p = 2.0;  // minkowski only

  bool operator==(const Metric&) const = default;
  std::string ToString() const;
  static Result<Metric> Parse(std::string_view text);
  double Distance(std::span<const double> a, std::span<const double> b) const;
};

struct Neighbor {
  int64_t id = -1;      // caller's trial id
  size_t index = 0;     // insertion position in the index
  double distance = 0;  // in the metric's units
  Label label = Label::kNegative;
};

// Brute-force exact k-NN. Neighbour sets equal scikit-learn's KNeighborsClassifier
// (algorithm='brute') on tie-free data; ties at equal distance go to the lower insertion
// index. Add() is O(dim); Search() is O(n * dim) and thread-safe against other Search() calls
// (Add() is not: guard it against concurrent Search()). Rows are ranked by (distance, index),
// where euclidean / minkowski rank on the sum before the root (a monotone key, as sklearn
// does). About 0.2 ms per k = 11 search of 10k x 100 on one core (docs/BENCHMARKS.md).
class NeighborIndex {
 public:
  NeighborIndex(Metric metric, size_t dim);

  // InvalidArgument when x.size() != dim() or x holds NaN/Inf.
  Status Add(int64_t id, std::span<const double> x, Label label);

  // The k nearest in ascending distance. InvalidArgument when k < 1, k > size()
  // ("Expected n_neighbors <= n_samples, but n_samples = 5, n_neighbors = 11") or the
  // query has the wrong size or non-finite values.
  Result<std::vector<Neighbor>> Search(std::span<const double> query, int k) const;

  size_t size() const { return ids_.size(); }
  size_t dim() const { return dim_; }
  const Metric& metric() const { return metric_; }
  std::span<const double> row(size_t index) const;  // as added (not normalised)
  int64_t id(size_t index) const { return ids_[index]; }
  Label label(size_t index) const { return labels_[index]; }

 private:
  Metric metric_;
  size_t dim_;
  std::vector<double> rows_;        // size() * dim(), as added
  std::vector<double> normalized_;  // cosine only: rows scaled to unit norm (sklearn rule)
  std::vector<int64_t> ids_;
  std::vector<Label> labels_;
};

}  // namespace forceverify
