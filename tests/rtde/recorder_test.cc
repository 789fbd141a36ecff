// Recorder: trial cutting, triggers, gap reports and tare on synthetic sample streams.
#include "forceverify/rtde/recorder.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <set>

namespace forceverify::rtde {
namespace {

using ::testing::HasSubstr;

constexpr double kRate = 500.0;

// Sample i of a synthetic stream: timestamp 100 + i/500, force channel c = i + c/10, pose = -i.
Sample MakeSample(int64_t i, std::optional<int64_t> signal = std::nullopt) {
  Sample s;
  s.timestamp_s = 100.0 + static_cast<double>(i) / kRate;
  for (size_t c = 0; c < 6; ++c) s.tcp_force[c] = static_cast<double>(i) + 0.1 * static_cast<double>(c);
  s.tcp_pose = std::array<double, 6>{-1.0 * i, 0, 0, 0, 0, 0};
  s.trigger_signal = signal;
  return s;
}

Recorder MustCreate(RecorderOptions o) {
  auto r = Recorder::Create(std::move(o));
  EXPECT_TRUE(r.has_value()) << r.error().ToString();
  return std::move(*r);
}

TEST(RtdeTriggerTest, Parse) {
  struct Case {
    const char* text;
    Trigger::Kind kind;
    double threshold;
    int index;
    const char* variable;
  };
  const Case cases[] = {
      {"call", Trigger::Kind::kCall, 0, 0, ""},
      {"force:5", Trigger::Kind::kForce, 5, 0, ""},
      {"force:2.5", Trigger::Kind::kForce, 2.5, 0, ""},
      {"bit:3", Trigger::Kind::kBit, 0, 3, "actual_digital_output_bits"},
      {"bit:70", Trigger::Kind::kBit, 0, 70, "output_bit_register_70"},
      {"register:2", Trigger::Kind::kRegister, 0, 2, "output_int_register_2"},
  };
  for (const Case& c : cases) {
    auto t = ParseTrigger(c.text);
    ASSERT_TRUE(t.has_value()) << c.text;
    EXPECT_EQ(t->kind, c.kind) << c.text;
    EXPECT_EQ(t->threshold_n, c.threshold) << c.text;
    EXPECT_EQ(t->index, c.index) << c.text;
    EXPECT_EQ(t->Variable(), c.variable) << c.text;
    EXPECT_EQ(t->ToString(), c.text);
  }
  auto fx = ParseTrigger("force:fx:3");
  ASSERT_TRUE(fx.has_value());
  EXPECT_EQ(fx->axis, Axis::kFx);
  for (const char* bad : {"", "force", "force:-1", "force:abc", "bit:128", "register:48",
                          "register:x", "edge:1", "force:fq:2"}) {
    auto t = ParseTrigger(bad);
    ASSERT_FALSE(t.has_value()) << bad;
    EXPECT_EQ(t.error().code, ErrorCode::kInvalidArgument);
    EXPECT_THAT(t.error().message, HasSubstr(std::string("'") + bad)) << bad;
  }
}

TEST(RtdeRecorderTest, OptionsAreChecked) {
  RecorderOptions o;
  o.duration_s = 0;
  EXPECT_THAT(Recorder::Create(o).error().message, HasSubstr("duration 0 s must be > 0"));
  o = {};
  o.frequency_hz = -1;
  EXPECT_THAT(Recorder::Create(o).error().message, HasSubstr("frequency -1 Hz"));
  o = {};
  o.trigger = *ParseTrigger("force:5");
  o.pre_trigger_s = 2.0;
  EXPECT_THAT(Recorder::Create(o).error().message, HasSubstr("pre-trigger 2 s must be in [0, duration 2 s)"));
  o = {};
  o.tare = true;
  o.tare_window_s = 0;
  EXPECT_THAT(Recorder::Create(o).error().message, HasSubstr("tare window 0 s"));
}

TEST(RtdeRecorderTest, CallTriggerRecordsExactlyTheDuration) {
  Recorder r = MustCreate({});
  for (int64_t i = 0; i < 999; ++i) ASSERT_EQ(r.Push(MakeSample(i)), false) << i;
  EXPECT_EQ(r.Push(MakeSample(999)), true);
  auto trace = r.TakeTrace();
  ASSERT_TRUE(trace.has_value());
  ASSERT_EQ(trace->num_samples(), 1000u);
  EXPECT_EQ(trace->sample_rate_hz, 500.0);
  EXPECT_EQ(trace->start_time_s, 100.0);
  EXPECT_EQ(trace->channel_names,
            (std::vector<std::string>{"fx", "fy", "fz", "mx", "my", "mz", "tcp_x", "tcp_y", "tcp_z",
                                      "tcp_rx", "tcp_ry", "tcp_rz"}));
  for (size_t i = 0; i < 1000; ++i) {
    EXPECT_EQ((*trace->Channel(Axis::kMz))[i], static_cast<double>(i) + 0.5);
    EXPECT_EQ((*trace->Channel("tcp_x"))[i], -static_cast<double>(i));
  }
  EXPECT_EQ(r.report().missing, 0u);
  EXPECT_EQ(r.report().Summary(), "1000 samples, 0 missing");
}

TEST(RtdeRecorderTest, GapsAreReportedWithPositions) {
  Recorder r = MustCreate({});
  const std::set<int64_t> dropped = {10, 20, 21, 22, 999};
  bool done = false;
  for (int64_t i = 0; !done; ++i) {
    if (dropped.contains(i)) continue;
    auto d = r.Push(MakeSample(i));
    ASSERT_TRUE(d.has_value());
    done = *d;
  }
  const RecordReport& rep = r.report();
  EXPECT_EQ(rep.expected_samples, 1000u);
  EXPECT_EQ(rep.recorded_samples, 995u);
  EXPECT_EQ(rep.missing, 5u);
  ASSERT_EQ(rep.gaps.size(), 3u);
  EXPECT_EQ(rep.gaps[0].trial_index, 10u);
  EXPECT_EQ(rep.gaps[0].missing, 1u);
  EXPECT_EQ(rep.gaps[0].before_timestamp_s, MakeSample(9).timestamp_s);
  EXPECT_EQ(rep.gaps[0].after_timestamp_s, MakeSample(11).timestamp_s);
  EXPECT_EQ(rep.gaps[1].trial_index, 20u);
  EXPECT_EQ(rep.gaps[1].missing, 3u);
  EXPECT_EQ(rep.gaps[2].trial_index, 999u);
  EXPECT_EQ(rep.gaps[2].missing, 1u);
  EXPECT_TRUE(std::isnan(rep.gaps[2].after_timestamp_s));
  EXPECT_EQ(rep.stream_missing, 5u);
  EXPECT_EQ(rep.Summary(), "995 of 1000 samples, 5 missing in 3 gap(s): 1@10 3@20 1@999");
  EXPECT_EQ(r.TakeTrace()->num_samples(), 995u);  // nothing filled in
}

TEST(RtdeRecorderTest, TimestampsMustAdvanceByWholePeriods) {
  Recorder r = MustCreate({});
  ASSERT_TRUE(r.Push(MakeSample(0)).has_value());
  ASSERT_TRUE(r.Push(MakeSample(1)).has_value());
  auto back = r.Push(MakeSample(1));
  ASSERT_FALSE(back.has_value());
  EXPECT_EQ(back.error().code, ErrorCode::kCorruption);
  EXPECT_THAT(back.error().message, HasSubstr("package 3: timestamp 100.002000 s does not advance"));
  Sample odd = MakeSample(2);
  odd.timestamp_s += 0.001;  // half a period
  auto half = r.Push(odd);
  ASSERT_FALSE(half.has_value());
  EXPECT_THAT(half.error().message, HasSubstr("2.500 periods"));
}

TEST(RtdeRecorderTest, ForceTriggerKeepsPreTriggerSamples) {
  RecorderOptions o;
  o.trigger = *ParseTrigger("force:fx:300");  // fx = i crosses 300 at i = 300
  o.pre_trigger_s = 0.1;                      // 50 samples
  Recorder r = MustCreate(o);
  int64_t i = 0;
  for (; i < 300; ++i) ASSERT_FALSE(*r.Push(MakeSample(i)));
  EXPECT_FALSE(r.triggered());
  ASSERT_FALSE(*r.Push(MakeSample(i++)));
  EXPECT_TRUE(r.triggered());
  while (!*r.Push(MakeSample(i))) ++i;
  EXPECT_EQ(i, 1249);
  auto trace = r.TakeTrace();
  ASSERT_EQ(trace->num_samples(), 1000u);
  EXPECT_EQ((*trace->Channel(Axis::kFx))[0], 250.0);
  EXPECT_EQ((*trace->Channel(Axis::kFx))[50], 300.0);
  EXPECT_EQ(trace->start_time_s, MakeSample(250).timestamp_s);
  EXPECT_EQ(r.report().pre_trigger_samples, 50u);
  EXPECT_EQ(r.report().trigger_timestamp_s, MakeSample(300).timestamp_s);
}

TEST(RtdeRecorderTest, ForceTriggerAtStreamStartHasFewerPreTriggerSamples) {
  RecorderOptions o;
  o.trigger = *ParseTrigger("force:fx:3");
  o.duration_s = 0.02;     // 10 samples
  o.pre_trigger_s = 0.01;  // 5 samples wanted, 3 exist
  Recorder r = MustCreate(o);
  int64_t i = 0;
  while (!*r.Push(MakeSample(i))) ++i;
  EXPECT_EQ(r.report().pre_trigger_samples, 3u);
  EXPECT_EQ((*r.TakeTrace()->Channel(Axis::kFx))[0], 0.0);
}

TEST(RtdeRecorderTest, BitTriggerNeedsARisingEdge) {
  RecorderOptions o;
  o.trigger = *ParseTrigger("bit:3");
  o.duration_s = 0.1;  // 50 samples
  Recorder r = MustCreate(o);
  // High from the start (no edge), low from 5, high again from 40.
  int64_t i = 0;
  for (; i < 40; ++i) ASSERT_FALSE(*r.Push(MakeSample(i, i < 5 ? 1 : 0)));
  EXPECT_FALSE(r.triggered());
  while (!*r.Push(MakeSample(i, 1))) ++i;
  auto trace = r.TakeTrace();
  ASSERT_EQ(trace->num_samples(), 50u);
  EXPECT_EQ((*trace->Channel(Axis::kFx))[0], 40.0);
  EXPECT_EQ(r.report().pre_trigger_samples, 0u);
  Recorder missing = MustCreate(o);
  auto e = missing.Push(MakeSample(0));
  ASSERT_FALSE(e.has_value());
  EXPECT_THAT(e.error().message, HasSubstr("needs output 'actual_digital_output_bits'"));
}

TEST(RtdeRecorderTest, RegisterTriggerFiresOnZeroToNonZero) {
  RecorderOptions o;
  o.trigger = *ParseTrigger("register:2");
  o.duration_s = 0.02;
  Recorder r = MustCreate(o);
  int64_t i = 0;
  for (; i < 7; ++i) ASSERT_FALSE(*r.Push(MakeSample(i, 0)));
  while (!*r.Push(MakeSample(i, 42))) ++i;
  EXPECT_EQ((*r.TakeTrace()->Channel(Axis::kFx))[0], 7.0);
}

TEST(RtdeRecorderTest, TareSubtractsThePreContactMean) {
  RecorderOptions o;
  o.trigger = *ParseTrigger("bit:0");
  o.duration_s = 0.02;   // 10 samples
  o.tare = true;
  o.tare_window_s = 0.008;  // 4 samples: 16..19
  Recorder r = MustCreate(o);
  int64_t i = 0;
  for (; i < 20; ++i) ASSERT_FALSE(*r.Push(MakeSample(i, 0)));
  while (!*r.Push(MakeSample(i, 1))) ++i;
  auto trace = r.TakeTrace();
  ASSERT_TRUE(r.report().tare_offset.has_value());
  for (size_t c = 0; c < 6; ++c) {
    double sum = 0;
    for (int64_t k = 16; k < 20; ++k) sum += MakeSample(k).tcp_force[c];
    const double mean = sum / 4;
    EXPECT_EQ((*r.report().tare_offset)[c], mean);
    for (size_t k = 0; k < 10; ++k) {
      EXPECT_EQ(trace->channels[c][k], MakeSample(20 + static_cast<int64_t>(k)).tcp_force[c] - mean);
    }
  }
  EXPECT_EQ((*trace->Channel("tcp_x"))[0], -20.0);  // pose is not tared

  RecorderOptions call;
  call.tare = true;
  Recorder none = MustCreate(call);
  auto e = none.Push(MakeSample(0));
  ASSERT_FALSE(e.has_value());
  EXPECT_THAT(e.error().message, HasSubstr("tare: no pre-contact sample"));
}

TEST(RtdeRecorderTest, FinishReportsTheMissingTail) {
  Recorder r = MustCreate({});
  for (int64_t i = 0; i < 600; ++i) ASSERT_FALSE(*r.Push(MakeSample(i)));
  ASSERT_TRUE(r.Finish().has_value());
  EXPECT_EQ(r.report().missing, 400u);
  ASSERT_EQ(r.report().gaps.size(), 1u);
  EXPECT_EQ(r.report().gaps[0].trial_index, 600u);

  RecorderOptions o;
  o.trigger = *ParseTrigger("bit:1");
  Recorder never = MustCreate(o);
  ASSERT_FALSE(*never.Push(MakeSample(0, 0)));
  auto e = never.Finish();
  ASSERT_FALSE(e.has_value());
  EXPECT_THAT(e.error().message, HasSubstr("before the trigger (bit:1) fired"));
}

}  // namespace
}  // namespace forceverify::rtde
