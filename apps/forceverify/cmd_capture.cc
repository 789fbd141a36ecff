// forceverify capture: records one insertion from a UR robot over RTDE into a per-trial CSV.
// forceverify fake-robot: an RTDE controller on a TCP port that streams a recorded trace.
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <string>
#include <thread>

#include <fmt/format.h>

#include "commands.h"
#include "forceverify/io/dataset.h"
#include "forceverify/rtde/capture.h"
#include "forceverify/rtde/fake_robot.h"

namespace forceverify::cli {
namespace {

namespace fs = std::filesystem;
using std::chrono::milliseconds;

struct CaptureArgs {
  std::string robot;
  double seconds = 2.0;
  double frequency = 500.0;
  std::string trigger = "call";
  double pre_trigger = 0.1;
  bool tare = false;
  double tare_window = 0.1;
  std::string out;
  bool no_pose = false;
  bool raw_wrench = false;
  bool modes = false;
  double timeout = 60.0;
  int reconnects = 3;
};

Status RunCapture(const CaptureArgs& args) {
  rtde::CaptureOptions o;
  auto endpoint = rtde::ParseEndpoint(args.robot);
  if (!endpoint) return std::unexpected(endpoint.error());
  o.robot = *endpoint;
  auto trigger = rtde::ParseTrigger(args.trigger);
  if (!trigger) return std::unexpected(trigger.error());
  if (!(args.timeout > 0)) return InvalidArgument(fmt::format("--timeout {} s must be > 0", args.timeout));
  const fs::path out(args.out);
  if (out.extension() != ".csv" || out.stem().empty()) {
    return InvalidArgument(fmt::format("--out '{}': expected a file name ending in .csv", args.out));
  }
  // <dir>/<id>.csv, or <id>_True.csv / <id>_False.csv when the user already knows the label.
  std::string id = out.stem().string();
  std::optional<Label> label;
  for (auto [suffix, l] : {std::pair{"_True", Label::kPositive}, std::pair{"_False", Label::kNegative}}) {
    if (id.size() > std::strlen(suffix) && id.ends_with(suffix)) {
      id.resize(id.size() - std::strlen(suffix));
      label = l;
    }
  }
  o.recorder.frequency_hz = args.frequency;
  o.recorder.duration_s = args.seconds;
  o.recorder.trigger = *trigger;
  o.recorder.pre_trigger_s = args.pre_trigger;
  o.recorder.tare = args.tare;
  o.recorder.tare_window_s = args.tare_window;
  o.recorder.trace_id = id;
  o.record_pose = !args.no_pose;
  o.record_raw_wrench = args.raw_wrench;
  o.record_modes = args.modes;
  // A per-trial CSV has a uniform timeline, so a trial with dropped packages is never written:
  // the error lists the gaps (count and positions) and the user records again.
  o.allow_gaps = false;
  o.max_reconnects = args.reconnects;
  o.trigger_timeout = milliseconds(static_cast<int64_t>(args.timeout * 1000));
  o.client.on_text = [](const rtde::TextMessage& m) {
    if (m.level <= 2) {
      std::fprintf(stderr, "forceverify: robot says (%s, level %d): %s\n", m.source.c_str(),
                   m.level, m.message.c_str());
    }
  };
  auto capture = rtde::CaptureTrial(o);
  if (!capture) return std::unexpected(capture.error());
  const fs::path dir = out.parent_path().empty() ? fs::path(".") : out.parent_path();
  auto written = io::WriteTrialCsv(dir, Trial{capture->trace, label});
  if (!written) return std::unexpected(written.error());
  std::printf("captured %zu samples (%g s at %g Hz, trigger %s at %.3f s, %zu pre-trigger%s) from "
              "%s, controller %s: %s -> %s\n",
              capture->trace.num_samples(), capture->trace.duration_s(),
              capture->trace.sample_rate_hz, trigger->ToString().c_str(),
              capture->report.trigger_timestamp_s, capture->report.pre_trigger_samples,
              capture->report.tare_offset ? ", tared" : "", o.robot.ToString().c_str(),
              capture->controller.ToString().c_str(), capture->report.Summary().c_str(),
              written->string().c_str());
  return {};
}

struct FakeArgs {
  std::string trace;
  size_t trial = 0;
  std::string host = "127.0.0.1";
  int port = rtde::kDefaultPort;
  double frequency = 0.0;
  uint64_t drop_every = 0;
  bool split = false;
  uint64_t text_every = 0;
  uint64_t close_after = 0;
  bool cb3 = false;
  bool accelerated = false;
  bool no_loop = false;
  uint64_t clients = 0;
  double exit_after = 0.0;
  size_t signal_high = 0;
};

std::atomic<bool> g_stop{false};
extern "C" void OnSignal(int) { g_stop = true; }

// A trace from any file or folder the loaders read; per-trial CSV and ur_rtde CSV files directly.
Result<Trace> LoadTrace(const FakeArgs& args) {
  const fs::path path(args.trace);
  std::error_code ec;
  if (!fs::exists(path, ec)) return NotFound(fmt::format("--trace {}: no such file or folder", args.trace));
  if (fs::is_regular_file(path, ec) && path.extension() == ".csv") {
    auto trial_csv = io::ReadTrialCsv(path);
    if (trial_csv) return trial_csv;
    auto rtde_csv = io::ReadUrRtdeCsv(path);
    if (rtde_csv) return rtde_csv;
    if (trial_csv.error().message.find("missing column") == std::string::npos) {
      return std::unexpected(trial_csv.error());
    }
  }
  auto dataset = io::LoadDataset(path);
  if (!dataset) return std::unexpected(dataset.error());
  if (args.trial >= dataset->trials.size()) {
    return InvalidArgument(fmt::format("--trial {}: {} holds {} trials", args.trial, args.trace,
                                       dataset->trials.size()));
  }
  return std::move(dataset->trials[args.trial].trace);
}

Status RunFakeRobot(const FakeArgs& args) {
  auto trace = LoadTrace(args);
  if (!trace) return std::unexpected(trace.error());
  if (args.port < 0 || args.port > 65535) {
    return InvalidArgument(fmt::format("--port {} is not in 0..65535", args.port));
  }
  // Single-channel datasets (wide CSV, NPY): the missing force axes stream as zeros.
  std::vector<std::string> zeroed;
  for (int a = 0; a < 6; ++a) {
    const std::string name(AxisName(static_cast<Axis>(a)));
    if (!trace->Channel(name)) {
      (void)trace->SetChannel(name, std::vector<double>(trace->num_samples(), 0.0));
      zeroed.push_back(name);
    }
  }
  if (args.frequency < 0) return InvalidArgument(fmt::format("--frequency {} must be > 0", args.frequency));
  if (args.frequency > 0) trace->sample_rate_hz = args.frequency;
  rtde::FakeRobotOptions o;
  o.host = args.host;
  o.port = static_cast<uint16_t>(args.port);
  o.trace = *trace;
  if (args.cb3) o.version = {3, 15, 7, 0};
  o.realtime = !args.accelerated;
  o.drop_every = args.drop_every;
  o.split = args.split;
  o.text_every = args.text_every;
  o.close_after = args.close_after;
  o.loop = !args.no_loop;
  o.signal_high_samples = args.signal_high;
  auto robot = rtde::FakeRobot::Start(o);
  if (!robot) return std::unexpected(robot.error());
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  std::printf("fake-robot: listening on %s:%u (controller %s, trace '%s', %zu samples at %g Hz%s%s)\n",
              args.host.c_str(), (*robot)->port(), o.version.ToString().c_str(), trace->id.c_str(),
              trace->num_samples(), trace->sample_rate_hz, o.realtime ? "" : ", accelerated",
              zeroed.empty() ? "" : fmt::format(", {} streamed as zeros", fmt::join(zeroed, ",")).c_str());
  std::fflush(stdout);
  const auto started = std::chrono::steady_clock::now();
  while (!g_stop.load() && (args.clients == 0 || (*robot)->clients_served() < args.clients)) {
    if (args.exit_after > 0 &&
        std::chrono::steady_clock::now() - started > std::chrono::duration<double>(args.exit_after)) {
      std::printf("fake-robot: --exit-after %g s reached\n", args.exit_after);
      break;
    }
    std::this_thread::sleep_for(milliseconds(50));
  }
  (*robot)->Stop();
  std::printf("fake-robot: served %llu client(s), sent %llu data packages\n",
              static_cast<unsigned long long>((*robot)->clients_served()),
              static_cast<unsigned long long>((*robot)->packages_sent()));
  if (const std::string e = (*robot)->last_error(); !e.empty()) {
    std::fprintf(stderr, "fake-robot: last session ended with: %s\n", e.c_str());
  }
  return {};
}

}  // namespace

void AddCaptureCommands(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<CaptureArgs>();
  auto* cmd = app.add_subcommand(
      "capture", "Record one insertion (force-torque, pose) from a UR robot over RTDE into a "
                 "per-trial CSV");
  cmd->add_option("--robot", args->robot, "Robot controller HOST[:PORT] (RTDE port 30004)")->required();
  cmd->add_option("--seconds", args->seconds, "Trial duration in s (> 0)")->capture_default_str();
  cmd->add_option("--frequency", args->frequency,
                  "Sample rate in Hz (e-series <= 500, CB3 <= 125)")->capture_default_str();
  cmd->add_option("--trigger", args->trigger,
                  "call | force:THRESH_N (or force:AXIS:THRESH) | bit:N (digital output 0..63, "
                  "bit register 64..127) | register:N (int register 0..47)")->capture_default_str();
  cmd->add_option("--pre-trigger", args->pre_trigger,
                  "force trigger: s of samples before the crossing kept in the trial")->capture_default_str();
  cmd->add_flag("--tare", args->tare, "Subtract the pre-contact mean from fx..mz");
  cmd->add_option("--tare-window", args->tare_window, "Tare window before the trigger, s")->capture_default_str();
  cmd->add_option("--out", args->out, "Output CSV (<id>.csv, or <id>_True.csv / <id>_False.csv)")->required();
  cmd->add_flag("--no-pose", args->no_pose, "Do not record actual_TCP_pose");
  cmd->add_flag("--raw-wrench", args->raw_wrench, "Also record ft_raw_wrench (PolyScope >= 5.9)");
  cmd->add_flag("--modes", args->modes, "Record robot_mode/runtime_state; fail unless RUNNING");
  cmd->add_option("--timeout", args->timeout, "Seconds to wait for the trigger")->capture_default_str();
  cmd->add_option("--reconnects", args->reconnects, "Connect attempts after the first")->capture_default_str();
  cmd->callback([args, exit_code] {
    if (auto s = RunCapture(*args); !s) *exit_code = ReportError(s.error());
  });

  auto fargs = std::make_shared<FakeArgs>();
  auto* fake = app.add_subcommand(
      "fake-robot", "Serve a recorded trace as a UR RTDE controller (tests and demos)");
  fake->add_option("--trace", fargs->trace, "Trace file (per-trial or ur_rtde CSV) or dataset")->required();
  fake->add_option("--trial", fargs->trial, "Trial index when --trace is a dataset")->capture_default_str();
  fake->add_option("--host", fargs->host, "IPv4 listen address")->capture_default_str();
  fake->add_option("--port", fargs->port, "TCP port (0 = ephemeral, printed)")->capture_default_str();
  fake->add_option("--frequency", fargs->frequency,
                   "Controller tick rate of the trace samples in Hz (default: the trace's rate)");
  fake->add_option("--drop-every", fargs->drop_every, "Drop every Nth data package");
  fake->add_flag("--split", fargs->split, "Split and coalesce packets across writes");
  fake->add_option("--text-every", fargs->text_every, "A text message before every Nth package");
  fake->add_option("--close-after", fargs->close_after, "Close the connection after N packages");
  fake->add_flag("--cb3", fargs->cb3, "Behave as a CB3 controller 3.15.7 (max 125 Hz)");
  fake->add_flag("--accelerated", fargs->accelerated, "Send as fast as possible (timestamps stay correct)");
  fake->add_flag("--no-loop", fargs->no_loop, "Close after one pass instead of cycling the trace");
  fake->add_option("--clients", fargs->clients, "Exit after serving N clients (0 = run until SIGINT)");
  fake->add_option("--exit-after", fargs->exit_after, "Exit after this many seconds (0 = never)");
  fake->add_option("--signal-high", fargs->signal_high,
                   "Trigger outputs high for the first N samples of each cycle (0 = half)");
  fake->callback([fargs, exit_code] {
    if (auto s = RunFakeRobot(*fargs); !s) *exit_code = ReportError(s.error());
  });
}

}  // namespace forceverify::cli
