// Trace: the samples of one insertion, with their sample rate and channel names.
// Label: the verified outcome of an insertion.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "forceverify/status.h"

namespace forceverify {

// Force-torque axes. Persisted by name ("fx", "fy", "fz", "mx", "my", "mz"); never renumber.
enum class Axis { kFx = 0, kFy = 1, kFz = 2, kMx = 3, kMy = 4, kMz = 5 };

std::string_view AxisName(Axis axis);                 // "fz"
Result<Axis> ParseAxis(std::string_view name);        // "fx".."mz", case-insensitive

// Outcome of an insertion. Persisted as 0/1; never renumber.
enum class Label { kNegative = 0, kPositive = 1 };

std::string_view LabelName(Label label);              // "negative" / "positive"
// Accepts true/false, 1/0, positive/negative, pos/neg (case-insensitive).
Result<Label> ParseLabel(std::string_view text);

// One recorded insertion. Channels hold equally long sample vectors; the force-torque
// channels use the AxisName()s, other recorded columns (pose, ...) keep a lower-case name
// such as "tcp_z". Samples are in N, N*m, m or rad as recorded; time in seconds.
struct Trace {
  std::string id;                       // trial id, e.g. the file stem; unique in a dataset
  double sample_rate_hz = 500.0;        // > 0
  double start_time_s = 0.0;            // time of sample 0 (recorder clock or epoch)
  std::vector<std::string> channel_names;
  std::vector<std::vector<double>> channels;  // channels[i].size() == num_samples()

  size_t num_samples() const { return channels.empty() ? 0 : channels.front().size(); }
  double duration_s() const { return static_cast<double>(num_samples()) / sample_rate_hz; }

  // The samples of one channel; NotFound naming the trace id and the channel otherwise.
  Result<std::span<const double>> Channel(std::string_view name) const;
  Result<std::span<const double>> Channel(Axis axis) const { return Channel(AxisName(axis)); }

  // Adds (or replaces) a channel; InvalidArgument if its length differs from the others.
  Status SetChannel(std::string name, std::vector<double> samples);
};

// A trace and, when known, its verified label.
struct Trial {
  Trace trace;
  std::optional<Label> label;
};

}  // namespace forceverify
