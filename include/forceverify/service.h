// The cell service: the HTTP API a robot program calls after each insertion, and the live
// dashboard. One process serves several tasks (an insertion task = one Verifier with its own
// options), all persisted in one TrialStore (SQLite). See docs/SERVICE.md for the API.
//
//   robot program --POST /v1/tasks/{task}/trials--> Decide -> store -> {verdict, verify_required}
//   (height check, only when verify_required)
//   robot program --POST /v1/trials/{id}/label (Bearer token)--> store (fsync) -> Record -> refit
//
// Safety rules the service keeps:
//   * it binds 127.0.0.1 unless allow_remote is set;
//   * label-writing and configuration endpoints need the token (compared in constant time);
//     a refused label is logged;
//   * bodies above max_body_bytes are refused (413); no endpoint takes a file path;
//   * bad input is a 4xx with {"error": {"code", "message"}} and nothing is stored;
//   * any internal failure while deciding answers "uncertain" (verify), never "positive".
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "forceverify/rtde/capture.h"
#include "forceverify/status.h"
#include "forceverify/store.h"
#include "forceverify/verifier.h"

namespace forceverify {

// One insertion task served by the process.
struct TaskConfig {
  // URL-safe name, 1..64 of [A-Za-z0-9_.-]; the task's name in the store.
  std::string name = "default";
  // The cell's verifier; its rule stays the paper's "lvalue:100" (docs/GATES.md says why the
  // better-scoring distance gate is not the default yet: its calibration is O(n^2) per refit).
  VerifierOptions verifier;
  // Every submitted trace must have this sample rate (relative tolerance 1e-9), Hz, > 0.
  double sample_rate_hz = 500.0;
  // Samples per trace; 0 = adopt the length of the task's first stored trial (or of the
  // first submission), after which every trace must have that length. 1..1e6.
  int64_t num_samples = 0;
  // Sanity bound on |sample| (N, N*m); larger values are refused as a sensor fault. > 0.
  double max_abs_sample = 1e6;
};

struct ServiceOptions {
  std::string bind = "127.0.0.1";  // address to listen on
  int port = 8470;                 // 0 = an ephemeral port (tests), see Service::port()
  bool allow_remote = false;       // required to bind anything but a loopback address
  // Bearer token for label and configuration endpoints. Required (non-empty, >= 8 chars).
  std::string token;
  size_t max_body_bytes = 8u << 20;  // request bodies above this answer 413; >= 1 KiB
  int threads = 32;                  // HTTP worker threads (one per keep-alive client), 1..1024
  int recent_trials = 200;           // trials kept for the dashboard's chart series, >= 1
  int max_list_limit = 1000;         // largest `limit` of GET .../trials, >= 1
  // Dashboard files: index.html, dashboard.js, dashboard.css and the chart library in
  // node_modules/uplot/dist (installed by scripts/install-web.sh). Resolved by the caller at
  // startup (never from a request); empty = no dashboard (GET / answers 404).
  std::filesystem::path web_dir;
  std::vector<TaskConfig> tasks = {TaskConfig{}};
  // Where refused labels and internal errors are logged (one line each); default stderr.
  std::function<void(std::string_view)> log;

  Status Validate() const;
};

// Reads a cell.toml into `base` (values not given keep base's):
//   [service] bind, port, allow_remote, token, max_body_bytes, threads, recent_trials
//   [tasks.<name>] sample_rate_hz, num_samples, max_abs_sample, features ("axis=fz
//     savgol=15:2 reduce=10"), k, metric, rule, bootstrap_min_total, bootstrap_min_per_class,
//     refit ("every_n"|"immediate"), refit_every, window, cycle_time_s, verification_time_s
// When the file names tasks they replace base.tasks. InvalidArgument naming the file, the
// key and the value at fault (unknown keys are errors too, so a typo is not ignored).
Result<ServiceOptions> LoadServiceConfig(const std::filesystem::path& file,
                                         ServiceOptions base = {});
Result<ServiceOptions> ParseServiceConfig(std::string_view toml_text, std::string_view source_name,
                                          ServiceOptions base = {});

// The running service. Create() rebuilds every task's verifier from the store; Start()
// binds and serves on background threads until Stop() or destruction.
// Thread safety: Start/Stop/port from one controlling thread; requests are served
// concurrently (decisions under a shared lock per task, label records exclusive).
class Service {
 public:
  // Opens (or creates) the store at `store_path` and rebuilds each task from it.
  static Result<std::unique_ptr<Service>> Create(ServiceOptions options,
                                                 const std::filesystem::path& store_path);
  ~Service();

  // Binds options.bind:options.port and starts serving; Unavailable when the port is taken,
  // InvalidArgument for a non-loopback bind without allow_remote.
  Status Start();
  // Blocks until Stop() is called (from another thread or a signal handler thread).
  void Wait();
  void Stop();
  int port() const;  // the bound port (after Start)

  // Decides one trial of `task` in process, exactly as POST /v1/tasks/{task}/trials does
  // (validated against the task's rate, length and sample bound; stored; counted; on the
  // dashboard). For in-process sources such as RTDE capture. Thread-safe.
  struct Submitted {
    int64_t trial_id = 0;
    Decision decision;
    bool verify_required = true;  // verdict uncertain: run the height check, then post the label
  };
  Result<Submitted> Submit(std::string_view task, Trace trace);

  // Capture mode: records trial after trial from a UR robot over RTDE (rtde::CaptureLoop:
  // trigger -> record -> decide) and submits each to `task`. `on_trial` (may be empty) is
  // called on the capture thread with each result, or with the error that ended the stream
  // after the reconnects (then capture stops; the HTTP API keeps serving). The robot
  // program reads the verdict with GET /v1/tasks/{task}/trials?limit=1 (docs/SERVICE.md).
  // NotFound for an unknown task, Conflict when capture already runs. Stopped by Stop().
  Status StartCapture(rtde::CaptureOptions options, std::string task,
                      std::function<void(const Result<Submitted>&)> on_trial = {});

 private:
  struct Impl;
  explicit Service(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// Constant-time comparison of two secrets (time depends on the lengths only).
bool ConstantTimeEquals(std::string_view a, std::string_view b);

}  // namespace forceverify
