// Exact nearest-neighbour search over feature vectors (the truth for any faster index).
#pragma once

#include <cstdint>
#include <memory>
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
//
// Storage is append-only: rows (as added and, for cosine, normalised), ids and labels live in
// fixed-capacity blocks of kBlockRows rows, allocated once and never moved, shared between
// an index and its snapshots. Snapshot() (and the copy constructor / assignment, which do
// the same) costs O(size() / kBlockRows): the copy shares the blocks and sees exactly the
// first size() rows. Add() on the original afterwards writes only rows >= the snapshot's
// size, so a snapshot may be searched on other threads while ONE thread keeps adding to the
// original (Snapshot() itself, like Add(), must not race with Add() on the same index). Only
// the index that allocated a partly filled block appends into it; a copy that is added to
// first copies its partial last block (copy on write), so copies never disturb each other.
class NeighborIndex {
 public:
  static constexpr size_t kBlockRows = 1024;  // a multiple of 8 (Eigen's gemv row groups)

  NeighborIndex(Metric metric, size_t dim);
  NeighborIndex(const NeighborIndex& other);
  NeighborIndex& operator=(const NeighborIndex& other);
  NeighborIndex(NeighborIndex&& other) noexcept;
  NeighborIndex& operator=(NeighborIndex&& other) noexcept;
  ~NeighborIndex() = default;

  // An index sharing this one's blocks that sees exactly the first size() rows, now and
  // after any later Add() to this index. O(size() / kBlockRows).
  NeighborIndex Snapshot() const { return NeighborIndex(*this); }

  // InvalidArgument when x.size() != dim() or x holds NaN/Inf.
  Status Add(int64_t id, std::span<const double> x, Label label);

  // The k nearest in ascending distance. InvalidArgument when k < 1, k > size()
  // ("Expected n_neighbors <= n_samples, but n_samples = 5, n_neighbors = 11") or the
  // query has the wrong size or non-finite values.
  Result<std::vector<Neighbor>> Search(std::span<const double> query, int k) const;

  size_t size() const { return size_; }
  size_t dim() const { return dim_; }
  const Metric& metric() const { return metric_; }
  std::span<const double> row(size_t index) const {  // as added (not normalised)
    return std::span<const double>(
        blocks_[index / kBlockRows]->rows.get() + (index % kBlockRows) * dim_, dim_);
  }
  int64_t id(size_t index) const {
    return blocks_[index / kBlockRows]->ids[index % kBlockRows];
  }
  Label label(size_t index) const {
    return blocks_[index / kBlockRows]->labels[index % kBlockRows];
  }

 private:
  struct Block {  // kBlockRows rows; rows [0, filled) are immutable once written
    std::unique_ptr<double[]> rows;        // kBlockRows * dim, as added
    std::unique_ptr<double[]> normalized;  // cosine only: rows scaled to unit norm (sklearn)
    std::unique_ptr<int64_t[]> ids;
    std::unique_ptr<Label[]> labels;
  };
  std::shared_ptr<Block> NewBlock() const;

  Metric metric_;
  size_t dim_;
  size_t size_ = 0;
  std::vector<std::shared_ptr<Block>> blocks_;  // ceil(size_ / kBlockRows) blocks, shared
  bool owns_tail_ = false;  // this index allocated blocks_.back() and may append into it
};

}  // namespace forceverify
