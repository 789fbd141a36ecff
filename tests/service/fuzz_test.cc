// Property test of request parsing: seeded random mutations of valid bodies, thousands of
// cases, fed to the parsers directly and to a running service. Properties: no crash, only
// 2xx/4xx, every error is a JSON {error: {code, message}} with a message, and exactly the
// accepted submissions are stored.
#include <random>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "service/request.h"
#include "service_test_util.h"

namespace forceverify {
namespace {

using nlohmann::json;
using namespace forceverify::testing;

constexpr uint64_t kSeed = 20261213;
const std::vector<std::string> kTokens = {
    "NaN", "Infinity", "-Infinity", "1e400", "-1e400", "1e308", "1e-400", "-0", "0x10", "00", "1.", ".5",
    "null", "true", "false", "\"", "\\", "\\u0000", "\\ud800", "\xff", "\xc3\x28", "{", "}", "[", "]",
    ",", ":", "\"fz\"", "\"fx\"", "\"samples\"", "\"sample_rate_hz\"", "[[[[[[[[[[", "9999999999999999999999",
    "-9223372036854775809", "\"label\"", "\"positive\"", "\"operator\"", " ", "\n", "\t"};

std::string Mutate(std::string s, std::mt19937_64& rng) {
  std::uniform_int_distribution<int> op_dist(0, 6);
  const int ops = 1 + static_cast<int>(rng() % 4);
  for (int o = 0; o < ops; ++o) {
    if (s.empty()) s = "{";
    std::uniform_int_distribution<size_t> pos(0, s.size() - 1);
    switch (op_dist(rng)) {
      case 0: s[pos(rng)] = static_cast<char>(rng() & 0xff); break;  // flip a byte
      case 1: s.insert(pos(rng), 1, static_cast<char>(rng() & 0xff)); break;
      case 2: {  // delete a range
        size_t p = pos(rng);
        s.erase(p, std::min<size_t>(s.size() - p, 1 + rng() % 16));
        break;
      }
      case 3: s.insert(pos(rng), kTokens[rng() % kTokens.size()]); break;
      case 4: {  // replace a number-looking run by a token
        size_t p = s.find_first_of("0123456789", pos(rng));
        if (p != std::string::npos) {
          size_t e = s.find_first_not_of("0123456789.e-", p);
          s.replace(p, (e == std::string::npos ? s.size() : e) - p, kTokens[rng() % kTokens.size()]);
        }
        break;
      }
      case 5: s.resize(pos(rng)); break;  // truncate
      case 6: {                           // duplicate a range
        size_t p = pos(rng);
        s.insert(p, s.substr(p, 1 + rng() % 32));
        break;
      }
    }
  }
  return s;
}

TaskConfig SmallTask() {
  TaskConfig t;
  t.name = "peg";
  t.num_samples = 40;
  t.verifier.features = *FeatureParams::Parse("axis=fz window=0:inf savgol=15:2 reduce=4");
  return t;
}

std::string ValidSubmit(std::mt19937_64& rng, int n) {
  std::vector<double> fz = SyntheticFz(rng, rng() % 2 == 0, n);
  std::vector<double> fx(fz.size(), 0.25);
  json j = {{"samples", {{"fz", fz}, {"fx", fx}}}, {"sample_rate_hz", 500}, {"trace_id", "t-1"}};
  return j.dump();
}

TEST(RequestFuzz, ParsersNeverCrashAndAcceptOnlyValidTraces) {
  std::mt19937_64 rng(kSeed);
  const TaskConfig task = SmallTask();
  int accepted = 0;
  for (int i = 0; i < 6000; ++i) {
    std::string body = Mutate(i % 3 == 2 ? LabelBody(rng() % 2 == 0) : ValidSubmit(rng, 40), rng);
    SCOPED_TRACE(fmt::format("case {}", i));
    auto trace = service::ParseSubmitBody(body, task, 40);
    if (trace) {
      ++accepted;
      ASSERT_EQ(trace->num_samples(), 40u);
      ASSERT_TRUE(trace->Channel(Axis::kFz).has_value());
      for (const auto& channel : trace->channels) {
        for (double x : channel) ASSERT_TRUE(std::isfinite(x) && std::fabs(x) <= task.max_abs_sample);
      }
    } else {
      ASSERT_EQ(trace.error().code, ErrorCode::kInvalidArgument);
      ASSERT_FALSE(trace.error().message.empty());
    }
    auto label = service::ParseLabelBody(body);
    if (!label) {
      ASSERT_EQ(label.error().code, ErrorCode::kInvalidArgument);
      ASSERT_FALSE(label.error().message.empty());
    }
  }
  // The mutations must leave some bodies valid, or the test would only probe the JSON parser.
  EXPECT_GT(accepted, 100);
  EXPECT_LT(accepted, 6000);
}

TEST(RequestFuzz, ServiceAnswersOnly2xxOr4xxAndStoresExactlyTheAccepted) {
  ServiceOptions options = TestOptions();
  options.tasks = {SmallTask()};
  options.max_body_bytes = 16 * 1024;
  auto s = RunningService::Start(options, FreshPath("fuzz.db"));
  ASSERT_TRUE(s);
  std::mt19937_64 rng(kSeed + 1);
  int created = 0, rejected = 0;
  std::vector<int64_t> ids;
  for (int i = 0; i < 1500; ++i) {
    SCOPED_TRACE(fmt::format("case {}", i));
    const bool label = i % 4 == 3 && !ids.empty();
    std::string body = Mutate(label ? LabelBody(rng() % 2 == 0) : ValidSubmit(rng, 40), rng);
    httplib::Result r = label ? s->client->Post(fmt::format("/v1/trials/{}/label", ids[rng() % ids.size()]),
                                                Auth(), body, "application/json")
                              : s->client->Post("/v1/tasks/peg/trials", body, "application/json");
    ASSERT_TRUE(r) << httplib::to_string(r.error());
    ASSERT_TRUE(r->status >= 200 && r->status < 500) << r->status << " " << r->body;
    json j = json::parse(r->body, nullptr, false);
    ASSERT_TRUE(j.is_object()) << r->body;
    if (r->status >= 400) {
      ++rejected;
      ASSERT_TRUE(j["error"]["code"].is_string()) << r->body;
      ASSERT_FALSE(j["error"]["message"].get<std::string>().empty());
    } else if (!label) {
      ++created;
      ASSERT_EQ(r->status, 201);
      ids.push_back(j["trial_id"].get<int64_t>());
      ASSERT_TRUE(j["verdict"] == "uncertain" || j["verdict"] == "positive" || j["verdict"] == "negative");
    }
  }
  EXPECT_GT(created, 20);
  EXPECT_GT(rejected, 500);
  auto list = Json(s->client->Get("/v1/tasks/peg/trials?limit=0"));
  EXPECT_EQ(list["total"], created);
  auto health = s->client->Get("/v1/health");
  ASSERT_TRUE(health);
  EXPECT_EQ(health->status, 200);
}

}  // namespace
}  // namespace forceverify
