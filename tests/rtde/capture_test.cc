// End to end on loopback: RtdeClient / CaptureTrial / CaptureLoop against FakeRobot, with
// sample-exact (bit-equal) comparison of what was recorded against the streamed trace.
#include "forceverify/rtde/capture.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <bit>
#include <condition_variable>
#include <filesystem>
#include <random>

#include <fmt/format.h>

#include "forceverify/io/dataset.h"
#include "forceverify/rtde/fake_robot.h"
#include "rtde/socket.h"

namespace forceverify::rtde {
namespace {

using ::testing::HasSubstr;
using std::chrono::milliseconds;

const std::vector<std::string> kPoseNames = {"tcp_x", "tcp_y", "tcp_z", "tcp_rx", "tcp_ry", "tcp_rz"};

// n samples of awkward doubles (full-precision randoms, -0.0, subnormals, huge values).
Trace SyntheticTrace(size_t n, uint32_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-60.0, 60.0);
  Trace t;
  t.id = "synthetic";
  t.sample_rate_hz = 500.0;
  for (size_t c = 0; c < 12; ++c) {
    std::vector<double> v(n);
    for (size_t i = 0; i < n; ++i) v[i] = u(rng);
    v[1] = -0.0;
    v[2] = 4.9406564584124654e-324;
    v[3] = 1.7976931348623157e308;
    t.channel_names.emplace_back(c < 6 ? std::string(AxisName(static_cast<Axis>(c))) : kPoseNames[c - 6]);
    t.channels.push_back(std::move(v));
  }
  return t;
}

// Channel `name` of `got` equals samples [offset, offset + got.num_samples()) of `want`
// (cyclically), bit for bit.
void ExpectBitEqual(const Trace& got, const Trace& want, const std::string& name, size_t offset = 0) {
  auto g = got.Channel(name);
  auto w = want.Channel(name);
  ASSERT_TRUE(g.has_value()) << name;
  ASSERT_TRUE(w.has_value()) << name;
  size_t mismatches = 0;
  for (size_t i = 0; i < g->size(); ++i) {
    const double expected = (*w)[(offset + i) % w->size()];
    if (std::bit_cast<uint64_t>((*g)[i]) != std::bit_cast<uint64_t>(expected)) {
      if (++mismatches < 5) ADD_FAILURE() << name << "[" << i << "] = " << (*g)[i] << ", want " << expected;
    }
  }
  EXPECT_EQ(mismatches, 0u) << name;
}

void ExpectSameTrace(const Trace& got, const Trace& want, size_t offset = 0, bool pose = true) {
  for (size_t c = 0; c < 6; ++c) ExpectBitEqual(got, want, std::string(AxisName(static_cast<Axis>(c))), offset);
  if (pose) {
    for (const std::string& p : kPoseNames) ExpectBitEqual(got, want, p, offset);
  }
}

std::unique_ptr<FakeRobot> StartFake(FakeRobotOptions o) {
  o.realtime = false;  // time-accelerated: correct timestamps, no waiting
  auto robot = FakeRobot::Start(std::move(o));
  EXPECT_TRUE(robot.has_value()) << robot.error().ToString();
  return robot ? std::move(*robot) : nullptr;
}

CaptureOptions Options(uint16_t port, std::string_view trigger = "call") {
  CaptureOptions o;
  o.robot = {"127.0.0.1", port};
  o.client.reply_timeout = milliseconds(3000);
  o.client.data_timeout = milliseconds(3000);
  o.recorder.trigger = *ParseTrigger(trigger);
  o.trigger_timeout = milliseconds(10000);
  o.max_reconnects = 0;
  return o;
}

TEST(RtdeCaptureTest, HandshakeReportsTheController) {
  FakeRobotOptions f;
  f.trace = SyntheticTrace(100, 1);
  auto robot = StartFake(f);
  auto client = RtdeClient::Connect({"127.0.0.1", robot->port()});
  ASSERT_TRUE(client.has_value()) << client.error().ToString();
  EXPECT_EQ(client->controller_version().ToString(), "5.12.2.0");
  EXPECT_FALSE(client->controller_version().is_cb3());
  ASSERT_TRUE(client->SetupOutputs(500, {"timestamp", "actual_TCP_force", "robot_mode",
                                         "runtime_state", "ft_raw_wrench", "safety_mode"}));
  EXPECT_EQ(client->recipe_id(), 1);
  EXPECT_EQ(client->output_types(),
            std::vector<DataType>({DataType::kDouble, DataType::kVector6d, DataType::kInt32,
                                   DataType::kUint32, DataType::kVector6d, DataType::kInt32}));
  ASSERT_TRUE(client->Start());
  for (int i = 0; i < 3; ++i) {
    auto p = client->Receive();
    ASSERT_TRUE(p.has_value()) << p.error().ToString();
    EXPECT_EQ(std::get<double>(p->values[0]), 3600.0 + i / 500.0);
    EXPECT_EQ(std::get<int32_t>(p->values[2]), 7);
    EXPECT_EQ(std::get<uint32_t>(p->values[3]), 2u);
    using Vector6 = std::array<double, 6>;
    EXPECT_EQ(std::get<Vector6>(p->values[4])[2], f.trace.channels[2][i]);
  }
  ASSERT_TRUE(client->Pause()) << "pause with packages in flight";
  ASSERT_TRUE(client->Start()) << "restart after pause";
  EXPECT_TRUE(client->Receive().has_value());
}

TEST(RtdeCaptureTest, RefusedProtocolVersion) {
  FakeRobotOptions f;
  f.trace = SyntheticTrace(10, 1);
  f.accept_protocol_v2 = false;
  auto robot = StartFake(f);
  auto client = RtdeClient::Connect({"127.0.0.1", robot->port()});
  ASSERT_FALSE(client.has_value());
  EXPECT_EQ(client.error().code, ErrorCode::kInvalidArgument);
  EXPECT_THAT(client.error().message,
              HasSubstr(fmt::format("robot 127.0.0.1:{}: controller refused RTDE protocol version 2",
                                    robot->port())));
}

TEST(RtdeCaptureTest, UnknownVariableIsNamed) {
  FakeRobotOptions f;
  f.trace = SyntheticTrace(10, 1);
  auto robot = StartFake(f);
  auto client = RtdeClient::Connect({"127.0.0.1", robot->port()});
  ASSERT_TRUE(client.has_value());
  auto s = client->SetupOutputs(500, {"timestamp", "actual_TCP_forse", "output_int_register_99"});
  ASSERT_FALSE(s.has_value());
  EXPECT_EQ(s.error().code, ErrorCode::kInvalidArgument);
  EXPECT_THAT(s.error().message,
              HasSubstr("does not know output variable(s) 'actual_TCP_forse', "
                        "'output_int_register_99' (NOT_FOUND)"));
  auto start = client->Start();
  ASSERT_FALSE(start.has_value());
  EXPECT_THAT(start.error().message, HasSubstr("start before an output recipe"));
}

TEST(RtdeCaptureTest, Cb3RefusesFiveHundredHertz) {
  FakeRobotOptions f;
  f.trace = SyntheticTrace(300, 1);
  f.version = {3, 15, 7, 0};
  auto robot = StartFake(f);
  CaptureOptions o = Options(robot->port());
  auto c = CaptureTrial(o);
  ASSERT_FALSE(c.has_value());
  EXPECT_EQ(c.error().code, ErrorCode::kInvalidArgument);
  EXPECT_THAT(c.error().message, HasSubstr("frequency 500 Hz is not supported by controller "
                                           "3.15.7.0 (CB3), which streams at most 125 Hz"));
  // 125 Hz works; the fake sends every 4th tick of the 500 Hz trace.
  o.recorder.frequency_hz = 125;
  o.recorder.duration_s = 0.4;  // 50 samples
  auto ok = CaptureTrial(o);
  ASSERT_TRUE(ok.has_value()) << ok.error().ToString();
  ASSERT_EQ(ok->trace.num_samples(), 50u);
  EXPECT_EQ(ok->trace.sample_rate_hz, 125.0);
  EXPECT_TRUE(ok->controller.is_cb3());
  for (size_t i = 0; i < 50; ++i) {
    EXPECT_EQ(std::bit_cast<uint64_t>(ok->trace.channels[2][i]),
              std::bit_cast<uint64_t>(f.trace.channels[2][(4 * i) % 300]));
  }
}

struct StreamCase {
  const char* name;
  bool split;
  uint64_t text_every;
};

class RtdeStreamTest : public ::testing::TestWithParam<StreamCase> {};

TEST_P(RtdeStreamTest, CaptureReproducesTheTraceBitForBit) {
  FakeRobotOptions f;
  f.trace = SyntheticTrace(1000, 7);
  f.split = GetParam().split;
  f.text_every = GetParam().text_every;
  auto robot = StartFake(f);
  auto c = CaptureTrial(Options(robot->port()));
  ASSERT_TRUE(c.has_value()) << c.error().ToString();
  ASSERT_EQ(c->trace.num_samples(), 1000u);
  EXPECT_EQ(c->trace.start_time_s, 3600.0);
  EXPECT_EQ(c->report.missing, 0u);
  EXPECT_EQ(c->report.recorded_samples, 1000u);
  ExpectSameTrace(c->trace, f.trace);
  if (GetParam().text_every > 0) {
    EXPECT_GE(c->messages.size(), 1000 / GetParam().text_every);
    EXPECT_EQ(c->messages.front().source, "FakeRobot");
  } else {
    EXPECT_TRUE(c->messages.empty());
  }
}

INSTANTIATE_TEST_SUITE_P(Streams, RtdeStreamTest,
                         ::testing::Values(StreamCase{"plain", false, 0},
                                           StreamCase{"split", true, 0},
                                           StreamCase{"text", false, 7},
                                           StreamCase{"split_and_text", true, 3}),
                         [](const auto& info) { return std::string(info.param.name); });

TEST(RtdeCaptureTest, DropsAreDetectedWithPositions) {
  FakeRobotOptions f;
  f.trace = SyntheticTrace(1000, 3);
  f.drop_every = 100;  // packages 99, 199, ..., 999 never sent
  f.split = true;
  auto robot = StartFake(f);
  CaptureOptions o = Options(robot->port());
  auto strict = CaptureTrial(o);
  ASSERT_FALSE(strict.has_value());
  EXPECT_EQ(strict.error().code, ErrorCode::kCorruption);
  EXPECT_THAT(strict.error().message,
              HasSubstr("trial has gaps (dropped packages): 990 of 1000 samples, 10 missing in 10 "
                        "gap(s): 1@99 1@199 1@299 1@399 1@499 1@599 1@699 1@799 1@899 1@999"));
  o.allow_gaps = true;
  auto c = CaptureTrial(o);
  ASSERT_TRUE(c.has_value()) << c.error().ToString();
  ASSERT_EQ(c->report.gaps.size(), 10u);
  EXPECT_EQ(c->report.missing, 10u);
  for (size_t g = 0; g < 10; ++g) {
    EXPECT_EQ(c->report.gaps[g].trial_index, 100 * g + 99);
    EXPECT_EQ(c->report.gaps[g].missing, 1u);
  }
  // What was received is exact: sample j of the trace is the source sample j + j/99 skipped.
  ASSERT_EQ(c->trace.num_samples(), 990u);
  for (size_t j = 0, src = 0; j < 990; ++j, ++src) {
    if (src % 100 == 99) ++src;
    ASSERT_EQ(std::bit_cast<uint64_t>(c->trace.channels[2][j]),
              std::bit_cast<uint64_t>(f.trace.channels[2][src]))
        << j;
  }
}

TEST(RtdeCaptureTest, ConnectionClosedMidTrial) {
  FakeRobotOptions f;
  f.trace = SyntheticTrace(1000, 3);
  f.close_after = 400;
  auto robot = StartFake(f);
  auto c = CaptureTrial(Options(robot->port()));
  ASSERT_FALSE(c.has_value());
  EXPECT_EQ(c.error().code, ErrorCode::kIOError);
  EXPECT_THAT(c.error().message,
              HasSubstr(fmt::format("robot 127.0.0.1:{}: connection closed by the controller while "
                                    "waiting for data package (400 data packages received); the "
                                    "trial was cut after 400 of 1000 samples",
                                    robot->port())));
}

TEST(RtdeCaptureTest, UnreachableAndSilentRobots) {
  uint16_t port = 0;
  {
    auto l = internal::Socket::Listen("127.0.0.1", 0);
    ASSERT_TRUE(l.has_value());
    port = l->bound_port();
  }  // closed: nobody listens there now
  auto refused = CaptureTrial(Options(port));
  ASSERT_FALSE(refused.has_value());
  EXPECT_EQ(refused.error().code, ErrorCode::kUnavailable);
  EXPECT_THAT(refused.error().message, HasSubstr(fmt::format("cannot connect to robot 127.0.0.1:{}", port)));

  auto silent = internal::Socket::Listen("127.0.0.1", 0);  // accepts (backlog), never answers
  ASSERT_TRUE(silent.has_value());
  ClientOptions co;
  co.reply_timeout = milliseconds(200);
  auto c = RtdeClient::Connect({"127.0.0.1", silent->bound_port()}, co);
  ASSERT_FALSE(c.has_value());
  EXPECT_EQ(c.error().code, ErrorCode::kUnavailable);
  EXPECT_THAT(c.error().message, HasSubstr("no reply to 'V' within 200 ms"));
}

TEST(RtdeCaptureTest, BitRegisterAndBitRegisterTriggersCutTheCycle) {
  FakeRobotOptions f;
  f.trace = SyntheticTrace(1000, 11);
  f.split = true;
  auto robot = StartFake(f);
  // The signal is high for the first 500 samples of every cycle: the first rising edge is the
  // start of cycle 2, so the trial is the trace from sample 0.
  for (const char* trigger : {"bit:3", "bit:70", "register:5"}) {
    auto c = CaptureTrial(Options(robot->port(), trigger));
    ASSERT_TRUE(c.has_value()) << trigger << ": " << c.error().ToString();
    EXPECT_EQ(c->trace.num_samples(), 1000u) << trigger;
    EXPECT_EQ(c->trace.start_time_s, 3600.0 + 1000 / 500.0) << trigger;
    ExpectSameTrace(c->trace, f.trace);
  }
}

TEST(RtdeCaptureTest, ForceTriggerWithPreTriggerAndTare) {
  FakeRobotOptions f;
  f.trace = SyntheticTrace(1000, 5);
  std::vector<double>& fz = f.trace.channels[2];
  for (size_t i = 0; i < 1000; ++i) fz[i] = i < 400 ? 0.5 * std::sin(0.1 * i) : -20.0 - 0.01 * i;
  auto robot = StartFake(f);
  CaptureOptions o = Options(robot->port(), "force:10");
  o.recorder.pre_trigger_s = 0.1;
  auto c = CaptureTrial(o);
  ASSERT_TRUE(c.has_value()) << c.error().ToString();
  EXPECT_EQ(c->report.pre_trigger_samples, 50u);
  EXPECT_EQ(c->report.trigger_timestamp_s, 3600.0 + 400 / 500.0);
  ExpectSameTrace(c->trace, f.trace, 350);

  o.recorder.tare = true;
  o.recorder.tare_window_s = 0.1;
  auto tared = CaptureTrial(o);
  ASSERT_TRUE(tared.has_value()) << tared.error().ToString();
  for (size_t ch = 0; ch < 6; ++ch) {
    double sum = 0;
    for (size_t i = 350; i < 400; ++i) sum += f.trace.channels[ch][i];
    const double mean = sum / 50;
    EXPECT_EQ((*tared->report.tare_offset)[ch], mean);
    for (size_t i = 0; i < 1000; ++i) {
      ASSERT_EQ(tared->trace.channels[ch][i], f.trace.channels[ch][(350 + i) % 1000] - mean);
    }
  }
}

TEST(RtdeCaptureTest, FeraTraceStreamedAndRecapturedThroughTheCsvFormat) {
  const std::filesystem::path file =
      std::filesystem::path(FV_SHARED_DIR) / "data/fera/FERA2025_08_29_10_29_14_True.csv";
  auto source = io::ReadTrialCsv(file);
  ASSERT_TRUE(source.has_value()) << source.error().ToString();
  ASSERT_EQ(source->num_samples(), 1000u);
  FakeRobotOptions f;
  f.trace = *source;
  f.split = true;
  f.text_every = 50;
  auto robot = StartFake(f);
  CaptureOptions o = Options(robot->port());
  o.recorder.trace_id = "recaptured";
  auto c = CaptureTrial(o);
  ASSERT_TRUE(c.has_value()) << c.error().ToString();
  ExpectSameTrace(c->trace, *source);

  const auto dir = std::filesystem::path(::testing::TempDir()) / "fv_rtde_fera";
  std::filesystem::remove_all(dir);
  auto written = io::WriteTrialCsv(dir, Trial{c->trace, Label::kPositive});
  ASSERT_TRUE(written.has_value()) << written.error().ToString();
  EXPECT_EQ(written->filename(), "recaptured_True.csv");
  auto back = io::ReadTrialCsv(*written);
  ASSERT_TRUE(back.has_value()) << back.error().ToString();
  ExpectSameTrace(*back, *source);
  EXPECT_NEAR(back->sample_rate_hz, 500.0, 1e-6);  // 1 / median step of the text timestamps
  std::filesystem::remove_all(dir);
}

TEST(RtdeCaptureTest, CaptureLoopRecordsTrialAfterTrialAcrossReconnects) {
  FakeRobotOptions f;
  f.trace = SyntheticTrace(1000, 13);
  f.close_after = 2500;  // one trial per connection (edge at 1000), then the robot hangs up
  auto robot = StartFake(f);
  CaptureOptions o = Options(robot->port(), "bit:0");
  o.max_reconnects = 2;
  o.reconnect_delay = milliseconds(10);
  std::mutex mu;
  std::condition_variable cv;
  std::vector<Result<Capture>> results;
  CaptureLoop loop(o, [&](Result<Capture> r) {
    std::lock_guard lock(mu);
    results.push_back(std::move(r));
    cv.notify_all();
  });
  ASSERT_TRUE(loop.Start());
  EXPECT_FALSE(loop.Start().has_value());  // already running
  {
    std::unique_lock lock(mu);
    ASSERT_TRUE(cv.wait_for(lock, std::chrono::seconds(30), [&] { return results.size() >= 3; }));
  }
  loop.Stop();
  ASSERT_GE(results.size(), 3u);
  for (size_t i = 0; i < 3; ++i) {
    ASSERT_TRUE(results[i].has_value()) << i << ": " << results[i].error().ToString();
    ExpectSameTrace(results[i]->trace, f.trace);
  }
  EXPECT_GE(robot->clients_served(), 2u);
}

TEST(RtdeCaptureTest, CaptureLoopGivesUpWithAClearError) {
  FakeRobotOptions f;
  f.trace = SyntheticTrace(100, 13);
  f.close_after = 10;  // never reaches the call-triggered trial of 1000 samples
  auto robot = StartFake(f);
  CaptureOptions o = Options(robot->port(), "call");
  o.max_reconnects = 1;
  o.reconnect_delay = milliseconds(10);
  std::mutex mu;
  std::condition_variable cv;
  std::optional<Error> error;
  CaptureLoop loop(o, [&](Result<Capture> r) {
    std::lock_guard lock(mu);
    if (!r) error = r.error();
    cv.notify_all();
  });
  loop.RequestTrial();
  ASSERT_TRUE(loop.Start());
  std::unique_lock lock(mu);
  ASSERT_TRUE(cv.wait_for(lock, std::chrono::seconds(30), [&] { return error.has_value(); }));
  EXPECT_EQ(error->code, ErrorCode::kIOError);
  EXPECT_THAT(error->message, HasSubstr("connection closed by the controller"));
  EXPECT_THAT(error->message, HasSubstr("gave up after 1 reconnects"));
}

TEST(RtdeCaptureTest, RealtimeStreamKeepsTheTimeline) {
  FakeRobotOptions f;
  f.trace = SyntheticTrace(100, 17);
  f.realtime = true;
  auto robot = FakeRobot::Start(f);
  ASSERT_TRUE(robot.has_value());
  CaptureOptions o = Options((*robot)->port());
  o.recorder.duration_s = 0.1;  // 50 samples = 0.1 s of wall time
  auto c = CaptureTrial(o);
  ASSERT_TRUE(c.has_value()) << c.error().ToString();
  EXPECT_EQ(c->trace.num_samples(), 50u);
  EXPECT_EQ(c->report.missing, 0u);
  ExpectSameTrace(c->trace, f.trace);
}

}  // namespace
}  // namespace forceverify::rtde
