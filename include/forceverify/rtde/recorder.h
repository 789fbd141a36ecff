// Recorder: cuts one insertion trial out of a stream of RTDE samples. It buffers every data
// package, checks the timestamp steps (1/frequency, 2 ms at 500 Hz) and reports gaps, starts on
// a call or a trigger (output bit or register rising edge, force threshold with pre-trigger
// samples from a ring buffer), stops after a duration and optionally tares the wrench with the
// pre-contact mean. Pure (no I/O); thread-compatible.
#pragma once

#include <array>
#include <cstdint>
#include <deque>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "forceverify/status.h"
#include "forceverify/trace.h"

namespace forceverify::rtde {

// What starts a trial.
struct Trigger {
  enum class Kind {
    kCall,      // the next sample after the recorder is armed
    kForce,     // first sample with |force[axis]| >= threshold_n (sensor zeroed at program start)
    kBit,       // rising edge 0 -> 1 of a digital output (index 0..63, actual_digital_output_bits)
                // or of an output bit register (index 64..127, output_bit_register_<index>)
    kRegister,  // output_int_register_<index> (0..47) changes from 0 to a non-zero value
  };
  Kind kind = Kind::kCall;
  double threshold_n = 0.0;  // kForce: > 0, in N (or N*m for a torque axis)
  Axis axis = Axis::kFz;     // kForce
  int index = 0;             // kBit / kRegister

  // The RTDE output variable the trigger reads; empty for kCall and kForce.
  std::string Variable() const;
  std::string ToString() const;  // "call", "force:5", "bit:3", "register:2"
};

// "call", "force:THRESH_N" (THRESH > 0; "force:fx:THRESH" picks another axis), "bit:N" (0..127),
// "register:N" (0..47). InvalidArgument naming the text otherwise.
Result<Trigger> ParseTrigger(std::string_view text);

// One decoded data package: the fields a recorder uses.
struct Sample {
  double timestamp_s = 0.0;                       // controller clock
  std::array<double, 6> tcp_force{};              // actual_TCP_force [N, N*m]
  std::optional<std::array<double, 6>> tcp_pose;  // actual_TCP_pose [m, rad]
  std::optional<std::array<double, 6>> raw_wrench;  // ft_raw_wrench [N, N*m]
  std::optional<int32_t> robot_mode;              // 7 = RUNNING
  std::optional<uint32_t> runtime_state;          // 2 = PLAYING
  std::optional<int64_t> trigger_signal;          // bit (0/1) or register value
};

struct RecorderOptions {
  double frequency_hz = 500.0;  // the stream's rate, > 0; timestamps step by 1/frequency_hz
  double duration_s = 2.0;      // trial length, > 0: round(duration_s * frequency_hz) samples
  Trigger trigger;
  // kForce only: samples before the threshold crossing that start the trial (from a ring
  // buffer), in s, 0 <= pre_trigger_s < duration_s. The trial still has duration_s in total.
  double pre_trigger_s = 0.1;
  // Subtract from fx..mz the mean of the tare_window_s before the trigger (pre-contact).
  bool tare = false;
  double tare_window_s = 0.1;  // > 0 when tare
  std::string trace_id = "capture";
};

// A gap in the trial: samples the controller did not deliver (dropped packages).
struct Gap {
  size_t trial_index = 0;     // index in the trial timeline of the first missing sample
  uint64_t missing = 0;       // consecutive missing samples
  double before_timestamp_s = 0.0;  // last timestamp received before the gap
  double after_timestamp_s = 0.0;   // first timestamp received after it (NaN if the trial ended)
};

struct RecordReport {
  uint64_t packages_seen = 0;     // every sample pushed, trial or not
  uint64_t stream_missing = 0;    // samples missing anywhere in the stream (timestamp steps)
  size_t expected_samples = 0;    // round(duration_s * frequency_hz)
  size_t recorded_samples = 0;    // == expected_samples - missing
  uint64_t missing = 0;           // samples missing inside the trial
  std::vector<Gap> gaps;          // inside the trial, in time order
  size_t pre_trigger_samples = 0; // trial samples before the trigger sample
  double trigger_timestamp_s = 0.0;
  std::optional<std::array<double, 6>> tare_offset;  // subtracted from fx..mz when tared
  std::string Summary() const;  // "1000 samples, 0 missing" / "996 of 1000 samples, 4 missing in 4 gaps: ..."
};

class Recorder {
 public:
  // InvalidArgument (naming the option and value) when the options are out of range.
  static Result<Recorder> Create(RecorderOptions options);

  // Feeds one sample in arrival order. Returns true once the trial is complete (the sample that
  // completes it, past the trial's end, is not part of it). Corruption when a timestamp does not
  // advance or is not a whole number of periods after the previous one; InvalidArgument when the
  // trigger needs a field the sample lacks.
  Result<bool> Push(const Sample& sample);
  // Ends the trial at the last sample received (stream ended): done when at least one trial
  // sample exists; the missing tail is reported as a gap.
  Status Finish();

  bool triggered() const { return trigger_tick_.has_value(); }
  bool done() const { return done_; }

  // The trial as a Trace (fx..mz, then tcp_x..tcp_rz and raw_fx..raw_mz when recorded), rate
  // frequency_hz, start_time_s = controller timestamp of the trial's first sample. Only when
  // done(); samples are exactly what the controller sent (tare aside), nothing is filled in, so
  // after a gap (report().gaps) the implicit timeline start_time_s + i / rate no longer holds.
  Result<Trace> TakeTrace();
  const RecordReport& report() const { return report_; }

 private:
  explicit Recorder(RecorderOptions options);
  void StartTrial(int64_t trigger_tick);
  Status Assemble();

  struct Entry {
    int64_t tick;
    Sample sample;
  };
  RecorderOptions options_;
  size_t trial_samples_ = 0;
  size_t pre_samples_ = 0;
  size_t tare_samples_ = 0;
  size_t ring_capacity_ = 0;
  std::optional<double> first_timestamp_;
  int64_t last_tick_ = -1;
  std::optional<int64_t> last_signal_;
  std::deque<Entry> ring_;  // pre-trigger history
  std::optional<int64_t> trigger_tick_;
  int64_t start_tick_ = 0;
  std::vector<Entry> trial_;
  std::optional<std::array<double, 6>> tare_;
  bool done_ = false;
  RecordReport report_;
};

}  // namespace forceverify::rtde
