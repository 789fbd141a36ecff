// The `capture` and `fake-robot` commands end to end: the forceverify binary serves a real fera
// trace and captures it again over loopback; the CSV written equals the source bit for bit.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <bit>
#include <cstdio>
#include <filesystem>
#include <string>
#include <sys/wait.h>

#include "forceverify/io/dataset.h"

namespace forceverify {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

struct CommandResult {
  int exit_code = -1;
  std::string output;
};

CommandResult Execute(const std::string& command) {
  CommandResult r;
  FILE* p = ::popen((command + " 2>&1").c_str(), "r");
  if (!p) return r;
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof(buf), p)) > 0) r.output.append(buf, n);
  const int status = ::pclose(p);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

// Starts `forceverify fake-robot ... --port 0 --clients N`; returns the port it printed.
class FakeRobotProcess {
 public:
  explicit FakeRobotProcess(const std::string& args) {
    pipe_ = ::popen((std::string(FV_BINARY) + " fake-robot --port 0 --exit-after 60 " + args).c_str(), "r");
    if (!pipe_) return;
    char line[512];
    if (std::fgets(line, sizeof(line), pipe_)) {
      first_line_ = line;
      const size_t colon = first_line_.find("127.0.0.1:");
      if (colon != std::string::npos) port_ = std::stoi(first_line_.substr(colon + 10));
    }
  }
  ~FakeRobotProcess() { Finish(); }
  // Waits for the process (it exits after its --clients) and returns the rest of its output.
  std::string Finish() {
    std::string rest;
    if (!pipe_) return rest;
    char buf[512];
    size_t n;
    while ((n = std::fread(buf, 1, sizeof(buf), pipe_)) > 0) rest.append(buf, n);
    ::pclose(pipe_);
    pipe_ = nullptr;
    return rest;
  }
  int port() const { return port_; }
  const std::string& first_line() const { return first_line_; }

 private:
  FILE* pipe_ = nullptr;
  std::string first_line_;
  int port_ = 0;
};

const fs::path kFera = fs::path(FV_SHARED_DIR) / "data/fera/FERA2025_08_29_10_30_23_False.csv";

TEST(RtdeCliTest, CaptureAFeraTraceServedByFakeRobot) {
  auto source = io::ReadTrialCsv(kFera);
  ASSERT_TRUE(source.has_value()) << source.error().ToString();
  const fs::path dir = fs::path(::testing::TempDir()) / "fv_rtde_cli";
  fs::remove_all(dir);
  FakeRobotProcess robot("--trace " + kFera.string() + " --accelerated --split --text-every 9 --clients 1");
  ASSERT_GT(robot.port(), 0) << robot.first_line();
  EXPECT_THAT(robot.first_line(), HasSubstr("controller 5.12.2.0"));
  const CommandResult run = Execute(std::string(FV_BINARY) + " capture --robot 127.0.0.1:" +
                          std::to_string(robot.port()) + " --seconds 2 --out " +
                          (dir / "recaptured_False.csv").string());
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_THAT(run.output, HasSubstr("captured 1000 samples"));
  EXPECT_THAT(run.output, HasSubstr("1000 samples, 0 missing"));
  EXPECT_THAT(robot.Finish(), HasSubstr("served 1 client(s)"));

  auto back = io::ReadTrialCsv(dir / "recaptured_False.csv");
  ASSERT_TRUE(back.has_value()) << back.error().ToString();
  ASSERT_EQ(back->num_samples(), source->num_samples());
  ASSERT_EQ(back->channel_names, source->channel_names);
  for (size_t c = 0; c < source->channels.size(); ++c) {
    for (size_t i = 0; i < source->num_samples(); ++i) {
      ASSERT_EQ(std::bit_cast<uint64_t>(back->channels[c][i]),
                std::bit_cast<uint64_t>(source->channels[c][i]))
          << source->channel_names[c] << "[" << i << "]";
    }
  }
  fs::remove_all(dir);
}

TEST(RtdeCliTest, ErrorsAreClearAndExitNonZero) {
  FakeRobotProcess cb3("--trace " + kFera.string() + " --accelerated --cb3 --clients 2");
  ASSERT_GT(cb3.port(), 0) << cb3.first_line();
  const std::string robot = " capture --robot 127.0.0.1:" + std::to_string(cb3.port());
  const CommandResult too_fast = Execute(std::string(FV_BINARY) + robot + " --out /tmp/never.csv");
  EXPECT_EQ(too_fast.exit_code, 2) << too_fast.output;
  EXPECT_THAT(too_fast.output, HasSubstr("which streams at most 125 Hz"));
  const CommandResult gaps = Execute(std::string(FV_BINARY) + robot + " --frequency 125 --trigger bit:200 --out /tmp/never.csv");
  EXPECT_EQ(gaps.exit_code, 2) << gaps.output;
  EXPECT_THAT(gaps.output, HasSubstr("trigger 'bit:200': index '200' is not in 0..127"));
  const CommandResult out = Execute(std::string(FV_BINARY) + robot + " --frequency 125 --out /tmp/never.txt");
  EXPECT_EQ(out.exit_code, 2) << out.output;
  EXPECT_THAT(out.output, HasSubstr("expected a file name ending in .csv"));
  // The second client: drop_every is not set, so end the fake by one more good capture.
  const fs::path file = fs::path(::testing::TempDir()) / "fv_rtde_cb3.csv";
  const CommandResult ok = Execute(std::string(FV_BINARY) + robot + " --frequency 125 --seconds 0.4 --out " + file.string());
  EXPECT_EQ(ok.exit_code, 0) << ok.output;
  EXPECT_THAT(ok.output, HasSubstr("captured 50 samples"));
  fs::remove(file);
}

}  // namespace
}  // namespace forceverify
