// Dataset -> feature matrix: the feature pipeline (signal.h) applied to every trial of a
// dataset, and the feature CSV the `features` command writes. Used by the CLI, the
// experiments and the store. Thread-compatible (no shared state).
#pragma once

#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "forceverify/io/dataset.h"
#include "forceverify/signal.h"
#include "forceverify/status.h"
#include "forceverify/trace.h"

namespace forceverify::io {

// One feature vector per trial, row-major. All rows have `dim` values.
struct FeatureMatrix {
  std::vector<std::string> ids;             // trial ids, in dataset order
  std::vector<std::optional<Label>> labels;  // ids.size() entries; nullopt = unlabelled
  size_t dim = 0;                            // features per row
  std::vector<double> values;                // ids.size() * dim

  size_t rows() const { return ids.size(); }
  std::span<const double> row(size_t i) const { return {values.data() + i * dim, dim}; }
};

// ExtractFeatures(trial.trace, params) for every trial. The error of the first trial that
// fails is returned, prefixed with the dataset source; rows of different lengths (cannot
// happen for a validated Dataset) are InvalidArgument.
Result<FeatureMatrix> ComputeFeatures(const Dataset& dataset, const FeatureParams& params);

// LoadDataset(path, options) then ComputeFeatures(.., params).
Result<FeatureMatrix> LoadFeatures(const std::filesystem::path& path, const LoadOptions& options,
                                   const FeatureParams& params);

// Writes "id,label,x0,...,x{dim-1}" and one row per trial: label 1 (positive), 0
// (negative) or empty (unlabelled), values with %.17g so they read back bit for bit. The
// result is itself a wide CSV that LoadDataset reads. Written to a temporary file and
// renamed.
Status WriteFeatureCsv(const std::filesystem::path& file, const FeatureMatrix& features);

}  // namespace forceverify::io
