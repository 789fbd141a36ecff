// Helpers shared by the forceverify subcommands: parsing "15:2" / "START:END" option
// values, the dataset + feature options every data-reading command offers, and loading a
// dataset's feature matrix from them. Not thread-safe (CLI setup runs once in main).
#pragma once

#include <string>
#include <string_view>
#include <utility>

#include <CLI/CLI.hpp>

#include "forceverify/io/dataset.h"
#include "forceverify/io/features.h"
#include "forceverify/signal.h"
#include "forceverify/status.h"

namespace forceverify::cli {

// "15:2" -> {15, 2}. InvalidArgument naming `option` unless two integers separated by ':'.
Result<std::pair<int, int>> ParseIntPair(std::string_view text, std::string_view option);

// "START:END" in seconds -> {start, end}; an empty START is 0, an empty END or "inf" is
// +infinity ("0.5:" = from 0.5 s to the end). InvalidArgument naming `option` otherwise;
// the range itself (start >= 0, end > start) is checked by FeatureParams::Validate.
Result<std::pair<double, double>> ParseTimeWindow(std::string_view text, std::string_view option);

// The options of a command that reads a dataset and turns it into features. Defaults are
// the paper's (Fz, whole trace, Savitzky-Golay 15:2, reduce 10).
struct DataOptions {
  std::string format = "auto";  // auto, trial-csv, ur-rtde, wide-csv, npy
  std::string axis = "fz";      // fx, fy, fz, mx, my, mz
  std::string window = "0:inf";  // [START, END) seconds
  std::string savgol = "15:2";   // WINDOW:ORDER, or "off" / "0"
  int reduce = 10;               // mean down-sampling factor, >= 1
  std::string labels;            // ur_rtde labels file (default <folder>/labels.csv)
  double row_rate_hz = 500.0;    // sample rate of wide-CSV / NPY rows
  double rate_tolerance = 0.01;  // relative timestamp-step tolerance
};

// Registers --format, --axis, --window, --savgol, --reduce, --labels, --row-rate,
// --rate-tolerance on `cmd`, writing into *options (which must outlive parsing). A command
// that already uses --window for something else passes another name for the time window
// (e.g. "--time-window").
void AddDataOptions(CLI::App* cmd, DataOptions* options,
                    const std::string& window_option = "--window");

// The LoadOptions / FeatureParams the options describe; InvalidArgument naming the option.
// Wide-CSV / NPY rows are given the chosen axis as channel name.
Result<io::LoadOptions> MakeLoadOptions(const DataOptions& options, bool allow_unlabelled);
Result<FeatureParams> MakeFeatureParams(const DataOptions& options);

// LoadDataset + ComputeFeatures for `path` under `options`.
Result<io::FeatureMatrix> LoadFeatures(const std::string& path, const DataOptions& options,
                                       bool allow_unlabelled);

}  // namespace forceverify::cli
