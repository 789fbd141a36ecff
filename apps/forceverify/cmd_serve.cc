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
  };
  auto args = std::make_shared<Args>();
  cmd->add_option("--store", args->store, "SQLite trial store (created if missing), e.g. cell.db")->required();
  cmd->add_option("--config", args->config, "cell.toml: [service] and [tasks.<name>] settings");
  cmd->add_option("--port", args->port, "TCP port (default 8470; 0 = any free port)");
  cmd->add_option("--bind", args->bind, "address to listen on (default 127.0.0.1)");
  cmd->add_flag("--allow-remote", args->allow_remote, "allow binding a non-loopback address");
  cmd->add_option("--token", args->token, "bearer token for label endpoints (or FV_TOKEN, or the config)");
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
