// Reading and writing datasets of insertion trials in the formats robot cells and numpy
// users exchange. Every reader either returns every trial or an error naming the file,
// line and field at fault; nothing is skipped, padded or cut.
//
// Error messages have the form "<file>:<line>: field <name>: <what>: '<value>'" (line is
// 1-based, the header is line 1); errors about a whole file omit the line. All functions
// are thread-compatible: they share no state, so concurrent calls on different paths are
// safe. Formats are described in docs/FORMATS.md ("Datasets").
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "forceverify/status.h"
#include "forceverify/trace.h"

namespace forceverify::io {

enum class DatasetFormat {
  kAuto,         // detect from the path (see LoadDataset)
  kTrialCsvDir,  // folder of per-trial CSVs, Timestamp,FX_Base,...; label from *_True.csv / *_False.csv
  kUrRtdeCsv,    // folder of ur_rtde recordings (timestamp,actual_TCP_force_0..5,...) + labels file
  kWideCsv,      // one CSV, a row per trial: [id,]label,f0,...,fN (x0.. also accepted)
  kNpy,          // X.npy (float64/float32, trials x samples) + y.npy (integer labels)
};

std::string_view DatasetFormatName(DatasetFormat format);  // "auto", "trial-csv", "ur-rtde", "wide-csv", "npy"
// Inverse of DatasetFormatName; InvalidArgument naming the text and the valid names.
Result<DatasetFormat> ParseDatasetFormat(std::string_view name);

struct LoadOptions {
  DatasetFormat format = DatasetFormat::kAuto;
  // Wide CSV and NPY rows carry no time stamps: they are one channel sampled at this rate.
  double row_sample_rate_hz = 500.0;   // > 0
  std::string row_channel = "fz";      // channel name given to wide CSV / NPY rows
  // ur_rtde: CSV mapping trial file to label ("file,label"); empty = <folder>/labels.csv.
  std::filesystem::path labels_file;
  // Time-stamped formats: every step between consecutive timestamps must lie within
  // this fraction of the file's median step, and every file's rate (1 / median step)
  // within this fraction of the first file's rate. In (0, 1); 0.01 = 1 %.
  double rate_tolerance = 0.01;
  // When false (default) a trial without a readable label is an error (a per-trial CSV
  // whose name does not end in _True.csv / _False.csv, an empty wide-CSV label). When
  // true such trials load with no label (a per-trial CSV "<id>.csv" gets id <id>).
  bool allow_unlabelled = false;
};

struct Dataset {
  std::vector<Trial> trials;  // in a stable order (file name order for folders, row order)
  DatasetFormat format = DatasetFormat::kAuto;  // the format actually read (never kAuto)
  std::string source;         // the path it was read from
};

// Auto-detection: a folder holding X.npy and y.npy -> kNpy; a path ending in .npy -> kNpy
// (its sibling y.npy); a folder whose CSVs start with "timestamp,actual_TCP_force_0" ->
// kUrRtdeCsv; a folder of *_True.csv / *_False.csv -> kTrialCsvDir; a .csv file -> kWideCsv.
// All traces of one dataset must share sample rate and length (InvalidArgument naming the
// first trial that differs); ids are unique; an empty dataset is InvalidArgument.
// Sample rate of a time-stamped file = 1 / median timestamp step (fera: 500 Hz).
Result<Dataset> LoadDataset(const std::filesystem::path& path, const LoadOptions& options = {});

// One per-trial CSV as the cell writes it (Timestamp,FX_Base,FY_Base,FZ_Base,MuX_Base,
// MuY_Base,MuZ_Base, then any further columns in any order). Channels: fx, fy, fz, mx, my,
// mz, then the other columns lower-cased (TCP_Z -> tcp_z), in file order. start_time_s is
// the first timestamp; id is the file stem (without a _True / _False suffix); the label is
// not read from the name here. Timestamps must increase with steps within
// `rate_tolerance` of the median step.
Result<Trace> ReadTrialCsv(const std::filesystem::path& file, double rate_tolerance = 0.01);

// One ur_rtde recording (timestamp,actual_TCP_force_0..5, further columns). Channels
// fx..mz from actual_TCP_force_0..5, other columns lower-cased; id is the file stem.
Result<Trace> ReadUrRtdeCsv(const std::filesystem::path& file, double rate_tolerance = 0.01);

// Writes one trial in the per-trial CSV format, `<dir>/<id>_True.csv` or `_False.csv`
// (unlabelled: `<id>.csv`), full double precision (%.17g), LF line endings. The trace
// must hold the six channels fx..mz (InvalidArgument otherwise); further channels are
// written after them with upper-cased names. Timestamp i = start_time_s + i / rate.
// Written to a temporary file and renamed, so a crash never leaves half a file. Returns
// the path written.
Result<std::filesystem::path> WriteTrialCsv(const std::filesystem::path& dir, const Trial& trial);

// Writes X.npy (float64, C order, trials x samples) and y.npy (int64, 1 = positive) of one
// channel of every trial, each atomically (temporary file + rename). InvalidArgument when
// trials is empty, a trial lacks the channel or a label, or lengths differ.
Status WriteNpy(const std::filesystem::path& dir, const std::vector<Trial>& trials,
                std::string_view channel);

}  // namespace forceverify::io
