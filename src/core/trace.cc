#include "forceverify/trace.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <string>

namespace forceverify {
namespace {

constexpr std::array<std::string_view, 6> kAxisNames = {"fx", "fy", "fz", "mx", "my", "mz"};

std::string Lower(std::string_view text) {
  std::string out(text);
  std::transform(out.begin(), out.end(), out.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return out;
}

}  // namespace

std::string_view AxisName(Axis axis) { return kAxisNames[static_cast<size_t>(axis)]; }

Result<Axis> ParseAxis(std::string_view name) {
  const std::string lower = Lower(name);
  for (size_t i = 0; i < kAxisNames.size(); ++i) {
    if (lower == kAxisNames[i]) return static_cast<Axis>(i);
  }
  return InvalidArgument("unknown axis '" + std::string(name) + "' (expected fx, fy, fz, mx, my or mz)");
}

std::string_view LabelName(Label label) {
  return label == Label::kPositive ? "positive" : "negative";
}

Result<Label> ParseLabel(std::string_view text) {
  const std::string lower = Lower(text);
  if (lower == "true" || lower == "1" || lower == "positive" || lower == "pos") return Label::kPositive;
  if (lower == "false" || lower == "0" || lower == "negative" || lower == "neg") return Label::kNegative;
  return InvalidArgument("unreadable label '" + std::string(text) +
                         "' (expected true/false, 1/0 or positive/negative)");
}

Result<std::span<const double>> Trace::Channel(std::string_view name) const {
  for (size_t i = 0; i < channel_names.size(); ++i) {
    if (channel_names[i] == name) return std::span<const double>(channels[i]);
  }
  return NotFound("trace '" + id + "' has no channel '" + std::string(name) + "'");
}

Status Trace::SetChannel(std::string name, std::vector<double> samples) {
  if (!channels.empty() && samples.size() != num_samples()) {
    return InvalidArgument("trace '" + id + "': channel '" + name + "' has " +
                           std::to_string(samples.size()) + " samples, the others " +
                           std::to_string(num_samples()));
  }
  for (size_t i = 0; i < channel_names.size(); ++i) {
    if (channel_names[i] == name) {
      channels[i] = std::move(samples);
      return {};
    }
  }
  channel_names.push_back(std::move(name));
  channels.push_back(std::move(samples));
  return {};
}

}  // namespace forceverify
