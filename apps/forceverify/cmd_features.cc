// forceverify features: a dataset -> one feature vector per trial, as a CSV
// "id,label,x0,...", values with %.17g (reads back bit for bit).
#include <cstdio>
#include <memory>
#include <string>

#include <fmt/format.h>

#include "cli_util.h"
#include "commands.h"
#include "forceverify/io/dataset.h"
#include "forceverify/io/features.h"

namespace forceverify::cli {
namespace {

struct FeaturesArgs {
  std::string data;
  std::string out;
  bool unlabelled = false;
  DataOptions data_options;
};

Status RunFeatures(const FeaturesArgs& args) {
  auto load = MakeLoadOptions(args.data_options, args.unlabelled);
  if (!load) return std::unexpected(load.error());
  auto params = MakeFeatureParams(args.data_options);
  if (!params) return std::unexpected(params.error());
  auto dataset = io::LoadDataset(args.data, *load);
  if (!dataset) return std::unexpected(dataset.error());
  auto features = io::ComputeFeatures(*dataset, *params);
  if (!features) return std::unexpected(features.error());
  if (auto s = io::WriteFeatureCsv(args.out, *features); !s) return s;
  size_t positives = 0, negatives = 0;
  for (const auto& label : features->labels) {
    if (label) (*label == Label::kPositive ? positives : negatives)++;
  }
  const Trace& first = dataset->trials.front().trace;
  std::printf("%s", fmt::format("read {} trials ({} positive, {} negative, {} unlabelled) from {} "
                                "[{}], {} samples at {:.9g} Hz\n",
                                features->rows(), positives, negatives,
                                features->rows() - positives - negatives, dataset->source,
                                io::DatasetFormatName(dataset->format), first.num_samples(),
                                first.sample_rate_hz).c_str());
  std::printf("%s", fmt::format("wrote {} x {} features ({}) to {}\n", features->rows(),
                                features->dim, params->ToString(), args.out).c_str());
  return {};
}

}  // namespace

void AddFeaturesCommand(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<FeaturesArgs>();
  auto* cmd = app.add_subcommand(
      "features",
      "Compute the feature vector of every trial of a dataset (axis -> time window -> "
      "Savitzky-Golay -> mean down-sampling) and write id,label,x0,... as CSV");
  cmd->add_option("--data", args->data,
                  "dataset: a folder of per-trial CSVs or ur_rtde recordings, a wide CSV, "
                  "X.npy or a folder with X.npy/y.npy")
      ->required();
  cmd->add_option("--out", args->out, "output CSV file")->required();
  cmd->add_flag("--unlabelled", args->unlabelled,
                "accept trials without a label (written with an empty label field)");
  AddDataOptions(cmd, &args->data_options);
  cmd->callback([args, exit_code] {
    if (auto s = RunFeatures(*args); !s) *exit_code = ReportError(s.error());
  });
}

}  // namespace forceverify::cli
