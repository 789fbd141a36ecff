// ATI Net F/T over UDP (RDT, port 49152) as a second force source through the same Recorder.
// Wire format (big-endian): request uint16 0x1234, uint16 command, uint32 sample_count; each
// record uint32 rdt_sequence, uint32 ft_sequence, uint32 status, int32 Fx, Fy, Fz, Tx, Ty, Tz
// (36 bytes). Force = counts / counts_per_force (cfgcpf), torque = counts / counts_per_torque
// (cfgcpt), as the device reports them in its netftapi2.xml.
#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "forceverify/rtde/capture.h"
#include "forceverify/rtde/recorder.h"
#include "forceverify/status.h"

namespace forceverify::rtde {

inline constexpr uint16_t kNetFtPort = 49152;
inline constexpr uint16_t kNetFtHeader = 0x1234;
inline constexpr size_t kNetFtRecordSize = 36;

enum class NetFtCommand : uint16_t {
  kStop = 0x0000,
  kStartRealTime = 0x0002,  // sample_count 0 = stream until stopped
  kSoftwareBias = 0x0042,
};

struct NetFtRequest {
  uint16_t command = 0;
  uint32_t sample_count = 0;
};
std::vector<uint8_t> EncodeNetFtRequest(NetFtCommand command, uint32_t sample_count);
// Corruption unless exactly 8 bytes starting with 0x1234.
Result<NetFtRequest> DecodeNetFtRequest(std::span<const uint8_t> bytes);

struct NetFtRecord {
  uint32_t rdt_sequence = 0;  // increments by one per record sent (gaps = lost datagrams)
  uint32_t ft_sequence = 0;   // the sensor's internal sample counter
  uint32_t status = 0;        // 0 = healthy
  std::array<int32_t, 6> counts{};  // Fx, Fy, Fz, Tx, Ty, Tz in counts
};
std::vector<uint8_t> EncodeNetFtRecord(const NetFtRecord& record);
// Corruption unless exactly 36 bytes.
Result<NetFtRecord> DecodeNetFtRecord(std::span<const uint8_t> bytes);

struct NetFtCalibration {
  double counts_per_force = 1000000.0;   // cfgcpf, counts per N, > 0
  double counts_per_torque = 1000000.0;  // cfgcpt, counts per N*m, > 0
};

// The record as a Recorder sample: timestamp = rdt_sequence / rate_hz (the device's RDT rate),
// tcp_force = counts / calibration (sensor frame, not the robot base frame).
Sample NetFtSample(const NetFtRecord& record, const NetFtCalibration& calibration, double rate_hz);

struct NetFtCaptureOptions {
  std::string host;             // the Net F/T box
  uint16_t port = kNetFtPort;
  NetFtCalibration calibration;
  // frequency_hz = the RDT output rate configured on the device (up to 7000 Hz); the trigger
  // may be call or force (bit / register need a robot).
  RecorderOptions recorder;
  std::chrono::milliseconds data_timeout{1000};  // silence after which the capture fails
  bool allow_gaps = false;      // false: lost datagrams fail the capture (Corruption)
  bool bias_first = false;      // send the software bias command before streaming
};

// Starts streaming, records one trial through the Recorder, stops streaming. A non-zero status
// word fails the capture (Corruption naming the record and the status in hex). Blocks.
Result<Capture> CaptureNetFtTrial(const NetFtCaptureOptions& options);

}  // namespace forceverify::rtde
