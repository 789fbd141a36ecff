// forceverify serve: the cell service (HTTP API + live dashboard), see docs/SERVICE.md.
#include <signal.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <thread>

#include "commands.h"
#include "forceverify/service.h"

namespace forceverify::cli {
namespace {

// The dashboard files: <executable dir>/../web when it holds index.html (build dir inside
// the source tree), else the source tree's web/ (FV_SOURCE_DIR). Never a client-given path.
std::filesystem::path ResolveWebDir() {
  std::error_code ec;
  auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    auto candidate = exe.parent_path().parent_path() / "web";
    if (std::filesystem::exists(candidate / "index.html", ec)) return candidate;
  }
  std::filesystem::path source = std::filesystem::path(FV_SOURCE_DIR) / "web";
  if (std::filesystem::exists(source / "index.html", ec)) return source;
  return {};
}

}  // namespace

void AddServeCommand(CLI::App& app, int* exit_code) {
  auto* cmd = app.add_subcommand("serve", "Serve the cell HTTP API and live dashboard (see docs/SERVICE.md)");
  struct Args {
    std::string store, config, bind, token, web_dir;
    int port = -1;
    bool allow_remote = false;
    // Capture mode (RTDE): trigger -> record -> decide, each trial submitted to capture_task.
    std::string capture_robot, capture_task, capture_trigger = "bit:0";
    double capture_seconds = 2.0, capture_frequency = 500.0, capture_pre_trigger = 0.1;
    bool capture_tare = false;
  };
  auto args = std::make_shared<Args>();
  cmd->add_option("--store", args->store, "SQLite trial store (created if missing), e.g. cell.db")->required();
  cmd->add_option("--config", args->config, "cell.toml: [service] and [tasks.<name>] settings");
  cmd->add_option("--port", args->port, "TCP port (default 8470; 0 = any free port)");
  cmd->add_option("--bind", args->bind, "address to listen on (default 127.0.0.1)");
  cmd->add_flag("--allow-remote", args->allow_remote, "allow binding a non-loopback address");
  cmd->add_option("--token", args->token, "bearer token for label endpoints (or FV_TOKEN, or the config)");
  cmd->add_option("--capture-robot", args->capture_robot,
                  "capture mode: record each insertion from this UR robot over RTDE (HOST[:PORT]) "
                  "and decide it (docs/SERVICE.md)");
  cmd->add_option("--capture-task", args->capture_task, "task the captured trials go to (default: the first)");
  cmd->add_option("--capture-trigger", args->capture_trigger,
                  "what starts a trial: bit:N (digital output / bit register the robot program sets), "
                  "register:N, force:THRESH_N or call")
      ->capture_default_str();
  cmd->add_option("--capture-seconds", args->capture_seconds, "trial length, s")->capture_default_str();
  cmd->add_option("--capture-frequency", args->capture_frequency, "RTDE rate, Hz (e-series <= 500)")
      ->capture_default_str();
  cmd->add_option("--capture-pre-trigger", args->capture_pre_trigger, "force trigger: samples kept before it, s")
      ->capture_default_str();
  cmd->add_flag("--capture-tare", args->capture_tare, "subtract the pre-trigger mean force");
  cmd->callback([args, exit_code] {
    ServiceOptions options;
    if (!args->config.empty()) {
      auto loaded = LoadServiceConfig(args->config, options);
      if (!loaded) {
        *exit_code = ReportError(loaded.error());
        return;
      }
      options = std::move(*loaded);
    }
    if (const char* env = std::getenv("FV_TOKEN"); env && *env && args->token.empty()) options.token = env;
    if (!args->token.empty()) options.token = args->token;
    if (!args->bind.empty()) options.bind = args->bind;
    if (args->port >= 0) options.port = args->port;
    if (args->allow_remote) options.allow_remote = true;
    options.web_dir = ResolveWebDir();

    // Block SIGINT/SIGTERM in every thread; one thread waits for them and stops the server.
    sigset_t signals;
    sigemptyset(&signals);
    sigaddset(&signals, SIGINT);
    sigaddset(&signals, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &signals, nullptr);

    auto service = Service::Create(options, args->store);
    if (!service) {
      *exit_code = ReportError(service.error());
      return;
    }
    if (auto s = (*service)->Start(); !s) {
      *exit_code = ReportError(s.error());
      return;
    }
    if (!args->capture_robot.empty()) {
      rtde::CaptureOptions capture;
      auto endpoint = rtde::ParseEndpoint(args->capture_robot);
      auto trigger = rtde::ParseTrigger(args->capture_trigger);
      if (!endpoint || !trigger) {
        *exit_code = ReportError(!endpoint ? endpoint.error() : trigger.error());
        return;
      }
      capture.robot = *endpoint;
      capture.recorder.trigger = *trigger;
      capture.recorder.duration_s = args->capture_seconds;
      capture.recorder.frequency_hz = args->capture_frequency;
      capture.recorder.pre_trigger_s = args->capture_pre_trigger;
      capture.recorder.tare = args->capture_tare;
      capture.recorder.trace_id = "capture";
      capture.trigger_timeout = std::chrono::hours(24);  // a cell may idle between insertions
      const std::string task = args->capture_task.empty() ? options.tasks.front().name : args->capture_task;
      if (auto s = (*service)->StartCapture(std::move(capture), task); !s) {
        *exit_code = ReportError(s.error());
        return;
      }
      std::printf("forceverify serve: capturing from %s (trigger %s) into task '%s'\n",
                  endpoint->ToString().c_str(), trigger->ToString().c_str(), task.c_str());
    }
    std::printf("forceverify serve: listening on http://%s:%d/ (store %s, %zu task(s))\n", options.bind.c_str(),
                (*service)->port(), args->store.c_str(), options.tasks.size());
    std::fflush(stdout);
    std::thread waiter([&signals, svc = service->get()] {
      int sig = 0;
      sigwait(&signals, &sig);
      std::fprintf(stderr, "forceverify serve: signal %d, stopping\n", sig);
      svc->Stop();
    });
    (*service)->Wait();
    // The server stopped: wake the waiter if it is still waiting (Stop from elsewhere).
    pthread_kill(waiter.native_handle(), SIGTERM);
    waiter.join();
    *exit_code = 0;
  });
}

}  // namespace forceverify::cli
