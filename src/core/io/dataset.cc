#include "forceverify/io/dataset.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <iterator>
#include <map>
#include <optional>
#include <set>
#include <system_error>
#include <utility>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "core/io/text_file.h"
#include "forceverify/io/npy.h"

namespace forceverify::io {
namespace {

using internal::CsvFile;
using internal::Lower;

struct Column {
  std::string_view header;   // canonical spelling, for messages ("FZ_Base")
  std::string_view channel;  // channel name ("fz")
};

constexpr std::array<Column, 6> kTrialColumns = {{{"FX_Base", "fx"},
                                                  {"FY_Base", "fy"},
                                                  {"FZ_Base", "fz"},
                                                  {"MuX_Base", "mx"},
                                                  {"MuY_Base", "my"},
                                                  {"MuZ_Base", "mz"}}};
constexpr std::array<Column, 6> kUrRtdeColumns = {{{"actual_TCP_force_0", "fx"},
                                                   {"actual_TCP_force_1", "fy"},
                                                   {"actual_TCP_force_2", "fz"},
                                                   {"actual_TCP_force_3", "mx"},
                                                   {"actual_TCP_force_4", "my"},
                                                   {"actual_TCP_force_5", "mz"}}};
constexpr std::string_view kUrRtdePrefix = "timestamp,actual_TCP_force_0";

bool EndsWithNoCase(std::string_view text, std::string_view suffix) {
  return text.size() >= suffix.size() && Lower(text.substr(text.size() - suffix.size())) == Lower(suffix);
}

// Reads a CSV with one time column and six required force-torque columns; every other
// column becomes a lower-cased channel after them.
Result<Trace> ReadTimestampedCsv(const std::filesystem::path& file, std::string_view time_column,
                                 const std::array<Column, 6>& required, double tolerance) {
  auto csv_or = internal::ReadCsv(file);
  if (!csv_or) return std::unexpected(csv_or.error());
  const CsvFile& csv = *csv_or;

  // Map header columns to channels.
  std::optional<size_t> time_index;
  std::vector<std::optional<size_t>> required_index(required.size());
  std::vector<std::pair<size_t, std::string>> other;  // column index, channel name
  std::set<std::string> seen;
  for (size_t c = 0; c < csv.header.size(); ++c) {
    const std::string lower = Lower(csv.header[c]);
    if (lower.empty()) {
      return InvalidArgument(fmt::format("{}:1: column {} has an empty name", csv.name, c + 1));
    }
    if (!seen.insert(lower).second) {
      return InvalidArgument(fmt::format("{}:1: duplicate column '{}'", csv.name, csv.header[c]));
    }
    if (lower == Lower(time_column)) {
      time_index = c;
      continue;
    }
    bool is_required = false;
    for (size_t r = 0; r < required.size(); ++r) {
      if (lower == Lower(required[r].header)) {
        required_index[r] = c;
        is_required = true;
      }
    }
    if (!is_required) other.emplace_back(c, lower);
  }
  if (!time_index) {
    return InvalidArgument(fmt::format("{}:1: missing column '{}'", csv.name, time_column));
  }
  for (size_t r = 0; r < required.size(); ++r) {
    if (!required_index[r]) {
      return InvalidArgument(fmt::format("{}:1: missing column '{}'", csv.name, required[r].header));
    }
  }
  for (const auto& [c, name] : other) {
    for (const Column& col : required) {
      if (name == col.channel) {
        return InvalidArgument(fmt::format("{}:1: column '{}' clashes with the channel of '{}'",
                                           csv.name, csv.header[c], col.header));
      }
    }
  }

  // Parse every value.
  const size_t n = csv.rows.size();
  std::vector<std::vector<double>> values(csv.header.size(), std::vector<double>(n));
  for (size_t row = 0; row < n; ++row) {
    const std::string where = csv.Where(row);
    for (size_t c = 0; c < csv.header.size(); ++c) {
      auto v = internal::ParseFiniteDouble(csv.rows[row][c], where, csv.header[c]);
      if (!v) return std::unexpected(v.error());
      values[c][row] = *v;
    }
  }
  auto rate = internal::SampleRateFromTimestamps(values[*time_index], csv.line_numbers, csv.name,
                                                 csv.header[*time_index], tolerance);
  if (!rate) return std::unexpected(rate.error());

  Trace trace;
  trace.id = file.stem().string();
  trace.sample_rate_hz = *rate;
  trace.start_time_s = values[*time_index][0];
  for (size_t r = 0; r < required.size(); ++r) {
    trace.channel_names.emplace_back(required[r].channel);
    trace.channels.push_back(std::move(values[*required_index[r]]));
  }
  for (auto& [c, name] : other) {
    trace.channel_names.push_back(name);
    trace.channels.push_back(std::move(values[c]));
  }
  return trace;
}

// "<stem>_True" -> (stem, positive); "<stem>_False" -> (stem, negative); else (name, nullopt).
std::pair<std::string, std::optional<Label>> SplitLabelSuffix(std::string_view stem) {
  if (EndsWithNoCase(stem, "_True")) return {std::string(stem.substr(0, stem.size() - 5)), Label::kPositive};
  if (EndsWithNoCase(stem, "_False")) return {std::string(stem.substr(0, stem.size() - 6)), Label::kNegative};
  return {std::string(stem), std::nullopt};
}

// The regular *.csv files of a folder in file-name order, except `exclude`.
Result<std::vector<std::filesystem::path>> ListCsvFiles(const std::filesystem::path& dir,
                                                        const std::filesystem::path& exclude) {
  std::vector<std::filesystem::path> files;
  std::error_code ec;
  for (std::filesystem::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    if (!it->is_regular_file(ec)) continue;
    if (Lower(it->path().extension().string()) != ".csv") continue;
    if (!exclude.empty() && std::filesystem::equivalent(it->path(), exclude, ec)) continue;
    files.push_back(it->path());
  }
  if (ec) return IOError(fmt::format("{}: cannot list folder: {}", dir.string(), ec.message()));
  std::sort(files.begin(), files.end(),
            [](const auto& a, const auto& b) { return a.filename() < b.filename(); });
  return files;
}

struct Loaded {
  Dataset dataset;
  std::vector<std::string> origins;  // where each trial came from, for messages
};

Result<Loaded> LoadTrialCsvDir(const std::filesystem::path& dir, const LoadOptions& options) {
  auto files = ListCsvFiles(dir, {});
  if (!files) return std::unexpected(files.error());
  Loaded out;
  for (const auto& file : *files) {
    auto [id, label] = SplitLabelSuffix(file.stem().string());
    if (!label && !options.allow_unlabelled) {
      return InvalidArgument(fmt::format(
          "{}: unreadable label: the file name must end in _True.csv or _False.csv", file.string()));
    }
    auto trace = ReadTrialCsv(file, options.rate_tolerance);
    if (!trace) return std::unexpected(trace.error());
    trace->id = id;
    out.dataset.trials.push_back(Trial{std::move(*trace), label});
    out.origins.push_back(file.string());
  }
  return out;
}

Result<Loaded> LoadUrRtdeDir(const std::filesystem::path& dir, const LoadOptions& options) {
  const std::filesystem::path labels_file =
      options.labels_file.empty() ? dir / "labels.csv" : options.labels_file;
  std::error_code ec;
  if (!std::filesystem::exists(labels_file, ec)) {
    return NotFound(fmt::format("{}: labels file not found (ur_rtde recordings need a CSV "
                                "'file,label' naming each recording's label)",
                                labels_file.string()));
  }
  auto files = ListCsvFiles(dir, labels_file);
  if (!files) return std::unexpected(files.error());
  auto labels_csv = internal::ReadCsv(labels_file);
  if (!labels_csv) return std::unexpected(labels_csv.error());
  const CsvFile& labels = *labels_csv;
  if (labels.header.size() != 2 || Lower(labels.header[0]) != "file" ||
      Lower(labels.header[1]) != "label") {
    return InvalidArgument(fmt::format("{}:1: expected the header 'file,label', found '{}'",
                                       labels.name, fmt::join(labels.header, ",")));
  }
  // Resolve each entry (a file name or a stem) to a recording.
  std::map<std::string, std::pair<std::optional<Label>, size_t>> by_file;  // file name -> label, line
  for (size_t row = 0; row < labels.rows.size(); ++row) {
    const std::string entry(labels.rows[row][0]);
    std::string match;
    for (const auto& f : *files) {
      if (f.filename().string() == entry || f.stem().string() == entry) match = f.filename().string();
    }
    if (match.empty()) {
      return InvalidArgument(fmt::format("{}field file: no recording '{}' in {}", labels.Where(row),
                                         entry, dir.string()));
    }
    auto label = ParseLabel(labels.rows[row][1]);
    if (!label) {
      return InvalidArgument(fmt::format("{}field label: {}", labels.Where(row), label.error().message));
    }
    auto [it, inserted] = by_file.emplace(match, std::make_pair(*label, labels.line_numbers[row]));
    if (!inserted) {
      return InvalidArgument(fmt::format("{}field file: second label for '{}' (first on line {})",
                                         labels.Where(row), match, it->second.second));
    }
  }
  Loaded out;
  for (const auto& file : *files) {
    auto it = by_file.find(file.filename().string());
    if (it == by_file.end()) {
      return InvalidArgument(fmt::format("{}: unreadable label: no entry in {}", file.string(),
                                         labels.name));
    }
    auto trace = ReadUrRtdeCsv(file, options.rate_tolerance);
    if (!trace) return std::unexpected(trace.error());
    out.dataset.trials.push_back(Trial{std::move(*trace), it->second.first});
    out.origins.push_back(file.string());
  }
  return out;
}

Result<Loaded> LoadWideCsv(const std::filesystem::path& file, const LoadOptions& options) {
  auto csv_or = internal::ReadCsv(file);
  if (!csv_or) return std::unexpected(csv_or.error());
  const CsvFile& csv = *csv_or;
  std::optional<size_t> id_index, label_index;
  std::vector<size_t> feature_index;
  char prefix = 0;
  for (size_t c = 0; c < csv.header.size(); ++c) {
    const std::string name = Lower(csv.header[c]);
    if (name == "id" && !id_index && feature_index.empty()) {
      id_index = c;
    } else if (name == "label" && !label_index && feature_index.empty()) {
      label_index = c;
    } else {
      if (prefix == 0 && !name.empty() && (name[0] == 'f' || name[0] == 'x')) prefix = name[0];
      const std::string expected = fmt::format("{}{}", prefix ? prefix : 'f', feature_index.size());
      if (name != expected) {
        return InvalidArgument(fmt::format(
            "{}:1: column {} '{}': expected '{}' (a wide CSV is [id,]label,f0,...,fN or "
            "[id,]label,x0,...,xN)", csv.name, c + 1, csv.header[c], expected));
      }
      feature_index.push_back(c);
    }
  }
  if (!label_index) return InvalidArgument(fmt::format("{}:1: missing column 'label'", csv.name));
  if (feature_index.empty()) {
    return InvalidArgument(fmt::format("{}:1: no feature columns (f0,... or x0,...)", csv.name));
  }
  Loaded out;
  for (size_t row = 0; row < csv.rows.size(); ++row) {
    const std::string where = csv.Where(row);
    Trial trial;
    trial.trace.id = id_index ? std::string(csv.rows[row][*id_index]) : std::to_string(row);
    if (trial.trace.id.empty()) return InvalidArgument(where + "field id: empty value");
    const std::string_view label_text = csv.rows[row][*label_index];
    if (label_text.empty() && options.allow_unlabelled) {
      trial.label = std::nullopt;
    } else if (label_text.empty()) {
      return InvalidArgument(where + "field label: unreadable label: empty value");
    } else {
      auto label = ParseLabel(label_text);
      if (!label) return InvalidArgument(where + "field label: " + label.error().message);
      trial.label = *label;
    }
    std::vector<double> samples(feature_index.size());
    for (size_t j = 0; j < feature_index.size(); ++j) {
      const size_t c = feature_index[j];
      auto v = internal::ParseFiniteDouble(csv.rows[row][c], where, csv.header[c]);
      if (!v) return std::unexpected(v.error());
      samples[j] = *v;
    }
    trial.trace.sample_rate_hz = options.row_sample_rate_hz;
    trial.trace.channel_names.push_back(options.row_channel);
    trial.trace.channels.push_back(std::move(samples));
    out.dataset.trials.push_back(std::move(trial));
    out.origins.push_back(fmt::format("{}:{}", csv.name, csv.line_numbers[row]));
  }
  return out;
}

Result<Loaded> LoadNpyPair(const std::filesystem::path& x_file, const LoadOptions& options) {
  const std::filesystem::path y_file = x_file.parent_path() / "y.npy";
  if (x_file.filename() == "y.npy") {
    return InvalidArgument(fmt::format("{}: is the label array; pass X.npy or its folder",
                                       x_file.string()));
  }
  auto x = ReadNpy(x_file);
  if (!x) return std::unexpected(x.error());
  auto y = ReadNpy(y_file);
  if (!y) return std::unexpected(y.error());
  if (!x->is_real()) {
    return InvalidArgument(fmt::format("{}: field descr: dtype '{}': X must be float64 ('<f8') or "
                                       "float32 ('<f4')", x_file.string(), x->descr));
  }
  if (x->shape.size() != 2) {
    return InvalidArgument(fmt::format("{}: field shape: X must be 2-D (trials x samples), has {} "
                                       "dimension(s)", x_file.string(), x->shape.size()));
  }
  if (y->is_real()) {
    return InvalidArgument(fmt::format("{}: field descr: dtype '{}': labels must be integers ('<i8', "
                                       "'<i4', '|u1' or '|b1')", y_file.string(), y->descr));
  }
  if (y->shape.size() != 1 || y->shape[0] != x->shape[0]) {
    return InvalidArgument(fmt::format("{}: field shape: expected ({},) to match X's {} rows, found "
                                       "{} dimension(s) of {} values", y_file.string(),
                                       x->shape[0], x->shape[0], y->shape.size(), y->size()));
  }
  const size_t rows = x->shape[0], cols = x->shape[1];
  Loaded out;
  for (size_t i = 0; i < rows; ++i) {
    const int64_t label = y->integer[i];
    if (label != 0 && label != 1) {
      return InvalidArgument(fmt::format("{}: element {}: unreadable label {} (expected 0 or 1)",
                                         y_file.string(), i, label));
    }
    std::vector<double> samples(x->real.begin() + static_cast<std::ptrdiff_t>(i * cols),
                                x->real.begin() + static_cast<std::ptrdiff_t>((i + 1) * cols));
    for (size_t j = 0; j < cols; ++j) {
      if (!std::isfinite(samples[j])) {
        return InvalidArgument(fmt::format("{}: row {}, column {}: NaN or Inf value: {}",
                                           x_file.string(), i, j, samples[j]));
      }
    }
    Trial trial;
    trial.trace.id = std::to_string(i);
    trial.trace.sample_rate_hz = options.row_sample_rate_hz;
    trial.trace.channel_names.push_back(options.row_channel);
    trial.trace.channels.push_back(std::move(samples));
    trial.label = label == 1 ? Label::kPositive : Label::kNegative;
    out.dataset.trials.push_back(std::move(trial));
    out.origins.push_back(fmt::format("{}: row {}", x_file.string(), i));
  }
  return out;
}

Result<DatasetFormat> DetectFormat(const std::filesystem::path& path, const LoadOptions& options) {
  std::error_code ec;
  const std::string ext = Lower(path.extension().string());
  if (std::filesystem::is_directory(path, ec)) {
    if (std::filesystem::exists(path / "X.npy", ec) && std::filesystem::exists(path / "y.npy", ec)) {
      return DatasetFormat::kNpy;
    }
    auto files = ListCsvFiles(path, options.labels_file);
    if (!files) return std::unexpected(files.error());
    if (files->empty()) {
      return InvalidArgument(fmt::format("{}: empty dataset: no .csv files and no X.npy/y.npy",
                                         path.string()));
    }
    for (const auto& f : *files) {
      if (internal::FirstLine(f).starts_with(kUrRtdePrefix)) return DatasetFormat::kUrRtdeCsv;
    }
    return DatasetFormat::kTrialCsvDir;
  }
  if (ext == ".npy") return DatasetFormat::kNpy;
  if (ext == ".csv") return DatasetFormat::kWideCsv;
  return InvalidArgument(fmt::format("{}: cannot tell the dataset format (expected a folder, a .csv "
                                     "or a .npy file; or give the format)", path.string()));
}

Status CheckConsistent(const Loaded& loaded, const std::string& source, double tolerance) {
  const auto& trials = loaded.dataset.trials;
  if (trials.empty()) return InvalidArgument(source + ": empty dataset (no trials)");
  const Trace& first = trials.front().trace;
  std::map<std::string, size_t> ids;
  for (size_t i = 0; i < trials.size(); ++i) {
    const Trace& t = trials[i].trace;
    if (std::abs(t.sample_rate_hz - first.sample_rate_hz) > tolerance * first.sample_rate_hz) {
      return InvalidArgument(fmt::format(
          "{}: sample rate {:.6g} Hz differs from {:.6g} Hz of {} (all trials of a dataset must "
          "share one rate)", loaded.origins[i], t.sample_rate_hz, first.sample_rate_hz,
          loaded.origins[0]));
    }
    if (t.num_samples() != first.num_samples()) {
      return InvalidArgument(fmt::format(
          "{}: {} samples, but {} has {} (all trials of a dataset must have the same length)",
          loaded.origins[i], t.num_samples(), loaded.origins[0], first.num_samples()));
    }
    auto [it, inserted] = ids.emplace(t.id, i);
    if (!inserted) {
      return InvalidArgument(fmt::format("{}: duplicate trial id '{}' (also {})", loaded.origins[i],
                                         t.id, loaded.origins[it->second]));
    }
  }
  return {};
}

std::string UpperChannelName(std::string_view channel) {
  for (size_t i = 0; i < kTrialColumns.size(); ++i) {
    if (channel == kTrialColumns[i].channel) return std::string(kTrialColumns[i].header);
  }
  std::string out(channel);
  for (char& c : out) {
    if (c >= 'a' && c <= 'z') c = static_cast<char>(c - 'a' + 'A');
  }
  return out;
}

Status CheckFileId(std::string_view id) {
  if (id.empty() || id == "." || id == ".." || id.find_first_of("/\\\n\r,") != std::string_view::npos) {
    return InvalidArgument(fmt::format("trial id '{}' cannot be used as a file name", id));
  }
  return {};
}

}  // namespace

std::string_view DatasetFormatName(DatasetFormat format) {
  switch (format) {
    case DatasetFormat::kAuto: return "auto";
    case DatasetFormat::kTrialCsvDir: return "trial-csv";
    case DatasetFormat::kUrRtdeCsv: return "ur-rtde";
    case DatasetFormat::kWideCsv: return "wide-csv";
    case DatasetFormat::kNpy: return "npy";
  }
  return "auto";
}

Result<DatasetFormat> ParseDatasetFormat(std::string_view name) {
  const std::string lower = Lower(name);
  for (DatasetFormat f : {DatasetFormat::kAuto, DatasetFormat::kTrialCsvDir, DatasetFormat::kUrRtdeCsv,
                          DatasetFormat::kWideCsv, DatasetFormat::kNpy}) {
    if (lower == DatasetFormatName(f)) return f;
  }
  return InvalidArgument(fmt::format(
      "unknown dataset format '{}' (expected auto, trial-csv, ur-rtde, wide-csv or npy)", name));
}

Result<Trace> ReadTrialCsv(const std::filesystem::path& file, double rate_tolerance) {
  auto trace = ReadTimestampedCsv(file, "Timestamp", kTrialColumns, rate_tolerance);
  if (trace) trace->id = SplitLabelSuffix(trace->id).first;
  return trace;
}

Result<Trace> ReadUrRtdeCsv(const std::filesystem::path& file, double rate_tolerance) {
  return ReadTimestampedCsv(file, "timestamp", kUrRtdeColumns, rate_tolerance);
}

Result<Dataset> LoadDataset(const std::filesystem::path& path, const LoadOptions& options) {
  if (!(options.row_sample_rate_hz > 0) || !std::isfinite(options.row_sample_rate_hz)) {
    return InvalidArgument(fmt::format("row sample rate must be > 0 Hz, got {}", options.row_sample_rate_hz));
  }
  if (!(options.rate_tolerance > 0 && options.rate_tolerance < 1)) {
    return InvalidArgument(fmt::format("rate tolerance must be in (0, 1), got {}", options.rate_tolerance));
  }
  if (options.row_channel.empty()) return InvalidArgument("row channel name must not be empty");
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return NotFound(path.string() + ": no such file or folder");
  DatasetFormat format = options.format;
  if (format == DatasetFormat::kAuto) {
    auto detected = DetectFormat(path, options);
    if (!detected) return std::unexpected(detected.error());
    format = *detected;
  }
  const bool is_dir = std::filesystem::is_directory(path, ec);
  Result<Loaded> loaded = Internal("unreachable");
  switch (format) {
    case DatasetFormat::kTrialCsvDir:
    case DatasetFormat::kUrRtdeCsv:
      if (!is_dir) {
        return InvalidArgument(fmt::format("{}: format {} expects a folder", path.string(),
                                           DatasetFormatName(format)));
      }
      loaded = format == DatasetFormat::kTrialCsvDir ? LoadTrialCsvDir(path, options)
                                                     : LoadUrRtdeDir(path, options);
      break;
    case DatasetFormat::kWideCsv:
      if (is_dir) return InvalidArgument(fmt::format("{}: format wide-csv expects a file", path.string()));
      loaded = LoadWideCsv(path, options);
      break;
    case DatasetFormat::kNpy:
      loaded = LoadNpyPair(is_dir ? path / "X.npy" : path, options);
      break;
    case DatasetFormat::kAuto:
      return Internal("format detection returned auto");
  }
  if (!loaded) return std::unexpected(loaded.error());
  if (auto s = CheckConsistent(*loaded, path.string(), options.rate_tolerance); !s) {
    return std::unexpected(s.error());
  }
  loaded->dataset.format = format;
  loaded->dataset.source = path.string();
  return std::move(loaded->dataset);
}

Result<std::filesystem::path> WriteTrialCsv(const std::filesystem::path& dir, const Trial& trial) {
  const Trace& trace = trial.trace;
  if (auto s = CheckFileId(trace.id); !s) return std::unexpected(s.error());
  if (!trial.label && SplitLabelSuffix(trace.id).second) {
    return InvalidArgument(fmt::format("trial id '{}' of an unlabelled trial ends in _True/_False "
                                       "and would read back as labelled", trace.id));
  }
  if (!(trace.sample_rate_hz > 0) || !std::isfinite(trace.sample_rate_hz)) {
    return InvalidArgument(fmt::format("trace '{}': sample rate must be > 0 Hz, got {}", trace.id,
                                       trace.sample_rate_hz));
  }
  std::vector<size_t> order;
  for (const Column& col : kTrialColumns) {
    auto it = std::find(trace.channel_names.begin(), trace.channel_names.end(), col.channel);
    if (it == trace.channel_names.end()) {
      return InvalidArgument(fmt::format("trace '{}' has no channel '{}' (a per-trial CSV needs "
                                         "fx, fy, fz, mx, my and mz)", trace.id, col.channel));
    }
    order.push_back(static_cast<size_t>(it - trace.channel_names.begin()));
  }
  for (size_t c = 0; c < trace.channel_names.size(); ++c) {
    if (std::find(order.begin(), order.end(), c) == order.end()) order.push_back(c);
  }
  fmt::memory_buffer out;
  fmt::format_to(std::back_inserter(out), "Timestamp");
  for (size_t c : order) fmt::format_to(std::back_inserter(out), ",{}", UpperChannelName(trace.channel_names[c]));
  out.push_back('\n');
  for (size_t i = 0; i < trace.num_samples(); ++i) {
    fmt::format_to(std::back_inserter(out), "{:.17g}",
                   trace.start_time_s + static_cast<double>(i) / trace.sample_rate_hz);
    for (size_t c : order) fmt::format_to(std::back_inserter(out), ",{:.17g}", trace.channels[c][i]);
    out.push_back('\n');
  }
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return IOError(fmt::format("{}: cannot create folder: {}", dir.string(), ec.message()));
  const std::string suffix = !trial.label ? ".csv"
                             : *trial.label == Label::kPositive ? "_True.csv"
                                                                : "_False.csv";
  const std::filesystem::path file = dir / (trace.id + suffix);
  if (auto s = internal::WriteFileAtomically(file, std::string_view(out.data(), out.size())); !s) {
    return std::unexpected(s.error());
  }
  return file;
}

Status WriteNpy(const std::filesystem::path& dir, const std::vector<Trial>& trials,
                std::string_view channel) {
  if (trials.empty()) return InvalidArgument("WriteNpy: no trials");
  std::vector<double> x;
  std::vector<int64_t> y;
  const size_t cols = [&]() -> size_t {
    auto c = trials.front().trace.Channel(channel);
    return c ? c->size() : 0;
  }();
  for (const Trial& trial : trials) {
    auto samples = trial.trace.Channel(channel);
    if (!samples) return std::unexpected(samples.error());
    if (samples->size() != cols) {
      return InvalidArgument(fmt::format("trace '{}' has {} samples, trace '{}' {}: X.npy needs "
                                         "equal lengths", trial.trace.id, samples->size(),
                                         trials.front().trace.id, cols));
    }
    if (!trial.label) return InvalidArgument(fmt::format("trace '{}' has no label for y.npy", trial.trace.id));
    x.insert(x.end(), samples->begin(), samples->end());
    y.push_back(*trial.label == Label::kPositive ? 1 : 0);
  }
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return IOError(fmt::format("{}: cannot create folder: {}", dir.string(), ec.message()));
  if (auto s = WriteNpyArray(dir / "X.npy", {trials.size(), cols}, x); !s) return s;
  return WriteNpyArray(dir / "y.npy", {trials.size()}, y);
}

}  // namespace forceverify::io
