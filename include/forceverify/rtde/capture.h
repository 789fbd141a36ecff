// Capture: records insertion trials from a UR robot over RTDE (RtdeClient + Recorder).
// CaptureTrial records one trial; CaptureLoop records trial after trial on a background thread
// and hands each Trace to a callback (the verifier, `serve --capture-robot HOST`).
#pragma once

#include <atomic>
#include <chrono>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "forceverify/rtde/client.h"
#include "forceverify/rtde/recorder.h"
#include "forceverify/status.h"
#include "forceverify/trace.h"

namespace forceverify::rtde {

struct CaptureOptions {
  Endpoint robot;                  // HOST[:PORT], port 30004 by default
  ClientOptions client;            // timeouts, text message callback
  RecorderOptions recorder;        // frequency, duration, trigger, pre-trigger, tare
  bool record_pose = true;         // add actual_TCP_pose (tcp_x..tcp_rz channels)
  bool record_raw_wrench = false;  // add ft_raw_wrench (raw_fx..raw_mz; PolyScope >= 5.9)
  bool record_modes = false;       // add robot_mode and runtime_state (checked: see below)
  // With record_modes, a trial sample whose robot_mode != 7 (RUNNING) fails the capture.
  bool require_running = true;
  // How long to wait for the trigger once streaming, > 0.
  std::chrono::milliseconds trigger_timeout{60000};
  // When false, a trial with missing samples is an error (Corruption listing the gaps). When
  // true the Trace holds only the samples received, so its implicit timeline
  // (start_time_s + i / rate) is wrong after the first gap: use report.gaps to place them.
  bool allow_gaps = false;
  // Reconnect attempts after a lost connection (CaptureLoop; CaptureTrial retries only the
  // initial connect), and the pause between attempts. CaptureLoop counts consecutive failures;
  // the count restarts after a completed trial or 30000 packages (1 min at 500 Hz) on one
  // connection.
  int max_reconnects = 3;
  std::chrono::milliseconds reconnect_delay{500};
};

// The output variables the capture asks for, in recipe order.
std::vector<std::string> CaptureVariables(const CaptureOptions& options);

struct Capture {
  Trace trace;
  RecordReport report;
  ControllerVersion controller;
  std::vector<TextMessage> messages;  // text messages received during the capture
};

// Connects, sets up the recipe, starts, records one trial, pauses and disconnects. Errors:
// Unavailable (robot unreachable, no trigger / no data in time), IOError (connection closed
// mid-trial, naming how many samples were recorded), InvalidArgument (frequency above the
// controller's limit, unknown variable, bad options), Corruption (malformed stream, or gaps
// when !allow_gaps). Blocks the calling thread.
Result<Capture> CaptureTrial(const CaptureOptions& options);

// Records trials continuously. Start() spawns one thread that connects (with reconnects),
// streams, and for every completed trial calls on_trial (on that thread) with the Capture, or
// with the error that ended the stream once reconnects are exhausted (then the loop stops).
// With the kCall trigger a trial starts only after RequestTrial(). Thread-safe: RequestTrial,
// Stop and running may be called from any thread.
class CaptureLoop {
 public:
  using Callback = std::function<void(Result<Capture>)>;
  CaptureLoop(CaptureOptions options, Callback on_trial);
  ~CaptureLoop();  // Stop()s
  CaptureLoop(const CaptureLoop&) = delete;
  CaptureLoop& operator=(const CaptureLoop&) = delete;

  Status Start();       // InvalidArgument for bad options; Conflict if already running
  void RequestTrial();  // kCall: the next sample starts a trial
  void Stop();          // returns once the thread has ended
  bool running() const { return running_.load(); }
  uint64_t trials() const { return trials_.load(); }

 private:
  void Run();
  CaptureOptions options_;
  Callback on_trial_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> running_{false};
  std::atomic<uint64_t> requests_{0};
  std::atomic<uint64_t> trials_{0};
};

}  // namespace forceverify::rtde
