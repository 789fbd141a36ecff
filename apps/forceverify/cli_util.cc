#include "cli_util.h"

#include <charconv>
#include <cmath>
#include <limits>
#include <string>

namespace forceverify::cli {
namespace {

bool ParseIntText(std::string_view text, int* value) {
  const char* last = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), last, *value);
  return !text.empty() && ec == std::errc() && ptr == last;
}

bool ParseDoubleText(std::string_view text, double* value) {
  const char* last = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), last, *value);
  return !text.empty() && ec == std::errc() && ptr == last;
}

}  // namespace

Result<std::pair<int, int>> ParseIntPair(std::string_view text, std::string_view option) {
  const size_t colon = text.find(':');
  std::pair<int, int> out;
  if (colon == std::string_view::npos || !ParseIntText(text.substr(0, colon), &out.first) ||
      !ParseIntText(text.substr(colon + 1), &out.second)) {
    return InvalidArgument(std::string(option) + ": expected two integers A:B (e.g. 15:2), got '" +
                           std::string(text) + "'");
  }
  return out;
}

Result<std::pair<double, double>> ParseTimeWindow(std::string_view text, std::string_view option) {
  const size_t colon = text.find(':');
  auto bad = [&] {
    return InvalidArgument(std::string(option) +
                           ": expected START:END in seconds (e.g. 0:1.5, 0.5: or 0:inf), got '" +
                           std::string(text) + "'");
  };
  if (colon == std::string_view::npos) return bad();
  const std::string_view start = text.substr(0, colon), end = text.substr(colon + 1);
  std::pair<double, double> out{0.0, std::numeric_limits<double>::infinity()};
  if (!start.empty() && !ParseDoubleText(start, &out.first)) return bad();
  if (!end.empty() && end != "inf" && !ParseDoubleText(end, &out.second)) return bad();
  if (std::isnan(out.first) || std::isnan(out.second)) return bad();
  return out;
}

void AddDataOptions(CLI::App* cmd, DataOptions* options, const std::string& window_option) {
  cmd->add_option("--format", options->format,
                  "dataset format: auto, trial-csv, ur-rtde, wide-csv or npy")
      ->capture_default_str();
  cmd->add_option("--axis", options->axis, "force-torque axis: fx, fy, fz, mx, my or mz")
      ->capture_default_str();
  cmd->add_option(window_option, options->window,
                  "time window START:END [s] relative to the first sample, END exclusive "
                  "(empty END or inf = to the end)")
      ->capture_default_str();
  cmd->add_option("--savgol", options->savgol,
                  "Savitzky-Golay WINDOW:ORDER (odd window, order < window), or off")
      ->capture_default_str();
  cmd->add_option("--reduce", options->reduce, "mean down-sampling factor (>= 1, 1 = off)")
      ->capture_default_str();
  cmd->add_option("--labels", options->labels,
                  "ur_rtde labels file 'file,label' (default <folder>/labels.csv)");
  cmd->add_option("--row-rate", options->row_rate_hz,
                  "sample rate [Hz] of wide-CSV and NPY rows (they carry no timestamps)")
      ->capture_default_str();
  cmd->add_option("--rate-tolerance", options->rate_tolerance,
                  "allowed relative deviation of a timestamp step from the median step, and of "
                  "a file's rate from the first file's")
      ->capture_default_str();
}

Result<io::LoadOptions> MakeLoadOptions(const DataOptions& options, bool allow_unlabelled) {
  io::LoadOptions load;
  auto format = io::ParseDatasetFormat(options.format);
  if (!format) return InvalidArgument("--format: " + format.error().message);
  load.format = *format;
  auto axis = ParseAxis(options.axis);
  if (!axis) return InvalidArgument("--axis: " + axis.error().message);
  load.row_channel = std::string(AxisName(*axis));
  if (!(options.row_rate_hz > 0) || !std::isfinite(options.row_rate_hz)) {
    return InvalidArgument("--row-rate: must be > 0 Hz, got " + std::to_string(options.row_rate_hz));
  }
  load.row_sample_rate_hz = options.row_rate_hz;
  if (!(options.rate_tolerance > 0 && options.rate_tolerance < 1)) {
    return InvalidArgument("--rate-tolerance: must be in (0, 1), got " +
                           std::to_string(options.rate_tolerance));
  }
  load.rate_tolerance = options.rate_tolerance;
  load.labels_file = options.labels;
  load.allow_unlabelled = allow_unlabelled;
  return load;
}

Result<FeatureParams> MakeFeatureParams(const DataOptions& options) {
  FeatureParams params;
  auto axis = ParseAxis(options.axis);
  if (!axis) return InvalidArgument("--axis: " + axis.error().message);
  params.axis = *axis;
  auto window = ParseTimeWindow(options.window, "--window");
  if (!window) return std::unexpected(window.error());
  params.window_start_s = window->first;
  params.window_end_s = window->second;
  if (options.savgol == "off" || options.savgol == "0") {
    params.savgol_window = 0;
    params.savgol_order = 0;
  } else {
    auto savgol = ParseIntPair(options.savgol, "--savgol");
    if (!savgol) return std::unexpected(savgol.error());
    params.savgol_window = savgol->first;
    params.savgol_order = savgol->second;
  }
  params.reduce = options.reduce;
  if (auto s = params.Validate(); !s) return InvalidArgument(s.error().message);
  return params;
}

Result<io::FeatureMatrix> LoadFeatures(const std::string& path, const DataOptions& options,
                                       bool allow_unlabelled) {
  auto load = MakeLoadOptions(options, allow_unlabelled);
  if (!load) return std::unexpected(load.error());
  auto params = MakeFeatureParams(options);
  if (!params) return std::unexpected(params.error());
  return io::LoadFeatures(path, *load, *params);
}

}  // namespace forceverify::cli
