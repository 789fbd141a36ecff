// Helpers for the service tests: synthetic insertion traces (no real data), request bodies,
// a service on an ephemeral loopback port with a fresh store.
#pragma once

#include <httplib.h>

#include <atomic>
#include <cmath>
#include <filesystem>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include "forceverify/service.h"
#include "forceverify/store.h"

namespace forceverify::testing {

inline constexpr char kToken[] = "test-token-0123456789";

// fz of a synthetic insertion, N: a contact ramp, then (positive) a sharp snap-in peak
// at 60 % of the trace or (negative) a slow rise that keeps climbing (jammed).
inline std::vector<double> SyntheticFz(std::mt19937_64& rng, bool positive, int n = 1000) {
  std::normal_distribution<double> noise(0.0, 0.3);
  std::uniform_real_distribution<double> jitter(-0.03, 0.03);
  const double shift = jitter(rng);
  std::vector<double> fz(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / n + shift;
    double f = -5.0 - 10.0 / (1.0 + std::exp(-(t - 0.3) * 40.0));
    if (positive) {
      f -= 25.0 * std::exp(-std::pow((t - 0.6) / 0.03, 2.0));
      f += 8.0 / (1.0 + std::exp(-(t - 0.65) * 60.0));
    } else {
      f -= 30.0 * std::max(0.0, t - 0.5);
    }
    fz[static_cast<size_t>(i)] = f + noise(rng);
  }
  return fz;
}

inline std::string SubmitBody(const std::vector<double>& fz, double rate = 500.0) {
  nlohmann::json j = {{"samples", {{"fz", fz}}}, {"sample_rate_hz", rate}, {"start_time_s", 1765620000.0}};
  return j.dump();
}

inline std::string LabelBody(bool positive, std::string_view source = "height_check") {
  return nlohmann::json({{"label", positive ? "positive" : "negative"}, {"source", source}}).dump();
}

inline httplib::Headers Auth(std::string_view token = kToken) {
  return {{"Authorization", "Bearer " + std::string(token)}};
}

inline std::filesystem::path FreshPath(std::string_view name) {
  static std::atomic<int> counter{0};
  auto dir = std::filesystem::temp_directory_path() /
             ("fv-service-" + std::to_string(::getpid()) + "-" + std::to_string(counter++));
  std::filesystem::create_directories(dir);
  return dir / std::string(name);
}

inline ServiceOptions TestOptions() {
  ServiceOptions o;
  o.port = 0;
  o.token = kToken;
  o.tasks[0].name = "peg";
  o.tasks[0].verifier.bootstrap_min_total = 20;
  o.log = [](std::string_view) {};
  return o;
}

// A running service on 127.0.0.1:<ephemeral> with a client on it.
struct RunningService {
  std::unique_ptr<Service> service;
  std::unique_ptr<httplib::Client> client;
  std::vector<std::string> log;
  std::mutex log_mu;

  static std::unique_ptr<RunningService> Start(ServiceOptions options, const std::filesystem::path& db) {
    auto rs = std::make_unique<RunningService>();
    options.log = [raw = rs.get()](std::string_view line) {
      std::lock_guard lock(raw->log_mu);
      raw->log.emplace_back(line);
    };
    auto created = Service::Create(std::move(options), db);
    if (!created) {
      ADD_FAILURE() << created.error().ToString();
      return nullptr;
    }
    rs->service = std::move(*created);
    auto started = rs->service->Start();
    if (!started) {
      ADD_FAILURE() << started.error().ToString();
      return nullptr;
    }
    rs->client = std::make_unique<httplib::Client>("127.0.0.1", rs->service->port());
    rs->client->set_keep_alive(true);
    rs->client->set_tcp_nodelay(true);
    return rs;
  }
};

inline nlohmann::json Json(const httplib::Result& r) {
  if (!r) return nullptr;
  return nlohmann::json::parse(r->body, nullptr, false);
}

}  // namespace forceverify::testing
