// serve's capture mode: a fake UR controller streams a real FERA trace over RTDE on loopback,
// the service records each triggered trial, decides it and stores it; the stored samples must
// equal the streamed trace bit for bit.
#include <bit>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "forceverify/io/dataset.h"
#include "forceverify/rtde/fake_robot.h"
#include "forceverify/service.h"
#include "forceverify/store.h"
#include "service_test_util.h"

namespace forceverify::testing {
namespace {

TEST(ServiceCapture, TriggeredTrialsAreDecidedAndStoredSampleExact) {
  auto source = io::ReadTrialCsv(std::filesystem::path(FV_SHARED_DIR) /
                                 "data/fera/FERA2025_08_29_10_29_14_True.csv");
  ASSERT_TRUE(source) << source.error().ToString();
  ASSERT_EQ(source->num_samples(), 1000u);

  rtde::FakeRobotOptions fake;
  fake.trace = *source;
  fake.trace.sample_rate_hz = 500.0;  // the controller's tick (the file's median step is 2 ms)
  fake.realtime = false;              // time-accelerated: the suite stays fast
  fake.signal_high_samples = 500;     // digital output 0 rises at the start of every cycle
  auto robot = rtde::FakeRobot::Start(fake);
  ASSERT_TRUE(robot) << robot.error().ToString();

  const auto db = FreshPath("capture.db");
  auto service = Service::Create(TestOptions(), db);
  ASSERT_TRUE(service) << service.error().ToString();

  std::mutex mu;
  std::condition_variable cv;
  std::vector<Result<Service::Submitted>> results;
  rtde::CaptureOptions capture;
  capture.robot = rtde::Endpoint{"127.0.0.1", (*robot)->port()};
  capture.recorder.trigger = *rtde::ParseTrigger("bit:0");
  capture.recorder.duration_s = 2.0;
  capture.recorder.frequency_hz = 500.0;
  capture.trigger_timeout = std::chrono::milliseconds(10000);
  ASSERT_TRUE((*service)->StartCapture(capture, "peg", [&](const Result<Service::Submitted>& r) {
    std::lock_guard lock(mu);
    results.push_back(r);
    cv.notify_all();
  }));
  EXPECT_FALSE((*service)->StartCapture(capture, "peg"));     // already running: Conflict
  EXPECT_FALSE((*service)->StartCapture(capture, "nope"));    // unknown task: NotFound
  {
    std::unique_lock lock(mu);
    ASSERT_TRUE(cv.wait_for(lock, std::chrono::seconds(30), [&] { return results.size() >= 2; }))
        << "no captured trials";
  }
  (*service)->Stop();

  std::vector<int64_t> ids;
  {
    std::lock_guard lock(mu);
    for (size_t i = 0; i < 2; ++i) {
      ASSERT_TRUE(results[i]) << results[i].error().ToString();
      // Bootstrapping: every captured trial asks for the height check, never a positive.
      EXPECT_EQ(results[i]->decision.verdict, Verdict::kUncertain);
      EXPECT_TRUE(results[i]->verify_required);
      ids.push_back(results[i]->trial_id);
    }
  }
  EXPECT_NE(ids[0], ids[1]);

  StoreOpenOptions read_only;
  read_only.read_only = true;
  auto store = TrialStore::Open(db, read_only);
  ASSERT_TRUE(store) << store.error().ToString();
  for (int64_t id : ids) {
    auto trial = store->GetTrial(id);
    ASSERT_TRUE(trial) << trial.error().ToString();
    for (std::string_view axis : {"fx", "fy", "fz", "mx", "my", "mz"}) {
      auto got = trial->trace.Channel(axis);
      auto want = source->Channel(axis);
      ASSERT_TRUE(got && want) << axis;
      ASSERT_EQ(got->size(), want->size()) << axis;
      for (size_t i = 0; i < got->size(); ++i) {
        ASSERT_EQ(std::bit_cast<uint64_t>((*got)[i]), std::bit_cast<uint64_t>((*want)[i]))
            << "trial " << id << " " << axis << "[" << i << "]";
      }
    }
  }
}

TEST(ServiceCapture, InProcessSubmitIsValidatedLikeTheApi) {
  auto service = Service::Create(TestOptions(), FreshPath("submit.db"));
  ASSERT_TRUE(service) << service.error().ToString();
  std::mt19937_64 rng(7);
  Trace trace;
  trace.id = "t";
  trace.sample_rate_hz = 500.0;
  ASSERT_TRUE(trace.SetChannel("fz", SyntheticFz(rng, true)));
  auto ok = (*service)->Submit("peg", trace);
  ASSERT_TRUE(ok) << ok.error().ToString();
  EXPECT_EQ(ok->decision.verdict, Verdict::kUncertain);

  Trace wrong_rate = trace;
  wrong_rate.sample_rate_hz = 125.0;
  auto r = (*service)->Submit("peg", wrong_rate);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().message, "trace 't': 125 Hz, but task 'peg' takes 500 Hz");

  Trace bad = trace;
  bad.channels[0][17] = std::numeric_limits<double>::quiet_NaN();
  r = (*service)->Submit("peg", bad);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().message, "trace 't': fz[17] = nan: not finite or above 1e+06");

  Trace no_fz;
  no_fz.id = "u";
  no_fz.sample_rate_hz = 500.0;
  ASSERT_TRUE(no_fz.SetChannel("fx", std::vector<double>(1000, 0.0)));
  r = (*service)->Submit("peg", no_fz);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().message, "trace 'u': no channel 'fz' (the task's feature axis)");

  r = (*service)->Submit("nope", trace);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kNotFound);
}

}  // namespace
}  // namespace forceverify::testing
