#include "service/request.h"

#include <charconv>
#include <cmath>
#include <limits>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

namespace forceverify::service {
namespace {

using nlohmann::json;

// Parses without exceptions and with a nesting limit. Error names the body's fault.
Result<json> ParseJson(std::string_view body) {
  if (body.empty()) return InvalidArgument("body: empty; expected a JSON object");
  bool too_deep = false;
  json::parser_callback_t depth_guard = [&too_deep](int depth, json::parse_event_t, json&) {
    if (depth > kMaxJsonDepth) too_deep = true;
    return !too_deep;
  };
  json parsed = json::parse(body.begin(), body.end(), depth_guard, /*allow_exceptions=*/false);
  if (too_deep) return InvalidArgument(fmt::format("body: JSON nested deeper than {}", kMaxJsonDepth));
  if (parsed.is_discarded()) {
    // Re-parse with exceptions only to get the position of the fault for the message.
    try {
      (void)json::parse(body.begin(), body.end());
    } catch (const json::exception& e) {
      return InvalidArgument(fmt::format("body: malformed JSON: {}", e.what()));
    }
    return InvalidArgument("body: malformed JSON");
  }
  if (!parsed.is_object()) {
    return InvalidArgument(fmt::format("body: expected a JSON object, got {}", parsed.type_name()));
  }
  return parsed;
}

std::string Shown(const json& value) {
  std::string s = value.dump(-1, ' ', /*ensure_ascii=*/true, json::error_handler_t::replace);
  if (s.size() > 40) s = s.substr(0, 37) + "...";
  return s;
}

bool ValidChannelName(std::string_view name) {
  if (name.empty() || name.size() > 32) return false;
  for (char c : name) {
    if (!((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_')) return false;
  }
  return true;
}

bool Printable(std::string_view text) {
  for (unsigned char c : text) {
    if (c < 0x20 || c == 0x7f) return false;
  }
  return true;
}

Result<std::vector<double>> ParseSamples(const json& array, std::string_view field, double max_abs) {
  if (!array.is_array()) {
    return InvalidArgument(fmt::format("{}: expected an array of numbers, got {} {}", field,
                                       array.type_name(), Shown(array)));
  }
  std::vector<double> out;
  out.reserve(array.size());
  for (size_t i = 0; i < array.size(); ++i) {
    const json& v = array[i];
    if (!v.is_number()) {
      return InvalidArgument(fmt::format("{}[{}]: expected a number, got {} {}", field, i,
                                         v.type_name(), Shown(v)));
    }
    double x = v.get<double>();
    if (!std::isfinite(x) || std::fabs(x) > max_abs) {
      return InvalidArgument(fmt::format("{}[{}]: {} is outside the sane range |x| <= {:g}", field,
                                         i, Shown(v), max_abs));
    }
    out.push_back(x);
  }
  return out;
}

Result<double> FiniteNumber(const json& v, std::string_view field) {
  if (!v.is_number()) {
    return InvalidArgument(fmt::format("{}: expected a number, got {} {}", field, v.type_name(), Shown(v)));
  }
  double x = v.get<double>();
  if (!std::isfinite(x)) return InvalidArgument(fmt::format("{}: not finite: {}", field, Shown(v)));
  return x;
}

}  // namespace

Result<Trace> ParseSubmitBody(std::string_view body, const TaskConfig& task, int64_t expected_samples) {
  auto parsed = ParseJson(body);
  if (!parsed) return std::unexpected(parsed.error());
  const json& j = *parsed;
  for (const auto& [key, value] : j.items()) {
    if (key != "samples" && key != "sample_rate_hz" && key != "start_time_s" && key != "trace_id") {
      return InvalidArgument(fmt::format(
          "body: unknown field '{}' (expected samples, sample_rate_hz, start_time_s, trace_id)",
          Shown(json(key))));
    }
  }
  Trace trace;
  // Rate.
  auto rate_it = j.find("sample_rate_hz");
  if (rate_it == j.end()) return InvalidArgument("sample_rate_hz: missing (Hz, e.g. 500)");
  auto rate = FiniteNumber(*rate_it, "sample_rate_hz");
  if (!rate) return std::unexpected(rate.error());
  if (!(std::fabs(*rate - task.sample_rate_hz) <= 1e-9 * task.sample_rate_hz)) {
    return InvalidArgument(fmt::format("sample_rate_hz: {:g} Hz, but task '{}' takes {:g} Hz", *rate,
                                       task.name, task.sample_rate_hz));
  }
  trace.sample_rate_hz = task.sample_rate_hz;
  // Start time.
  if (auto it = j.find("start_time_s"); it != j.end()) {
    auto t = FiniteNumber(*it, "start_time_s");
    if (!t) return std::unexpected(t.error());
    trace.start_time_s = *t;
  }
  // Trace id.
  if (auto it = j.find("trace_id"); it != j.end()) {
    if (!it->is_string()) {
      return InvalidArgument(fmt::format("trace_id: expected a string, got {} {}", it->type_name(), Shown(*it)));
    }
    const auto& s = it->get_ref<const std::string&>();
    if (s.size() > 128 || !Printable(s)) {
      return InvalidArgument(fmt::format("trace_id: {} is not 1..128 printable characters", Shown(*it)));
    }
    trace.id = s;
  }
  // Samples.
  auto samples_it = j.find("samples");
  if (samples_it == j.end()) {
    return InvalidArgument("samples: missing ({\"fz\": [...], ...} or an array of fz samples)");
  }
  const std::string axis_name(AxisName(task.verifier.features.axis));
  if (samples_it->is_array()) {
    auto values = ParseSamples(*samples_it, "samples", task.max_abs_sample);
    if (!values) return std::unexpected(values.error());
    trace.channel_names.push_back(axis_name);
    trace.channels.push_back(std::move(*values));
  } else if (samples_it->is_object()) {
    if (samples_it->size() > kMaxChannels) {
      return InvalidArgument(fmt::format("samples: {} channels, at most {}", samples_it->size(), kMaxChannels));
    }
    for (const auto& [name, values_json] : samples_it->items()) {
      if (!ValidChannelName(name)) {
        return InvalidArgument(fmt::format("samples: channel name {} is not lower-case [a-z0-9_]{{1,32}}",
                                           Shown(json(name))));
      }
      auto values = ParseSamples(values_json, "samples." + name, task.max_abs_sample);
      if (!values) return std::unexpected(values.error());
      if (!trace.channels.empty() && values->size() != trace.channels.front().size()) {
        return InvalidArgument(fmt::format("samples.{}: {} samples, but samples.{} has {}", name,
                                           values->size(), trace.channel_names.front(),
                                           trace.channels.front().size()));
      }
      trace.channel_names.push_back(name);
      trace.channels.push_back(std::move(*values));
    }
    bool has_axis = false;
    for (const auto& n : trace.channel_names) has_axis = has_axis || n == axis_name;
    if (!has_axis) {
      return InvalidArgument(fmt::format("samples.{}: missing; task '{}' decides on axis {}", axis_name,
                                         task.name, axis_name));
    }
  } else {
    return InvalidArgument(fmt::format("samples: expected an object of channels or an array, got {} {}",
                                       samples_it->type_name(), Shown(*samples_it)));
  }
  const int64_t n = static_cast<int64_t>(trace.num_samples());
  if (n == 0) return InvalidArgument("samples: no samples");
  if (expected_samples > 0 && n != expected_samples) {
    return InvalidArgument(fmt::format("samples: {} samples, but task '{}' takes {} ({:g} s at {:g} Hz)", n,
                                       task.name, expected_samples,
                                       static_cast<double>(expected_samples) / task.sample_rate_hz,
                                       task.sample_rate_hz));
  }
  return trace;
}

Result<LabelRequest> ParseLabelBody(std::string_view body) {
  auto parsed = ParseJson(body);
  if (!parsed) return std::unexpected(parsed.error());
  const json& j = *parsed;
  for (const auto& [key, value] : j.items()) {
    if (key != "label" && key != "source" && key != "note") {
      return InvalidArgument(fmt::format("body: unknown field '{}' (expected label, source, note)",
                                         Shown(json(key))));
    }
  }
  LabelRequest request;
  auto label_it = j.find("label");
  if (label_it == j.end()) return InvalidArgument("label: missing (\"positive\" or \"negative\")");
  if (label_it->is_boolean()) {
    request.label = label_it->get<bool>() ? Label::kPositive : Label::kNegative;
  } else if (label_it->is_number_integer() || label_it->is_number_unsigned()) {
    auto v = label_it->get<int64_t>();
    if (v != 0 && v != 1) return InvalidArgument(fmt::format("label: {} is not 0 or 1", Shown(*label_it)));
    request.label = v == 1 ? Label::kPositive : Label::kNegative;
  } else if (label_it->is_string()) {
    auto label = ParseLabel(label_it->get_ref<const std::string&>());
    if (!label) {
      return InvalidArgument(fmt::format("label: {} is not positive/negative", Shown(*label_it)));
    }
    request.label = *label;
  } else {
    return InvalidArgument(fmt::format("label: expected \"positive\"/\"negative\", got {} {}",
                                       label_it->type_name(), Shown(*label_it)));
  }
  if (auto it = j.find("source"); it != j.end()) {
    if (!it->is_string()) {
      return InvalidArgument(fmt::format("source: expected a string, got {} {}", it->type_name(), Shown(*it)));
    }
    auto source = ParseLabelSource(it->get_ref<const std::string&>());
    if (!source) {
      return InvalidArgument(fmt::format(
          "source: {} is not one of height_check, operator, import, simulator", Shown(*it)));
    }
    request.source = *source;
  }
  if (auto it = j.find("note"); it != j.end()) {
    if (!it->is_string()) {
      return InvalidArgument(fmt::format("note: expected a string, got {} {}", it->type_name(), Shown(*it)));
    }
    const auto& s = it->get_ref<const std::string&>();
    if (s.size() > 256) return InvalidArgument(fmt::format("note: {} bytes, at most 256", s.size()));
    request.note = s;
  }
  return request;
}

Result<int64_t> ParsePositiveId(std::string_view text, std::string_view what) {
  int64_t v = 0;
  auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (text.empty() || ec != std::errc() || end != text.data() + text.size() || v < 1) {
    std::string shown(text.substr(0, 40));
    return InvalidArgument(fmt::format("{}: '{}' is not a positive integer id", what, shown));
  }
  return v;
}

Result<int64_t> ParseQueryInt(std::string_view text, std::string_view what, int64_t max) {
  int64_t v = 0;
  auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (text.empty() || ec != std::errc() || end != text.data() + text.size() || v < 0 || v > max) {
    std::string shown(text.substr(0, 40));
    return InvalidArgument(fmt::format("{}: '{}' is not an integer in [0, {}]", what, shown, max));
  }
  return v;
}

bool ValidTaskName(std::string_view name) {
  if (name.empty() || name.size() > 64) return false;
  for (char c : name) {
    if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
          c == '-' || c == '.')) {
      return false;
    }
  }
  return true;
}

int HttpStatusFor(ErrorCode code) {
  switch (code) {
    case ErrorCode::kInvalidArgument: return 400;
    case ErrorCode::kNotFound: return 404;
    case ErrorCode::kConflict: return 409;
    case ErrorCode::kUnavailable: return 503;
    default: return 500;
  }
}

std::string ErrorBody(std::string_view code, std::string_view message) {
  json j = {{"error", {{"code", code}, {"message", message}}}};
  return j.dump(-1, ' ', true, json::error_handler_t::replace);
}

std::string ErrorBody(const Error& error) { return ErrorBody(ErrorCodeName(error.code), error.message); }

Status ValidateTrace(const Trace& trace, const TaskConfig& task, int64_t expected_samples) {
  if (!(std::fabs(trace.sample_rate_hz - task.sample_rate_hz) <= 1e-9 * task.sample_rate_hz)) {
    return InvalidArgument(fmt::format("trace '{}': {:g} Hz, but task '{}' takes {:g} Hz", trace.id,
                                       trace.sample_rate_hz, task.name, task.sample_rate_hz));
  }
  const int64_t n = static_cast<int64_t>(trace.num_samples());
  if (n == 0) return InvalidArgument(fmt::format("trace '{}': no samples", trace.id));
  if (expected_samples > 0 && n != expected_samples) {
    return InvalidArgument(fmt::format("trace '{}': {} samples, but task '{}' takes {}", trace.id, n,
                                       task.name, expected_samples));
  }
  if (!trace.Channel(task.verifier.features.axis)) {
    return InvalidArgument(fmt::format("trace '{}': no channel '{}' (the task's feature axis)", trace.id,
                                       AxisName(task.verifier.features.axis)));
  }
  for (size_t c = 0; c < trace.channels.size(); ++c) {
    const std::vector<double>& values = trace.channels[c];
    if (values.size() != static_cast<size_t>(n)) {
      return InvalidArgument(fmt::format("trace '{}': channel '{}' has {} samples, the others {}", trace.id,
                                         trace.channel_names[c], values.size(), n));
    }
    for (size_t i = 0; i < values.size(); ++i) {
      if (!std::isfinite(values[i]) || std::fabs(values[i]) > task.max_abs_sample) {
        return InvalidArgument(fmt::format("trace '{}': {}[{}] = {:g}: not finite or above {:g}", trace.id,
                                           trace.channel_names[c], i, values[i], task.max_abs_sample));
      }
    }
  }
  return {};
}

}  // namespace forceverify::service
