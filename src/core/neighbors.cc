#include "forceverify/neighbors.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include "format_util.h"

namespace forceverify {
namespace {

// sklearn.preprocessing.normalize: rows whose norm is below 10 * eps are left unscaled.
constexpr double kMinNorm = 10.0 * std::numeric_limits<double>::epsilon();

double Norm(const double* x, size_t dim) {
  double acc = 0.0;
  for (size_t j = 0; j < dim; ++j) acc += x[j] * x[j];
  return std::sqrt(acc);
}

// out = x / |x| (sklearn's rule); out may alias nothing.
void NormalizeInto(const double* x, size_t dim, double* out) {
  double norm = Norm(x, dim);
  if (norm < kMinNorm) norm = 1.0;
  for (size_t j = 0; j < dim; ++j) out[j] = x[j] / norm;
}

double ClipCosine(double d) { return std::clamp(d, 0.0, 2.0); }

// A small non-negative integer exponent lets minkowski avoid std::pow.
int IntegerExponent(double p) {
  if (p >= 1.0 && p <= 8.0 && p == std::floor(p)) return static_cast<int>(p);
  return 0;
}

inline double PowAbs(double d, double p, int ip) {
  d = std::abs(d);
  if (ip == 0) return std::pow(d, p);
  double r = d;
  for (int i = 1; i < ip; ++i) r *= d;
  return r;
}

// Ranking key of one row: a strictly increasing function of the distance, cheaper to
// compute (squared euclidean, minkowski sum before the root). Key -> distance below.
struct Kernel {
  MetricKind kind;
  double p;
  int ip;

  double Key(const double* a, const double* b, size_t dim) const {
    switch (kind) {
      case MetricKind::kCosine: {
        double acc0 = 0.0, acc1 = 0.0, acc2 = 0.0, acc3 = 0.0;
        size_t j = 0;
        for (; j + 4 <= dim; j += 4) {
          acc0 += a[j] * b[j];
          acc1 += a[j + 1] * b[j + 1];
          acc2 += a[j + 2] * b[j + 2];
          acc3 += a[j + 3] * b[j + 3];
        }
        for (; j < dim; ++j) acc0 += a[j] * b[j];
        return ClipCosine(1.0 - ((acc0 + acc1) + (acc2 + acc3)));
      }
      case MetricKind::kEuclidean: {
        double acc0 = 0.0, acc1 = 0.0, acc2 = 0.0, acc3 = 0.0;
        size_t j = 0;
        for (; j + 4 <= dim; j += 4) {
          const double d0 = a[j] - b[j], d1 = a[j + 1] - b[j + 1];
          const double d2 = a[j + 2] - b[j + 2], d3 = a[j + 3] - b[j + 3];
          acc0 += d0 * d0;
          acc1 += d1 * d1;
          acc2 += d2 * d2;
          acc3 += d3 * d3;
        }
        for (; j < dim; ++j) {
          const double d = a[j] - b[j];
          acc0 += d * d;
        }
        return (acc0 + acc1) + (acc2 + acc3);
      }
      case MetricKind::kManhattan: {
        double acc0 = 0.0, acc1 = 0.0, acc2 = 0.0, acc3 = 0.0;
        size_t j = 0;
        for (; j + 4 <= dim; j += 4) {
          acc0 += std::abs(a[j] - b[j]);
          acc1 += std::abs(a[j + 1] - b[j + 1]);
          acc2 += std::abs(a[j + 2] - b[j + 2]);
          acc3 += std::abs(a[j + 3] - b[j + 3]);
        }
        for (; j < dim; ++j) acc0 += std::abs(a[j] - b[j]);
        return (acc0 + acc1) + (acc2 + acc3);
      }
      case MetricKind::kMinkowski: {
        double acc = 0.0;
        for (size_t j = 0; j < dim; ++j) acc += PowAbs(a[j] - b[j], p, ip);
        return acc;
      }
    }
    return std::numeric_limits<double>::quiet_NaN();
  }

  double KeyToDistance(double key) const {
    switch (kind) {
      case MetricKind::kCosine:
      case MetricKind::kManhattan:
        return key;
      case MetricKind::kEuclidean:
        return std::sqrt(key);
      case MetricKind::kMinkowski:
        return ip == 1 ? key : std::pow(key, 1.0 / p);
    }
    return key;
  }
};

Status CheckMetric(const Metric& metric) {
  if (metric.kind == MetricKind::kMinkowski && !(metric.p >= 1.0 && std::isfinite(metric.p))) {
    return InvalidArgument("metric minkowski: p must be finite and >= 1, got " +
                           internal::FormatDouble(metric.p));
  }
  return {};
}

Status CheckVector(std::span<const double> x, size_t dim, std::string_view what) {
  if (x.size() != dim) {
    return InvalidArgument(std::string(what) + " has " + std::to_string(x.size()) +
                           " features, the index " + std::to_string(dim));
  }
  for (size_t j = 0; j < x.size(); ++j) {
    if (!std::isfinite(x[j])) {
      return InvalidArgument(std::string(what) + ": feature " + std::to_string(j) +
                             " is not finite: " + internal::FormatDouble(x[j]));
    }
  }
  return {};
}

}  // namespace

std::string Metric::ToString() const {
  switch (kind) {
    case MetricKind::kCosine:
      return "cosine";
    case MetricKind::kEuclidean:
      return "euclidean";
    case MetricKind::kManhattan:
      return "manhattan";
    case MetricKind::kMinkowski:
      return "minkowski:" + internal::FormatDouble(p);
  }
  return "unknown";
}

Result<Metric> Metric::Parse(std::string_view text) {
  std::string lower(text);
  std::transform(lower.begin(), lower.end(), lower.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (lower == "cosine") return Metric{MetricKind::kCosine, 2.0};
  if (lower == "euclidean") return Metric{MetricKind::kEuclidean, 2.0};
  if (lower == "manhattan") return Metric{MetricKind::kManhattan, 1.0};
  if (lower == "minkowski") return Metric{MetricKind::kMinkowski, 2.0};
  if (lower.starts_with("minkowski:")) {
    auto p = internal::ParseDouble(std::string_view(lower).substr(10));
    if (!p || !std::isfinite(*p) || *p < 1.0) {
      return InvalidArgument("metric '" + std::string(text) +
                             "': minkowski p must be a finite number >= 1");
    }
    return Metric{MetricKind::kMinkowski, *p};
  }
  return InvalidArgument("unknown metric '" + std::string(text) +
                         "' (expected cosine, euclidean, manhattan or minkowski:P)");
}

double Metric::Distance(std::span<const double> a, std::span<const double> b) const {
  if (a.size() != b.size()) return std::numeric_limits<double>::quiet_NaN();
  const Kernel kernel{kind, p, IntegerExponent(p)};
  if (kind == MetricKind::kCosine) {
    std::vector<double> na(a.size()), nb(b.size());
    NormalizeInto(a.data(), a.size(), na.data());
    NormalizeInto(b.data(), b.size(), nb.data());
    return kernel.Key(na.data(), nb.data(), a.size());
  }
  return kernel.KeyToDistance(kernel.Key(a.data(), b.data(), a.size()));
}

NeighborIndex::NeighborIndex(Metric metric, size_t dim) : metric_(metric), dim_(dim) {}

// A copy shares the blocks but never appends into them (owns_tail_ stays with the original).
NeighborIndex::NeighborIndex(const NeighborIndex& other)
    : metric_(other.metric_), dim_(other.dim_), size_(other.size_), blocks_(other.blocks_) {}

NeighborIndex& NeighborIndex::operator=(const NeighborIndex& other) {
  if (this == &other) return *this;
  metric_ = other.metric_;
  dim_ = other.dim_;
  size_ = other.size_;
  blocks_ = other.blocks_;
  owns_tail_ = false;
  return *this;
}

NeighborIndex::NeighborIndex(NeighborIndex&& other) noexcept
    : metric_(other.metric_),
      dim_(other.dim_),
      size_(std::exchange(other.size_, 0)),
      blocks_(std::move(other.blocks_)),
      owns_tail_(std::exchange(other.owns_tail_, false)) {
  other.blocks_.clear();
}

NeighborIndex& NeighborIndex::operator=(NeighborIndex&& other) noexcept {
  if (this == &other) return *this;
  metric_ = other.metric_;
  dim_ = other.dim_;
  size_ = std::exchange(other.size_, 0);
  blocks_ = std::move(other.blocks_);
  other.blocks_.clear();
  owns_tail_ = std::exchange(other.owns_tail_, false);
  return *this;
}

std::shared_ptr<NeighborIndex::Block> NeighborIndex::NewBlock() const {
  auto block = std::make_shared<Block>();
  // Not value-initialised: rows are written by Add() before any reader can see them.
  block->rows = std::make_unique_for_overwrite<double[]>(kBlockRows * dim_);
  if (metric_.kind == MetricKind::kCosine) {
    block->normalized = std::make_unique_for_overwrite<double[]>(kBlockRows * dim_);
  }
  block->ids = std::make_unique_for_overwrite<int64_t[]>(kBlockRows);
  block->labels = std::make_unique_for_overwrite<Label[]>(kBlockRows);
  return block;
}

Status NeighborIndex::Add(int64_t id, std::span<const double> x, Label label) {
  if (auto ok = CheckMetric(metric_); !ok) return ok;
  if (auto ok = CheckVector(x, dim_, "trial " + std::to_string(id)); !ok) return ok;
  const size_t slot = size_ % kBlockRows;
  if (slot == 0) {
    blocks_.push_back(NewBlock());
    owns_tail_ = true;
  } else if (!owns_tail_) {
    // Copy on write: the partial last block is shared with the index this one was copied
    // from (or a copy of it), which may append into it; take a private copy of its prefix.
    auto fresh = NewBlock();
    const Block& old = *blocks_.back();
    std::copy_n(old.rows.get(), slot * dim_, fresh->rows.get());
    if (metric_.kind == MetricKind::kCosine) {
      std::copy_n(old.normalized.get(), slot * dim_, fresh->normalized.get());
    }
    std::copy_n(old.ids.get(), slot, fresh->ids.get());
    std::copy_n(old.labels.get(), slot, fresh->labels.get());
    blocks_.back() = std::move(fresh);
    owns_tail_ = true;
  }
  Block& block = *blocks_.back();
  double* dst = block.rows.get() + slot * dim_;
  std::copy(x.begin(), x.end(), dst);
  if (metric_.kind == MetricKind::kCosine) {
    NormalizeInto(x.data(), dim_, block.normalized.get() + slot * dim_);
  }
  block.ids[slot] = id;
  block.labels[slot] = label;
  ++size_;
  return {};
}

Result<std::vector<Neighbor>> NeighborIndex::Search(std::span<const double> query, int k) const {
  if (auto ok = CheckMetric(metric_); !ok) return std::unexpected(ok.error());
  if (k < 1) return InvalidArgument("Expected n_neighbors > 0. Got " + std::to_string(k));
  if (static_cast<size_t>(k) > size()) {
    return InvalidArgument("Expected n_neighbors <= n_samples, but n_samples = " +
                           std::to_string(size()) + ", n_neighbors = " + std::to_string(k));
  }
  if (auto ok = CheckVector(query, dim_, "query"); !ok) return std::unexpected(ok.error());

  const Kernel kernel{metric_.kind, metric_.p, IntegerExponent(metric_.p)};
  const size_t n = size();
  std::vector<std::pair<double, size_t>> keyed(n);
  if (metric_.kind == MetricKind::kCosine) {
    std::vector<double> q(dim_);
    NormalizeInto(query.data(), dim_, q.data());
    const Eigen::Map<const Eigen::VectorXd> qv(q.data(), static_cast<Eigen::Index>(dim_));
    if (n == 1) {
      // What the Eigen product below did for a single row (its inner-product fallback).
      const Eigen::Map<const Eigen::VectorXd> r(blocks_[0]->normalized.get(),
                                                static_cast<Eigen::Index>(dim_));
      keyed[0] = {ClipCosine(1.0 - r.dot(qv)), 0};
    } else {
      // Eigen's row-major matrix-vector kernel, block by block (what `rows * qv` runs on a
      // contiguous matrix). Blocks hold a multiple of 8 rows, so every row falls in the same
      // row group as in one product over all n rows: the dots are equal bit for bit.
      using LhsMapper = Eigen::internal::const_blas_data_mapper<double, Eigen::Index, Eigen::RowMajor>;
      using RhsMapper = Eigen::internal::const_blas_data_mapper<double, Eigen::Index, Eigen::ColMajor>;
      using Gemv = Eigen::internal::general_matrix_vector_product<
          Eigen::Index, double, LhsMapper, Eigen::RowMajor, false, double, RhsMapper, false>;
      std::vector<double> dots(std::min(n, kBlockRows));
      for (size_t b = 0, start = 0; start < n; ++b, start += kBlockRows) {
        const size_t rows = std::min(kBlockRows, n - start);
        std::fill_n(dots.begin(), rows, 0.0);
        Gemv::run(static_cast<Eigen::Index>(rows), static_cast<Eigen::Index>(dim_),
                  LhsMapper(blocks_[b]->normalized.get(), static_cast<Eigen::Index>(dim_)),
                  RhsMapper(q.data(), 1), dots.data(), 1, 1.0);
        for (size_t i = 0; i < rows; ++i) keyed[start + i] = {ClipCosine(1.0 - dots[i]), start + i};
      }
    }
  } else {
    for (size_t b = 0, start = 0; start < n; ++b, start += kBlockRows) {
      const size_t rows = std::min(kBlockRows, n - start);
      const double* base = blocks_[b]->rows.get();
      for (size_t i = 0; i < rows; ++i) {
        keyed[start + i] = {kernel.Key(base + i * dim_, query.data(), dim_), start + i};
      }
    }
  }
  // (key, index) is a total order: ties at equal distance go to the lower insertion index.
  const auto kth = keyed.begin() + (k - 1);
  std::nth_element(keyed.begin(), kth, keyed.end());
  std::sort(keyed.begin(), kth + 1);

  std::vector<Neighbor> out;
  out.reserve(static_cast<size_t>(k));
  for (int r = 0; r < k; ++r) {
    const auto& [key, index] = keyed[static_cast<size_t>(r)];
    out.push_back(Neighbor{id(index), index, kernel.KeyToDistance(key), label(index)});
  }
  return out;
}

}  // namespace forceverify
