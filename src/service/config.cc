// ServiceOptions validation and cell.toml parsing.
#include <fstream>
#include <sstream>

#include <fmt/format.h>
#include <toml++/toml.h>

#include "forceverify/service.h"
#include "service/request.h"

namespace forceverify {
namespace {

bool IsLoopback(std::string_view address) {
  return address == "127.0.0.1" || address == "::1" || address == "localhost" ||
         address.starts_with("127.");
}

std::string Where(std::string_view source, const toml::node& node, std::string_view key) {
  const auto& src = node.source();
  return fmt::format("{}:{}: {}", source, src.begin.line, key);
}

template <typename T>
Status Get(const toml::table& table, std::string_view key, std::string_view source,
           std::string_view path, T* out) {
  const toml::node* node = table.get(key);
  if (!node) return {};
  std::string where = Where(source, *node, fmt::format("{}{}", path, key));
  if constexpr (std::is_same_v<T, bool>) {
    auto v = node->value<bool>();
    if (!node->is_boolean() || !v) return InvalidArgument(where + ": expected true or false");
    *out = *v;
  } else if constexpr (std::is_same_v<T, std::string>) {
    if (!node->is_string()) return InvalidArgument(where + ": expected a string");
    *out = *node->value<std::string>();
  } else if constexpr (std::is_floating_point_v<T>) {
    if (!node->is_number()) return InvalidArgument(where + ": expected a number");
    *out = *node->value<double>();
  } else {
    if (!node->is_integer()) return InvalidArgument(where + ": expected an integer");
    int64_t v = *node->value<int64_t>();
    if (v < static_cast<int64_t>(std::numeric_limits<T>::min()) ||
        v > static_cast<int64_t>(std::numeric_limits<T>::max())) {
      return InvalidArgument(fmt::format("{}: {} is out of range", where, v));
    }
    *out = static_cast<T>(v);
  }
  return {};
}

Status CheckKeys(const toml::table& table, std::initializer_list<std::string_view> allowed,
                 std::string_view source, std::string_view path) {
  for (const auto& [key, node] : table) {
    bool ok = false;
    for (auto a : allowed) ok = ok || key.str() == a;
    if (!ok) {
      std::string list;
      for (auto a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
      return InvalidArgument(fmt::format("{}: unknown key (expected one of {})",
                                         Where(source, node, fmt::format("{}{}", path, key.str())), list));
    }
  }
  return {};
}

#define FV_TRY(expr)                                 \
  do {                                               \
    if (auto _s = (expr); !_s) return std::unexpected(_s.error()); \
  } while (0)

Result<TaskConfig> ParseTask(const toml::table& table, std::string_view name, std::string_view source) {
  std::string path = fmt::format("tasks.{}.", name);
  FV_TRY(CheckKeys(table,
                   {"sample_rate_hz", "num_samples", "max_abs_sample", "features", "k", "metric", "rule",
                    "bootstrap_min_total", "bootstrap_min_per_class", "refit", "refit_every", "window",
                    "cycle_time_s", "verification_time_s"},
                   source, path));
  TaskConfig task;
  task.name = std::string(name);
  if (!service::ValidTaskName(name)) {
    return InvalidArgument(fmt::format("{}: [tasks.{}]: task names are 1..64 of [A-Za-z0-9_.-]", source, name));
  }
  VerifierOptions& v = task.verifier;
  FV_TRY(Get(table, "sample_rate_hz", source, path, &task.sample_rate_hz));
  FV_TRY(Get(table, "num_samples", source, path, &task.num_samples));
  FV_TRY(Get(table, "max_abs_sample", source, path, &task.max_abs_sample));
  std::string text;
  if (table.get("features")) {
    FV_TRY(Get(table, "features", source, path, &text));
    auto params = FeatureParams::Parse(text);
    if (!params) {
      return InvalidArgument(fmt::format("{}: {}", Where(source, *table.get("features"), path + "features"),
                                         params.error().message));
    }
    v.features = *params;
  }
  FV_TRY(Get(table, "k", source, path, &v.k));
  if (table.get("metric")) {
    FV_TRY(Get(table, "metric", source, path, &text));
    auto metric = Metric::Parse(text);
    if (!metric) {
      return InvalidArgument(fmt::format("{}: {}", Where(source, *table.get("metric"), path + "metric"),
                                         metric.error().message));
    }
    v.metric = *metric;
  }
  FV_TRY(Get(table, "rule", source, path, &v.rule));
  FV_TRY(Get(table, "bootstrap_min_total", source, path, &v.bootstrap_min_total));
  FV_TRY(Get(table, "bootstrap_min_per_class", source, path, &v.bootstrap_min_per_class));
  if (table.get("refit")) {
    FV_TRY(Get(table, "refit", source, path, &text));
    if (text == "every_n") {
      v.refit = RefitPolicy::kEveryN;
    } else if (text == "immediate") {
      v.refit = RefitPolicy::kImmediate;
    } else {
      return InvalidArgument(fmt::format("{}: '{}' is not every_n or immediate",
                                         Where(source, *table.get("refit"), path + "refit"), text));
    }
  }
  FV_TRY(Get(table, "refit_every", source, path, &v.refit_every));
  FV_TRY(Get(table, "window", source, path, &v.window));
  FV_TRY(Get(table, "cycle_time_s", source, path, &v.cycle_time_s));
  FV_TRY(Get(table, "verification_time_s", source, path, &v.verification_time_s));
  return task;
}

}  // namespace

Status ServiceOptions::Validate() const {
  if (bind.empty()) return InvalidArgument("service.bind: empty");
  if (!allow_remote && !IsLoopback(bind)) {
    return InvalidArgument(fmt::format(
        "service.bind: '{}' is not a loopback address; binding it needs --allow-remote (allow_remote = true)",
        bind));
  }
  if (port < 0 || port > 65535) return InvalidArgument(fmt::format("service.port: {} not in 0..65535", port));
  if (token.size() < 8) {
    return InvalidArgument(
        "service.token: missing or shorter than 8 characters (pass --token, FV_TOKEN or [service] token)");
  }
  if (max_body_bytes < 1024) {
    return InvalidArgument(fmt::format("service.max_body_bytes: {} < 1024", max_body_bytes));
  }
  if (threads < 1 || threads > 1024) return InvalidArgument(fmt::format("service.threads: {} not in 1..1024", threads));
  if (recent_trials < 1) return InvalidArgument(fmt::format("service.recent_trials: {} < 1", recent_trials));
  if (max_list_limit < 1) return InvalidArgument(fmt::format("service.max_list_limit: {} < 1", max_list_limit));
  if (tasks.empty()) return InvalidArgument("tasks: none configured");
  for (size_t i = 0; i < tasks.size(); ++i) {
    const TaskConfig& t = tasks[i];
    if (!service::ValidTaskName(t.name)) {
      return InvalidArgument(fmt::format("tasks: name '{}' is not 1..64 of [A-Za-z0-9_.-]", t.name));
    }
    for (size_t j = 0; j < i; ++j) {
      if (tasks[j].name == t.name) return InvalidArgument(fmt::format("tasks: '{}' given twice", t.name));
    }
    if (!(t.sample_rate_hz > 0) || !std::isfinite(t.sample_rate_hz)) {
      return InvalidArgument(fmt::format("tasks.{}.sample_rate_hz: {} is not > 0", t.name, t.sample_rate_hz));
    }
    if (t.num_samples < 0 || t.num_samples > 1000000) {
      return InvalidArgument(fmt::format("tasks.{}.num_samples: {} not in 0..1000000", t.name, t.num_samples));
    }
    if (!(t.max_abs_sample > 0)) {
      return InvalidArgument(fmt::format("tasks.{}.max_abs_sample: {} is not > 0", t.name, t.max_abs_sample));
    }
    if (auto s = t.verifier.Validate(); !s) {
      return InvalidArgument(fmt::format("tasks.{}: {}", t.name, s.error().message));
    }
  }
  return {};
}

Result<ServiceOptions> ParseServiceConfig(std::string_view toml_text, std::string_view source_name,
                                          ServiceOptions base) {
  toml::table root;
  try {
    root = toml::parse(toml_text, source_name);
  } catch (const toml::parse_error& err) {
    return InvalidArgument(fmt::format("{}:{}:{}: {}", source_name, err.source().begin.line,
                                       err.source().begin.column, err.description()));
  }
  FV_TRY(CheckKeys(root, {"service", "tasks"}, source_name, ""));
  if (const toml::node* node = root.get("service")) {
    const toml::table* s = node->as_table();
    if (!s) return InvalidArgument(Where(source_name, *node, "service") + ": expected a table");
    FV_TRY(CheckKeys(*s, {"bind", "port", "allow_remote", "token", "max_body_bytes", "threads", "recent_trials",
                          "max_list_limit"},
                     source_name, "service."));
    FV_TRY(Get(*s, "bind", source_name, "service.", &base.bind));
    FV_TRY(Get(*s, "port", source_name, "service.", &base.port));
    FV_TRY(Get(*s, "allow_remote", source_name, "service.", &base.allow_remote));
    FV_TRY(Get(*s, "token", source_name, "service.", &base.token));
    FV_TRY(Get(*s, "max_body_bytes", source_name, "service.", &base.max_body_bytes));
    FV_TRY(Get(*s, "threads", source_name, "service.", &base.threads));
    FV_TRY(Get(*s, "recent_trials", source_name, "service.", &base.recent_trials));
    FV_TRY(Get(*s, "max_list_limit", source_name, "service.", &base.max_list_limit));
  }
  if (const toml::node* node = root.get("tasks")) {
    const toml::table* t = node->as_table();
    if (!t) return InvalidArgument(Where(source_name, *node, "tasks") + ": expected a table of tasks");
    std::vector<TaskConfig> tasks;
    for (const auto& [name, task_node] : *t) {
      const toml::table* tt = task_node.as_table();
      if (!tt) {
        return InvalidArgument(Where(source_name, task_node, fmt::format("tasks.{}", name.str())) +
                               ": expected a table");
      }
      auto task = ParseTask(*tt, name.str(), source_name);
      if (!task) return std::unexpected(task.error());
      tasks.push_back(std::move(*task));
    }
    if (!tasks.empty()) base.tasks = std::move(tasks);
  }
  return base;
}

Result<ServiceOptions> LoadServiceConfig(const std::filesystem::path& file, ServiceOptions base) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return NotFound(fmt::format("{}: cannot open the config file", file.string()));
  std::stringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) return IOError(fmt::format("{}: read failed", file.string()));
  return ParseServiceConfig(buffer.str(), file.string(), std::move(base));
}

bool ConstantTimeEquals(std::string_view a, std::string_view b) {
  // Compare over max(len) bytes so the time depends only on the lengths; the length
  // difference is folded into the result.
  size_t n = std::max(a.size(), b.size());
  volatile unsigned char diff = static_cast<unsigned char>(a.size() != b.size());
  for (size_t i = 0; i < n; ++i) {
    unsigned char x = i < a.size() ? static_cast<unsigned char>(a[i]) : 0;
    unsigned char y = i < b.size() ? static_cast<unsigned char>(b[i]) : 0;
    diff = diff | (x ^ y);
  }
  return diff == 0;
}

}  // namespace forceverify
