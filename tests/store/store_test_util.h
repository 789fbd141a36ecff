// Helpers shared by the store tests: temporary folders and synthetic traces.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "forceverify/trace.h"

namespace forceverify::testing {

// A fresh empty folder under the test temp dir, removed by the destructor.
class TempDir {
 public:
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = std::filesystem::temp_directory_path() /
            ("fv_store_" + std::to_string(::getpid()) + "_" + info->test_suite_name() + "_" +
             info->name());
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() { std::filesystem::remove_all(path_); }
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

// Six force-torque channels plus tcp_z of random doubles (full mantissas, some special
// values) so a bit-exact round trip is a real test.
inline Trace RandomTrace(const std::string& id, size_t samples, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-50.0, 50.0);
  Trace t;
  t.id = id;
  t.sample_rate_hz = 500.0;
  t.start_time_s = 1.7e9 + static_cast<double>(seed) * 0.123456789;
  for (const char* name : {"fx", "fy", "fz", "mx", "my", "mz", "tcp_z"}) {
    std::vector<double> v(samples);
    for (double& x : v) x = u(rng);
    if (samples > 3) {
      v[0] = -0.0;
      v[1] = 4.9406564584124654e-324;  // smallest denormal
      v[2] = 1.0 / 3.0;
    }
    t.channel_names.push_back(name);
    t.channels.push_back(std::move(v));
  }
  return t;
}

}  // namespace forceverify::testing
