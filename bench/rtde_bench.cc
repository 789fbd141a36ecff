// RTDE framing and decoding cost per data package (the capture recipe: timestamp,
// actual_TCP_force, actual_TCP_pose), and loopback capture of one 2 s trial against the fake
// controller in time-accelerated mode.
#include <benchmark/benchmark.h>

#include "forceverify/rtde/capture.h"
#include "forceverify/rtde/fake_robot.h"
#include "forceverify/rtde/protocol.h"

namespace forceverify::rtde {
namespace {

std::vector<uint8_t> Stream(size_t packages) {
  std::vector<uint8_t> out;
  for (size_t i = 0; i < packages; ++i) {
    const std::vector<Value> v = {3600.0 + 0.002 * static_cast<double>(i),
                                  std::array<double, 6>{1, 2, 3, 4, 5, 6},
                                  std::array<double, 6>{0.1, 0.2, 0.3, 0.4, 0.5, 0.6}};
    auto p = *EncodeDataPackage(1, v);
    out.insert(out.end(), p.begin(), p.end());
  }
  return out;
}

// Feeds a 1000-package stream in `chunk`-byte reads, frames and decodes every package.
void BM_ParseAndDecode(benchmark::State& state) {
  const std::vector<uint8_t> stream = Stream(1000);
  const size_t chunk = static_cast<size_t>(state.range(0));
  const std::vector<DataType> types = {DataType::kDouble, DataType::kVector6d, DataType::kVector6d};
  for (auto _ : state) {
    PacketParser parser;
    size_t decoded = 0;
    for (size_t pos = 0; pos < stream.size(); pos += chunk) {
      parser.Feed(std::span<const uint8_t>(stream.data() + pos, std::min(chunk, stream.size() - pos)));
      while (true) {
        auto p = parser.Next();
        if (!p || !p->has_value()) break;
        auto d = DecodeDataPackage(**p, types);
        benchmark::DoNotOptimize(d);
        ++decoded;
      }
    }
    if (decoded != 1000) state.SkipWithError("lost packages");
  }
  state.SetItemsProcessed(state.iterations() * 1000);
}
BENCHMARK(BM_ParseAndDecode)->Arg(1)->Arg(64)->Arg(4096)->Arg(1 << 20);

// One 1000-sample trial over loopback: connect, handshake, stream, record, pause, close.
void BM_CaptureTrialLoopback(benchmark::State& state) {
  FakeRobotOptions f;
  f.trace.id = "bench";
  for (int c = 0; c < 6; ++c) {
    f.trace.channel_names.emplace_back(AxisName(static_cast<Axis>(c)));
    f.trace.channels.emplace_back(1000, 0.5 * c);
  }
  f.realtime = false;
  f.split = state.range(0) != 0;
  auto robot = FakeRobot::Start(f);
  if (!robot) {
    state.SkipWithError(robot.error().ToString().c_str());
    return;
  }
  CaptureOptions o;
  o.robot = {"127.0.0.1", (*robot)->port()};
  o.record_pose = false;
  for (auto _ : state) {
    auto c = CaptureTrial(o);
    if (!c) {
      state.SkipWithError(c.error().ToString().c_str());
      break;
    }
    benchmark::DoNotOptimize(c->trace);
  }
}
BENCHMARK(BM_CaptureTrialLoopback)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace forceverify::rtde

BENCHMARK_MAIN();
