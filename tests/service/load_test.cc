// The bundled load client: 16 concurrent keep-alive clients on loopback submit trials and
// post labels (the verification result when asked for, plus audit labels) against a base
// of 10k trials, for FV_LOAD_SECONDS (default 5 s in CI; 60 s for docs/BENCHMARKS.md):
//   FV_LOAD_SECONDS=60 build/tests/fv_service_tests --gtest_filter=ServiceLoad.*
// Asserts no errors and no lost labels (every acknowledged label is read back from the
// store afterwards). Prints p50/p99 latencies; never asserts wall-clock time.
#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <thread>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "service_test_util.h"

namespace forceverify {
namespace {

using nlohmann::json;
using namespace forceverify::testing;
using Clock = std::chrono::steady_clock;

int EnvInt(const char* name, int fallback) {
  const char* v = std::getenv(name);
  return v && *v ? std::atoi(v) : fallback;
}

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  size_t i = static_cast<size_t>(std::ceil(p / 100.0 * static_cast<double>(v.size()))) - 1;
  return v[std::min(i, v.size() - 1)];
}

TEST(ServiceLoad, SixteenClientsNoErrorsNoLostLabels) {
  const int seconds = EnvInt("FV_LOAD_SECONDS", 5);
  const int base = EnvInt("FV_LOAD_BASE", 10000);
  const int clients = EnvInt("FV_LOAD_CLIENTS", 16);
  const auto db = FreshPath("load.db");
  ServiceOptions options = TestOptions();
  std::mt19937_64 rng(42);
  // The base: `base` labelled trials imported in one transaction.
  {
    auto store = TrialStore::Open(db);
    ASSERT_TRUE(store) << store.error().ToString();
    auto task_id = store->EnsureTask("peg", options.tasks[0].verifier.features);
    ASSERT_TRUE(task_id);
    std::vector<Trial> trials(static_cast<size_t>(base));
    for (int i = 0; i < base; ++i) {
      Trial& t = trials[static_cast<size_t>(i)];
      const bool positive = i % 2 == 0;
      t.trace.id = fmt::format("base-{}", i);
      ASSERT_TRUE(t.trace.SetChannel("fz", SyntheticFz(rng, positive)));
      t.label = positive ? Label::kPositive : Label::kNegative;
    }
    auto ids = store->InsertTrials(*task_id, trials, LabelSource::kImport, "load test base");
    ASSERT_TRUE(ids) << ids.error().ToString();
  }
  const auto start_up = Clock::now();
  auto s = RunningService::Start(options, db);
  ASSERT_TRUE(s);
  const double startup_s = std::chrono::duration<double>(Clock::now() - start_up).count();
  ASSERT_EQ(Json(s->client->Get("/v1/tasks/peg/stats"))["counters"]["base_size"], base);

  // Pre-built bodies so the clients measure the service, not the generator.
  std::vector<std::pair<std::string, bool>> bodies;
  for (int i = 0; i < 64; ++i) bodies.emplace_back(SubmitBody(SyntheticFz(rng, i % 2 == 0)), i % 2 == 0);

  struct ClientResult {
    std::vector<double> submit_ms, label_ms;
    std::vector<std::pair<int64_t, bool>> acked_labels;
    int64_t errors = 0, submitted = 0;
    std::string first_error;
  };
  std::vector<ClientResult> results(static_cast<size_t>(clients));
  const auto deadline = Clock::now() + std::chrono::seconds(seconds);
  std::vector<std::thread> threads;
  for (int c = 0; c < clients; ++c) {
    threads.emplace_back([&, c] {
      ClientResult& out = results[static_cast<size_t>(c)];
      httplib::Client client("127.0.0.1", s->service->port());
      client.set_keep_alive(true);
      client.set_tcp_nodelay(true);
      auto fail = [&out](std::string what) {
        if (out.errors++ == 0) out.first_error = std::move(what);
      };
      for (int64_t n = c; Clock::now() < deadline; n += clients) {
        const auto& [body, truth] = bodies[static_cast<size_t>(n) % bodies.size()];
        auto t0 = Clock::now();
        auto r = client.Post("/v1/tasks/peg/trials", body, "application/json");
        out.submit_ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
        if (!r || r->status != 201) {
          fail(r ? fmt::format("submit: {} {}", r->status, r->body) : "submit: " + httplib::to_string(r.error()));
          continue;
        }
        ++out.submitted;
        json j = json::parse(r->body);
        const bool verify = j["verify_required"].get<bool>();
        if (!verify && n % 10 != 0) continue;  // label when asked, and audit every 10th decided
        const int64_t id = j["trial_id"].get<int64_t>();
        t0 = Clock::now();
        auto l = client.Post(fmt::format("/v1/trials/{}/label", id), Auth(),
                             LabelBody(truth, verify ? "height_check" : "operator"), "application/json");
        out.label_ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
        if (!l || l->status != 201) {
          fail(l ? fmt::format("label: {} {}", l->status, l->body) : "label: " + httplib::to_string(l.error()));
          continue;
        }
        out.acked_labels.emplace_back(id, truth);
      }
    });
  }
  for (auto& t : threads) t.join();
  json stats = Json(s->client->Get("/v1/tasks/peg/stats"));
  s->service->Stop();

  ClientResult all;
  for (auto& r : results) {
    all.submit_ms.insert(all.submit_ms.end(), r.submit_ms.begin(), r.submit_ms.end());
    all.label_ms.insert(all.label_ms.end(), r.label_ms.begin(), r.label_ms.end());
    all.acked_labels.insert(all.acked_labels.end(), r.acked_labels.begin(), r.acked_labels.end());
    all.errors += r.errors;
    all.submitted += r.submitted;
    if (all.first_error.empty()) all.first_error = r.first_error;
  }
  EXPECT_EQ(all.errors, 0) << all.first_error;
  EXPECT_GT(all.submitted, 0);

  // No lost labels: every acknowledged label is in the store, with its value.
  auto store = TrialStore::Open(db, StoreOpenOptions{.create_if_missing = false, .read_only = true});
  ASSERT_TRUE(store) << store.error().ToString();
  int64_t lost = 0;
  for (const auto& [id, truth] : all.acked_labels) {
    auto t = store->GetTrial(id);
    if (!t || !t->label || (t->label->label == Label::kPositive) != truth) ++lost;
  }
  EXPECT_EQ(lost, 0);
  auto task = store->GetTask("peg");
  ASSERT_TRUE(task);
  EXPECT_EQ(*store->CountTrials(task->id), base + all.submitted);
  EXPECT_EQ(stats["counters"]["submitted"], base + all.submitted);

  std::printf(
      "[load] %d clients, %d s, base %d (startup %.2f s): %lld submits (%.0f/s), %zu labels, %lld errors, %lld lost\n"
      "[load] submit ms p50 %.2f p99 %.2f max %.2f | label ms p50 %.2f p99 %.2f max %.2f\n"
      "[load] decided %lld, uncertain %lld of the submitted\n",
      clients, seconds, base, startup_s, static_cast<long long>(all.submitted),
      static_cast<double>(all.submitted) / seconds, all.acked_labels.size(), static_cast<long long>(all.errors),
      static_cast<long long>(lost), Percentile(all.submit_ms, 50), Percentile(all.submit_ms, 99),
      Percentile(all.submit_ms, 100), Percentile(all.label_ms, 50), Percentile(all.label_ms, 99),
      Percentile(all.label_ms, 100), static_cast<long long>(stats["counters"]["decided"].get<int64_t>()),
      static_cast<long long>(stats["counters"]["uncertain"].get<int64_t>() - base));
}

}  // namespace
}  // namespace forceverify
