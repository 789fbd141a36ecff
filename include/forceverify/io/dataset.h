// Reading and writing datasets of insertion trials in the formats robot cells and numpy
// users exchange. Every reader either returns every trial or an error naming the file,
// line and field at fault; nothing is skipped, padded or cut.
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

std::string_view DatasetFormatName(DatasetFormat format);  // "trial-csv", "ur-rtde", "wide-csv", "npy"
Result<DatasetFormat> ParseDatasetFormat(std::string_view name);

struct LoadOptions {
  DatasetFormat format = DatasetFormat::kAuto;
  // Wide CSV and NPY rows carry no time stamps: they are one channel sampled at this rate.
  double row_sample_rate_hz = 500.0;   // > 0
  std::string row_channel = "fz";      // channel name given to wide CSV / NPY rows
  // ur_rtde: CSV mapping trial file to label ("file,label"); empty = <folder>/labels.csv.
  std::filesystem::path labels_file;
};

struct Dataset {
  std::vector<Trial> trials;  // in a stable order (file name order for folders, row order)
  DatasetFormat format = DatasetFormat::kAuto;
  std::string source;         // the path it was read from
};

// Auto-detection: a folder holding X.npy and y.npy -> kNpy; a path ending in .npy -> kNpy
// (its sibling y.npy); a folder whose CSVs start with "timestamp,actual_TCP_force_0" ->
// kUrRtdeCsv; a folder of *_True.csv / *_False.csv -> kTrialCsvDir; a .csv file -> kWideCsv.
// All traces of one dataset must share sample rate and length (InvalidArgument naming the
// first trial that differs).
Result<Dataset> LoadDataset(const std::filesystem::path& path, const LoadOptions& options = {});

// One per-trial CSV as the cell writes it (Timestamp,FX_Base,FY_Base,FZ_Base,MuX_Base,...);
// the label is not read from the name here.
Result<Trace> ReadTrialCsv(const std::filesystem::path& file);

// Writes one trial in the per-trial CSV format, `<dir>/<id>_True.csv` or `_False.csv`
// (unlabelled: `<id>.csv`), full double precision. Written to a temporary file and renamed,
// so a crash never leaves half a file. Returns the path written.
Result<std::filesystem::path> WriteTrialCsv(const std::filesystem::path& dir, const Trial& trial);

// Writes X.npy (float64, C order) and y.npy (int64) of one channel of every trial.
Status WriteNpy(const std::filesystem::path& dir, const std::vector<Trial>& trials,
                std::string_view channel);

}  // namespace forceverify::io
