#include "forceverify/io/features.h"

#include <iterator>

#include <fmt/format.h>

#include "core/io/text_file.h"

namespace forceverify::io {

Result<FeatureMatrix> ComputeFeatures(const Dataset& dataset, const FeatureParams& params) {
  if (auto s = params.Validate(); !s) return std::unexpected(s.error());
  FeatureMatrix out;
  out.ids.reserve(dataset.trials.size());
  out.labels.reserve(dataset.trials.size());
  for (const Trial& trial : dataset.trials) {
    auto features = ExtractFeatures(trial.trace, params);
    if (!features) {
      return MakeError(features.error().code,
                       fmt::format("{}: {}", dataset.source, features.error().message));
    }
    if (out.ids.empty()) {
      out.dim = features->size();
      out.values.reserve(dataset.trials.size() * out.dim);
    } else if (features->size() != out.dim) {
      return InvalidArgument(fmt::format("{}: trial '{}' gives {} features, trial '{}' gave {}",
                                         dataset.source, trial.trace.id, features->size(),
                                         out.ids.front(), out.dim));
    }
    out.ids.push_back(trial.trace.id);
    out.labels.push_back(trial.label);
    out.values.insert(out.values.end(), features->begin(), features->end());
  }
  return out;
}

Result<FeatureMatrix> LoadFeatures(const std::filesystem::path& path, const LoadOptions& options,
                                   const FeatureParams& params) {
  auto dataset = LoadDataset(path, options);
  if (!dataset) return std::unexpected(dataset.error());
  return ComputeFeatures(*dataset, params);
}

Status WriteFeatureCsv(const std::filesystem::path& file, const FeatureMatrix& features) {
  if (features.labels.size() != features.ids.size() ||
      features.values.size() != features.ids.size() * features.dim) {
    return InvalidArgument(fmt::format("{}: inconsistent feature matrix ({} ids, {} labels, {} "
                                       "values of dim {})", file.string(), features.ids.size(),
                                       features.labels.size(), features.values.size(), features.dim));
  }
  fmt::memory_buffer out;
  auto it = std::back_inserter(out);
  fmt::format_to(it, "id,label");
  for (size_t j = 0; j < features.dim; ++j) fmt::format_to(it, ",x{}", j);
  out.push_back('\n');
  for (size_t i = 0; i < features.rows(); ++i) {
    const std::string& id = features.ids[i];
    if (id.empty() || id.find_first_of(",\r\n") != std::string::npos) {
      return InvalidArgument(fmt::format("{}: trial id '{}' cannot be written to a CSV field",
                                         file.string(), id));
    }
    const auto& label = features.labels[i];
    fmt::format_to(it, "{},{}", id, !label ? "" : *label == Label::kPositive ? "1" : "0");
    for (double v : features.row(i)) fmt::format_to(it, ",{:.17g}", v);
    out.push_back('\n');
  }
  return internal::WriteFileAtomically(file, std::string_view(out.data(), out.size()));
}

}  // namespace forceverify::io
