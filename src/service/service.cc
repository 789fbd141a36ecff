// The HTTP front of the cell service: routing, authentication, limits, error bodies, the
// dashboard's static files and the Prometheus text.
#include "forceverify/service.h"

#include <httplib.h>

#include <array>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "service/cell_task.h"
#include "service/request.h"

namespace forceverify {
namespace {

using nlohmann::json;
using service::CellTask;
using service::ErrorBody;

constexpr const char* kJson = "application/json";

// Upper bounds (seconds) of the decision-latency histogram buckets.
constexpr std::array<double, 12> kLatencyBuckets = {0.0005, 0.001, 0.002, 0.003, 0.005, 0.0075,
                                                    0.01,   0.025, 0.05,  0.1,   0.25,  1.0};

struct StaticFile {
  std::string content;
  std::string mime;
};

json DecisionJson(const StoredDecision& d) {
  return {{"verdict", VerdictName(d.verdict)}, {"positive_votes", d.positive_votes}, {"k", d.k},
          {"base_size", d.base_size}, {"reason", d.reason}};
}
json LabelJson(const std::optional<StoredLabel>& l) {
  if (!l) return nullptr;
  return {{"label", LabelName(l->label)}, {"source", LabelSourceName(l->source)},
          {"time_unix_ms", l->time_unix_ms}, {"note", l->note}};
}

}  // namespace

struct Service::Impl {
  ServiceOptions options;
  std::unique_ptr<rtde::CaptureLoop> capture;  // capture mode (StartCapture), else null
  std::optional<TrialStore> store;
  std::vector<std::unique_ptr<CellTask>> tasks;
  std::map<std::string, StaticFile> files;  // URL path -> content, loaded at startup
  httplib::Server server;
  std::thread thread;
  std::mutex thread_mu;  // guards joining `thread`
  std::mutex done_mu;
  std::condition_variable done_cv;
  bool done = false;  // listen returned
  std::atomic<int> port{0};
  std::mutex log_mu;

  // Counters for /metrics.
  std::array<std::atomic<int64_t>, kLatencyBuckets.size() + 1> latency_buckets{};
  std::atomic<int64_t> latency_count{0};
  std::atomic<int64_t> latency_sum_ns{0};
  std::atomic<int64_t> labels_refused{0};
  std::array<std::atomic<int64_t>, 6> responses_by_class{};  // 1xx..5xx

  void Log(std::string_view line) {
    if (options.log) {
      options.log(line);
      return;
    }
    std::lock_guard lock(log_mu);
    std::fprintf(stderr, "forceverify serve: %.*s\n", static_cast<int>(line.size()), line.data());
  }

  CellTask* FindTask(std::string_view name) {
    for (auto& t : tasks) {
      if (t->config().name == name) return t.get();
    }
    return nullptr;
  }
  std::string TaskName(int64_t task_id) {
    for (auto& t : tasks) {
      if (t->task_id() == task_id) return t->config().name;
    }
    auto info = store->GetTask(task_id);
    return info ? info->name : "";
  }

  static void Reply(httplib::Response& res, int status, const json& body) {
    res.status = status;
    res.set_content(body.dump(-1, ' ', true, json::error_handler_t::replace), kJson);
  }
  static void Fail(httplib::Response& res, const Error& error) {
    res.status = service::HttpStatusFor(error.code);
    res.set_content(ErrorBody(error), kJson);
  }
  static void Fail(httplib::Response& res, int status, std::string_view code, std::string_view message) {
    res.status = status;
    res.set_content(ErrorBody(code, message), kJson);
  }

  // True when the request carries the token; otherwise answers 401/403 and logs.
  bool Authorized(const httplib::Request& req, httplib::Response& res, std::string_view what) {
    const std::string header = req.get_header_value("Authorization");
    constexpr std::string_view kBearer = "Bearer ";
    if (header.empty() || !std::string_view(header).starts_with(kBearer)) {
      ++labels_refused;
      Log(fmt::format("refused {} from {}: no bearer token", what, req.remote_addr));
      res.set_header("WWW-Authenticate", "Bearer");
      Fail(res, 401, "Unauthenticated", "this endpoint needs the token: Authorization: Bearer <token>");
      return false;
    }
    if (!ConstantTimeEquals(std::string_view(header).substr(kBearer.size()), options.token)) {
      ++labels_refused;
      Log(fmt::format("refused {} from {}: wrong token", what, req.remote_addr));
      Fail(res, 403, "Forbidden", "wrong token");
      return false;
    }
    return true;
  }

  void RecordLatency(std::chrono::steady_clock::duration d) {
    const double s = std::chrono::duration<double>(d).count();
    size_t b = 0;
    while (b < kLatencyBuckets.size() && s > kLatencyBuckets[b]) ++b;
    ++latency_buckets[b];
    ++latency_count;
    latency_sum_ns += std::chrono::duration_cast<std::chrono::nanoseconds>(d).count();
  }

  void LoadWebFiles() {
    if (options.web_dir.empty()) return;
    const std::vector<std::tuple<std::string, std::filesystem::path, std::string>> wanted = {
        {"/", "index.html", "text/html; charset=utf-8"},
        {"/dashboard.js", "dashboard.js", "text/javascript; charset=utf-8"},
        {"/dashboard.css", "dashboard.css", "text/css; charset=utf-8"},
        {"/vendor/uPlot.iife.min.js", "node_modules/uplot/dist/uPlot.iife.min.js", "text/javascript; charset=utf-8"},
        {"/vendor/uPlot.min.css", "node_modules/uplot/dist/uPlot.min.css", "text/css; charset=utf-8"},
    };
    for (const auto& [url, rel, mime] : wanted) {
      std::ifstream in(options.web_dir / rel, std::ios::binary);
      if (!in) {
        Log(fmt::format("dashboard: {} missing (run scripts/install-web.sh); {} answers 404",
                        (options.web_dir / rel).string(), url));
        continue;
      }
      std::stringstream buffer;
      buffer << in.rdbuf();
      files[url] = StaticFile{buffer.str(), mime};
    }
  }

  void Routes();
};

void Service::Impl::Routes() {
  server.new_task_queue = [n = options.threads] { return new httplib::ThreadPool(static_cast<size_t>(n)); };
  server.set_payload_max_length(options.max_body_bytes);
  server.set_keep_alive_max_count(1000000);
  server.set_tcp_nodelay(true);
  server.set_read_timeout(10, 0);
  server.set_write_timeout(10, 0);

  server.set_error_handler(httplib::Server::HandlerWithResponse(
      [this](const httplib::Request& req, httplib::Response& res) -> httplib::Server::HandlerResponse {
    // Handled: cpp-httplib then computes Content-Length for the body set here.
    if (res.body.empty()) {
      if (res.status == 413) {
        Fail(res, 413, "PayloadTooLarge",
             fmt::format("request body larger than {} bytes", options.max_body_bytes));
      } else if (res.status == 404) {
        Fail(res, 404, "NotFound", fmt::format("no endpoint {} {}", req.method, req.path.substr(0, 100)));
      } else {
        Fail(res, res.status, "HttpError", fmt::format("HTTP status {}", res.status));
      }
          return httplib::Server::HandlerResponse::Handled;
    }
    return httplib::Server::HandlerResponse::Unhandled;
  }));
  server.set_exception_handler([this](const httplib::Request& req, httplib::Response& res, std::exception_ptr ep) {
    std::string what = "unknown";
    try {
      if (ep) std::rethrow_exception(ep);
    } catch (const std::exception& e) {
      what = e.what();
    } catch (...) {
    }
    Log(fmt::format("internal error in {} {}: {}", req.method, req.path.substr(0, 100), what));
    Fail(res, 500, "Internal", fmt::format("internal error: {}", what));
  });
  server.set_post_routing_handler([this](const httplib::Request&, httplib::Response& res) {
    int cls = res.status / 100;
    if (cls >= 1 && cls <= 5) ++responses_by_class[cls];
    res.set_header("X-Content-Type-Options", "nosniff");
    res.set_header("Cache-Control", "no-store");
  });

  // --- health and metrics ---
  server.Get("/v1/health", [this](const httplib::Request&, httplib::Response& res) {
    json names = json::array();
    for (auto& t : tasks) names.push_back(t->config().name);
    Reply(res, 200, {{"status", "ok"}, {"version", "0.1.0"}, {"tasks", names}});
  });
  server.Get("/v1/tasks", [this](const httplib::Request&, httplib::Response& res) {
    json list = json::array();
    for (auto& t : tasks) {
      json s = t->Stats(0);
      list.push_back({{"task", t->config().name}, {"config", s["config"]}, {"counters", s["counters"]}});
    }
    Reply(res, 200, {{"tasks", list}});
  });
  server.Get("/metrics", [this](const httplib::Request&, httplib::Response& res) {
    std::map<std::string, std::string> families;
    for (auto& t : tasks) t->CollectMetrics(&families);
    std::string out;
    for (const auto& [name, lines] : families) {
      bool counter = name.ends_with("_total");
      out += fmt::format("# TYPE {} {}\n{}", name, counter ? "counter" : "gauge", lines);
    }
    out += "# HELP forceverify_decision_seconds Submit handling time (parse, decide, store).\n";
    out += "# TYPE forceverify_decision_seconds histogram\n";
    int64_t cumulative = 0;
    for (size_t b = 0; b < kLatencyBuckets.size(); ++b) {
      cumulative += latency_buckets[b].load();
      out += fmt::format("forceverify_decision_seconds_bucket{{le=\"{}\"}} {}\n", kLatencyBuckets[b], cumulative);
    }
    cumulative += latency_buckets[kLatencyBuckets.size()].load();
    out += fmt::format("forceverify_decision_seconds_bucket{{le=\"+Inf\"}} {}\n", cumulative);
    out += fmt::format("forceverify_decision_seconds_sum {}\n", static_cast<double>(latency_sum_ns.load()) * 1e-9);
    out += fmt::format("forceverify_decision_seconds_count {}\n", latency_count.load());
    out += "# TYPE forceverify_refused_requests_total counter\n";
    out += fmt::format("forceverify_refused_requests_total {}\n", labels_refused.load());
    out += "# TYPE forceverify_http_responses_total counter\n";
    for (int c = 1; c <= 5; ++c) {
      out += fmt::format("forceverify_http_responses_total{{class=\"{}xx\"}} {}\n", c, responses_by_class[c].load());
    }
    res.status = 200;
    res.set_content(out, "text/plain; version=0.0.4; charset=utf-8");
  });

  // --- trials of a task ---
  server.Post(R"(/v1/tasks/([^/]+)/trials)", [this](const httplib::Request& req, httplib::Response& res) {
    const auto start = std::chrono::steady_clock::now();
    CellTask* task = FindTask(req.matches[1].str());
    if (!task) {
      Fail(res, 404, "NotFound", fmt::format("task '{}': not served", req.matches[1].str().substr(0, 64)));
      return;
    }
    auto trace = service::ParseSubmitBody(req.body, task->config(), task->expected_samples());
    if (!trace) return Fail(res, trace.error());
    auto result = task->Submit(std::move(*trace));
    if (!result) return Fail(res, result.error());
    const Decision& d = result->decision;
    json body = {{"trial_id", result->trial_id}, {"task", task->config().name},
                 {"verdict", VerdictName(d.verdict)}, {"positive_votes", d.positive_votes},
                 {"k", d.k}, {"verify_required", result->verify_required}, {"reason", d.reason}};
    Reply(res, 201, body);
    RecordLatency(std::chrono::steady_clock::now() - start);
  });
  server.Get(R"(/v1/tasks/([^/]+)/trials)", [this](const httplib::Request& req, httplib::Response& res) {
    CellTask* task = FindTask(req.matches[1].str());
    if (!task) {
      Fail(res, 404, "NotFound", fmt::format("task '{}': not served", req.matches[1].str().substr(0, 64)));
      return;
    }
    int64_t offset = 0, limit = 100;
    if (req.has_param("offset")) {
      auto v = service::ParseQueryInt(req.get_param_value("offset"), "offset", INT64_MAX / 2);
      if (!v) return Fail(res, v.error());
      offset = *v;
    }
    if (req.has_param("limit")) {
      auto v = service::ParseQueryInt(req.get_param_value("limit"), "limit", options.max_list_limit);
      if (!v) return Fail(res, v.error());
      limit = *v;
    }
    auto list = store->ListTrials(task->task_id(), offset, limit);
    if (!list) return Fail(res, list.error());
    auto total = store->CountTrials(task->task_id());
    json trials = json::array();
    for (const auto& t : *list) {
      trials.push_back({{"trial_id", t.id}, {"seq", t.seq}, {"trace_id", t.trace_id},
                        {"num_samples", t.num_samples}, {"sample_rate_hz", t.sample_rate_hz},
                        {"decision", t.decision ? DecisionJson(*t.decision) : json(nullptr)},
                        {"label", LabelJson(t.label)}, {"created_unix_ms", t.created_unix_ms}});
    }
    Reply(res, 200, {{"task", task->config().name}, {"offset", offset}, {"limit", limit},
                     {"total", total ? json(*total) : json(nullptr)}, {"trials", trials}});
  });
  server.Get(R"(/v1/tasks/([^/]+)/stats)", [this](const httplib::Request& req, httplib::Response& res) {
    CellTask* task = FindTask(req.matches[1].str());
    if (!task) {
      Fail(res, 404, "NotFound", fmt::format("task '{}': not served", req.matches[1].str().substr(0, 64)));
      return;
    }
    int latest = 12;
    if (req.has_param("latest")) {
      auto v = service::ParseQueryInt(req.get_param_value("latest"), "latest", 100);
      if (!v) return Fail(res, v.error());
      latest = static_cast<int>(*v);
    }
    Reply(res, 200, task->Stats(latest));
  });

  // --- one trial ---
  server.Get(R"(/v1/trials/([^/]+))", [this](const httplib::Request& req, httplib::Response& res) {
    auto id = service::ParsePositiveId(req.matches[1].str(), "trial id");
    if (!id) return Fail(res, id.error());
    auto t = store->GetTrial(*id);
    if (!t) return Fail(res, t.error());
    json body = {{"trial_id", t->id}, {"task", TaskName(t->task_id)}, {"seq", t->seq},
                 {"trace_id", t->trace.id}, {"sample_rate_hz", t->trace.sample_rate_hz},
                 {"start_time_s", t->trace.start_time_s}, {"num_samples", t->trace.num_samples()},
                 {"channels", t->trace.channel_names}, {"feature_params", t->feature_params},
                 {"decision", t->decision ? DecisionJson(*t->decision) : json(nullptr)},
                 {"label", LabelJson(t->label)}, {"created_unix_ms", t->created_unix_ms}};
    if (req.get_param_value("samples") == "true" || req.get_param_value("samples") == "1") {
      json samples = json::object();
      for (size_t i = 0; i < t->trace.channels.size(); ++i) samples[t->trace.channel_names[i]] = t->trace.channels[i];
      body["samples"] = std::move(samples);
    }
    Reply(res, 200, body);
  });
  server.Post(R"(/v1/trials/([^/]+)/label)", [this](const httplib::Request& req, httplib::Response& res) {
    const std::string raw_id = req.matches[1].str().substr(0, 40);
    if (!Authorized(req, res, fmt::format("label of trial '{}'", raw_id))) return;
    auto id = service::ParsePositiveId(req.matches[1].str(), "trial id");
    if (!id) return Fail(res, id.error());
    auto request = service::ParseLabelBody(req.body);
    if (!request) return Fail(res, request.error());
    CellTask* owner = nullptr;
    for (auto& t : tasks) {
      if (t->Owns(*id)) owner = t.get();
    }
    if (!owner) {
      auto t = store->GetTrial(*id);
      if (!t) return Fail(res, t.error());
      return Fail(res, 404, "NotFound",
                  fmt::format("trial {}: its task '{}' is not served by this process", *id, TaskName(t->task_id)));
    }
    auto result = owner->SetLabel(*id, *request);
    if (!result) return Fail(res, result.error());
    Reply(res, result->duplicate ? 200 : 201,
          {{"trial_id", *id}, {"label", LabelName(request->label)}, {"source", LabelSourceName(request->source)},
           {"verdict", VerdictName(result->verdict)}, {"joined_base", result->joined_base},
           {"duplicate", result->duplicate}});
  });

  // --- dashboard ---
  for (const auto& [url, file] : files) {
    server.Get(url, [&file](const httplib::Request&, httplib::Response& res) {
      res.status = 200;
      res.set_content(file.content, file.mime);
    });
  }
}

Service::Service(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

Service::~Service() { Stop(); }

Result<std::unique_ptr<Service>> Service::Create(ServiceOptions options, const std::filesystem::path& store_path) {
  if (auto s = options.Validate(); !s) return std::unexpected(s.error());
  auto impl = std::make_unique<Impl>();
  impl->options = std::move(options);
  // Submitted (unlabelled) trials skip the per-commit fsync; labels stay fsync'd (store.h).
  StoreOpenOptions store_options;
  store_options.fast_trial_inserts = true;
  auto store = TrialStore::Open(store_path, store_options);
  if (!store) return std::unexpected(store.error());
  impl->store.emplace(std::move(*store));
  for (const TaskConfig& config : impl->options.tasks) {
    auto task = CellTask::Open(config, &*impl->store, impl->options.recent_trials,
                               [raw = impl.get()](std::string_view line) { raw->Log(line); });
    if (!task) return std::unexpected(task.error());
    impl->tasks.push_back(std::move(*task));
  }
  impl->LoadWebFiles();
  impl->Routes();
  return std::unique_ptr<Service>(new Service(std::move(impl)));
}

Status Service::Start() {
  Impl& s = *impl_;
  if (s.thread.joinable()) return Conflict("service: already started");
  int port = s.options.port;
  if (port == 0) {
    port = s.server.bind_to_any_port(s.options.bind);
    if (port <= 0) return Unavailable(fmt::format("service: cannot bind {}:<any>", s.options.bind));
  } else if (!s.server.bind_to_port(s.options.bind, port)) {
    return Unavailable(fmt::format("service: cannot bind {}:{} (in use, or not an address of this host)",
                                   s.options.bind, port));
  }
  s.port = port;
  s.thread = std::thread([&s] {
    s.server.listen_after_bind();
    std::lock_guard lock(s.done_mu);
    s.done = true;
    s.done_cv.notify_all();
  });
  return {};
}

void Service::Wait() {
  Impl& s = *impl_;
  {
    std::lock_guard lock(s.thread_mu);
    if (!s.thread.joinable()) return;
  }
  std::unique_lock lock(s.done_mu);
  s.done_cv.wait(lock, [&s] { return s.done; });
}

Result<Service::Submitted> Service::Submit(std::string_view task_name, Trace trace) {
  CellTask* task = impl_->FindTask(task_name);
  if (!task) return NotFound(fmt::format("task '{}': not served", task_name));
  if (auto s = service::ValidateTrace(trace, task->config(), task->expected_samples()); !s) {
    return std::unexpected(s.error());
  }
  auto result = task->Submit(std::move(trace));
  if (!result) return std::unexpected(result.error());
  return Submitted{result->trial_id, std::move(result->decision), result->verify_required};
}

Status Service::StartCapture(rtde::CaptureOptions options, std::string task,
                             std::function<void(const Result<Submitted>&)> on_trial) {
  if (!impl_->FindTask(task)) return NotFound(fmt::format("capture: task '{}': not served", task));
  if (impl_->capture && impl_->capture->running()) return Conflict("capture: already running");
  Impl* impl = impl_.get();
  auto loop = std::make_unique<rtde::CaptureLoop>(
      std::move(options), [this, impl, task, on_trial](Result<rtde::Capture> capture) {
        Result<Submitted> submitted =
            capture ? Submit(task, std::move(capture->trace))
                    : Result<Submitted>(std::unexpected(capture.error()));
        if (submitted) {
          impl->Log(fmt::format("capture: trial {} of task '{}': {} ({}/{} positive votes){}",
                                submitted->trial_id, task, VerdictName(submitted->decision.verdict),
                                submitted->decision.positive_votes, submitted->decision.k,
                                submitted->verify_required ? ", verify" : ""));
        } else {
          impl->Log(fmt::format("capture: task '{}': {}", task, submitted.error().ToString()));
        }
        if (on_trial) on_trial(submitted);
      });
  if (auto s = loop->Start(); !s) return s;
  impl_->capture = std::move(loop);
  return {};
}

void Service::Stop() {
  if (!impl_) return;
  if (impl_->capture) impl_->capture->Stop();
  impl_->server.stop();
  std::lock_guard lock(impl_->thread_mu);
  if (impl_->thread.joinable()) impl_->thread.join();
}

int Service::port() const { return impl_->port.load(); }

}  // namespace forceverify
