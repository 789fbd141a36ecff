// The HTTP API end to end on loopback: bootstrap -> decisions, labels and the token,
// bad input (4xx, nothing stored), restart from the store, stats and metrics.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>

#include <regex>
#include <sstream>

#include <fmt/format.h>

#include <gtest/gtest.h>

#include "service/request.h"
#include "service_test_util.h"

namespace forceverify {
namespace {

using nlohmann::json;
using namespace forceverify::testing;

// Sends `request` as is on a fresh loopback connection and returns everything read back.
std::string RawRequest(int port, std::string_view request) {
  int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (fd < 0 || ::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) return "connect failed";
  timeval tv{5, 0};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  (void)::send(fd, request.data(), request.size(), MSG_NOSIGNAL);
  std::string out;
  char buf[4096];
  for (ssize_t n; (n = ::recv(fd, buf, sizeof buf, 0)) > 0;) out.append(buf, static_cast<size_t>(n));
  ::close(fd);
  return out;
}

int64_t TotalTrials(httplib::Client& c) {
  auto r = c.Get("/v1/tasks/peg/trials?limit=1");
  EXPECT_TRUE(r);
  if (!r) return -1;
  EXPECT_EQ(r->status, 200) << r->body;
  return Json(r)["total"].get<int64_t>();
}

// Submits `n` trials alternating positive/negative and labels those that need it.
std::vector<json> Feed(httplib::Client& c, std::mt19937_64& rng, int n, bool label = true) {
  std::vector<json> out;
  for (int i = 0; i < n; ++i) {
    const bool positive = i % 2 == 0;
    auto r = c.Post("/v1/tasks/peg/trials", SubmitBody(SyntheticFz(rng, positive)), "application/json");
    EXPECT_TRUE(r);
    if (!r) return out;
    EXPECT_EQ(r->status, 201) << r->body;
    json j = Json(r);
    j["truth"] = positive;
    if (label && j["verify_required"].get<bool>()) {
      auto l = c.Post(fmt::format("/v1/trials/{}/label", j["trial_id"].get<int64_t>()), Auth(),
                      LabelBody(positive), "application/json");
      EXPECT_TRUE(l);
      if (l) EXPECT_EQ(l->status, 201) << l->body;
    }
    out.push_back(std::move(j));
  }
  return out;
}

TEST(ServiceApi, HealthListsTasks) {
  auto s = RunningService::Start(TestOptions(), FreshPath("cell.db"));
  ASSERT_TRUE(s);
  auto r = s->client->Get("/v1/health");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(Json(r)["status"], "ok");
  EXPECT_EQ(Json(r)["tasks"], json::array({"peg"}));
  EXPECT_EQ(r->get_header_value("Content-Type"), "application/json");
}

TEST(ServiceApi, BootstrapVerifiesEverythingThenDecides) {
  auto s = RunningService::Start(TestOptions(), FreshPath("cell.db"));
  ASSERT_TRUE(s);
  std::mt19937_64 rng(7);
  auto boot = Feed(*s->client, rng, 20);
  for (const json& j : boot) {
    EXPECT_EQ(j["verdict"], "uncertain") << j.dump();
    EXPECT_TRUE(j["verify_required"].get<bool>());
    EXPECT_FALSE(j["reason"].get<std::string>().empty());
  }
  auto stats = Json(s->client->Get("/v1/tasks/peg/stats"));
  EXPECT_EQ(stats["counters"]["base_size"], 20);
  EXPECT_EQ(stats["counters"]["bootstrapping"], false);
  auto after = Feed(*s->client, rng, 40);
  int decided = 0, wrong = 0;
  for (const json& j : after) {
    ASSERT_TRUE(j["verdict"] == "positive" || j["verdict"] == "negative" || j["verdict"] == "uncertain");
    EXPECT_EQ(j["verify_required"].get<bool>(), j["verdict"] == "uncertain");
    EXPECT_EQ(j["k"], j["verdict"] == "uncertain" && j["k"] == 0 ? 0 : 11);
    if (j["verdict"] != "uncertain") {
      ++decided;
      wrong += (j["verdict"] == "positive") != j["truth"].get<bool>();
    }
  }
  EXPECT_GE(decided, 10);  // the two synthetic classes are far apart
  EXPECT_EQ(wrong, 0);
  stats = Json(s->client->Get("/v1/tasks/peg/stats"));
  EXPECT_EQ(stats["counters"]["submitted"], 60);
  EXPECT_EQ(stats["counters"]["decided"], decided);
  EXPECT_EQ(stats["verifications_skipped"], decided);
  EXPECT_DOUBLE_EQ(stats["seconds_saved"].get<double>(), 5.0 * decided);
  EXPECT_EQ(stats["counters"]["base_size"], 60 - decided);
  EXPECT_EQ(stats["counters"]["pending_verification"], 0);
  // Window of the last 100 (all 60): uncertain share = (60 - decided) / 60.
  EXPECT_EQ(stats["window"]["size"], 60);
  EXPECT_DOUBLE_EQ(stats["window"]["uncertain_share"].get<double>(), (60.0 - decided) / 60.0);
  EXPECT_DOUBLE_EQ(stats["window"]["mean_cycle_time_s"].get<double>(), 45.0 - 5.0 * decided / 60.0);
  EXPECT_TRUE(stats["window"]["precision"].is_null());  // no audited decided trial yet
  EXPECT_EQ(stats["series"]["trial_id"].size(), 60u);
  EXPECT_EQ(stats["latest"].size(), 12u);
  EXPECT_EQ(stats["latest"][0]["trial_id"], after.back()["trial_id"]);
  EXPECT_EQ(stats["latest"][0]["features"].size(), 100u);
  // Audit labels of decided trials give the window precision.
  int audited = 0;
  for (const json& j : after) {
    if (j["verdict"] == "positive" && audited < 5) {
      auto l = s->client->Post(fmt::format("/v1/trials/{}/label", j["trial_id"].get<int64_t>()), Auth(),
                               LabelBody(j["truth"].get<bool>(), "operator"), "application/json");
      ASSERT_TRUE(l);
      EXPECT_EQ(l->status, 201) << l->body;
      EXPECT_EQ(Json(l)["joined_base"], false);
      ++audited;
    }
  }
  stats = Json(s->client->Get("/v1/tasks/peg/stats"));
  EXPECT_EQ(stats["counters"]["audit_labels"], audited);
  EXPECT_EQ(stats["counters"]["tp"], audited);
  EXPECT_DOUBLE_EQ(stats["window"]["precision"].get<double>(), 1.0);
  EXPECT_EQ(stats["counters"]["base_size"], 60 - decided);  // audits do not join the base
}

TEST(ServiceApi, LabelNeedsTheTokenAndIsRefusedOtherwise) {
  auto s = RunningService::Start(TestOptions(), FreshPath("cell.db"));
  ASSERT_TRUE(s);
  std::mt19937_64 rng(1);
  auto trials = Feed(*s->client, rng, 1, /*label=*/false);
  ASSERT_EQ(trials.size(), 1u);
  const int64_t id = trials[0]["trial_id"];
  const std::string path = fmt::format("/v1/trials/{}/label", id);
  auto none = s->client->Post(path, LabelBody(true), "application/json");
  ASSERT_TRUE(none);
  EXPECT_EQ(none->status, 401);
  EXPECT_EQ(Json(none)["error"]["code"], "Unauthenticated");
  auto wrong = s->client->Post(path, Auth("test-token-0123456788"), LabelBody(true), "application/json");
  ASSERT_TRUE(wrong);
  EXPECT_EQ(wrong->status, 403);
  auto prefix = s->client->Post(path, Auth("test-token"), LabelBody(true), "application/json");
  ASSERT_TRUE(prefix);
  EXPECT_EQ(prefix->status, 403);
  {
    std::lock_guard lock(s->log_mu);
    ASSERT_EQ(s->log.size(), 3u);
    EXPECT_NE(s->log[0].find("no bearer token"), std::string::npos) << s->log[0];
    EXPECT_NE(s->log[1].find("wrong token"), std::string::npos) << s->log[1];
  }
  // Nothing stored.
  EXPECT_TRUE(Json(s->client->Get(fmt::format("/v1/trials/{}", id)))["label"].is_null());
  auto ok = s->client->Post(path, Auth(), LabelBody(true), "application/json");
  ASSERT_TRUE(ok);
  EXPECT_EQ(ok->status, 201) << ok->body;
  EXPECT_EQ(Json(ok)["joined_base"], true);
  auto got = Json(s->client->Get(fmt::format("/v1/trials/{}", id)));
  EXPECT_EQ(got["label"]["label"], "positive");
  EXPECT_EQ(got["label"]["source"], "height_check");
  // A retry of the same label is idempotent; a different second label is a conflict.
  auto retry = s->client->Post(path, Auth(), LabelBody(true), "application/json");
  ASSERT_TRUE(retry);
  EXPECT_EQ(retry->status, 200);
  EXPECT_EQ(Json(retry)["duplicate"], true);
  auto second = s->client->Post(path, Auth(), LabelBody(false), "application/json");
  ASSERT_TRUE(second);
  EXPECT_EQ(second->status, 409) << second->body;
  EXPECT_EQ(Json(second)["error"]["code"], "Conflict");
  EXPECT_EQ(Json(s->client->Get(fmt::format("/v1/trials/{}", id)))["label"]["label"], "positive");
  auto stats = Json(s->client->Get("/v1/tasks/peg/stats"));
  EXPECT_EQ(stats["counters"]["labels"], 1);
  EXPECT_EQ(stats["counters"]["base_size"], 1);
  // Unknown and malformed trial ids.
  auto unknown = s->client->Post("/v1/trials/999999/label", Auth(), LabelBody(true), "application/json");
  ASSERT_TRUE(unknown);
  EXPECT_EQ(unknown->status, 404) << unknown->body;
  auto bad = s->client->Post("/v1/trials/abc/label", Auth(), LabelBody(true), "application/json");
  ASSERT_TRUE(bad);
  EXPECT_EQ(bad->status, 400);
  EXPECT_NE(Json(bad)["error"]["message"].get<std::string>().find("'abc'"), std::string::npos);
}

TEST(ServiceApi, BadInputIsA4xxNamingTheFaultAndStoresNothing) {
  auto options = TestOptions();
  options.max_body_bytes = 64 * 1024;
  auto s = RunningService::Start(options, FreshPath("cell.db"));
  ASSERT_TRUE(s);
  std::mt19937_64 rng(3);
  Feed(*s->client, rng, 1);  // fixes the task's length to 1000 samples
  ASSERT_EQ(TotalTrials(*s->client), 1);
  std::vector<double> fz = SyntheticFz(rng, true);
  std::string good = SubmitBody(fz);
  std::string nan_string = good;
  nan_string.replace(nan_string.find('[') + 1, 0, "\"NaN\",");
  std::vector<double> short_fz(fz.begin(), fz.begin() + 999);
  struct Case {
    std::string name, body;
    int status;
    std::string message_part;
  };
  const std::vector<Case> cases = {
      {"empty", "", 400, "empty"},
      {"malformed", "{\"samples\": [1, 2", 400, "malformed JSON"},
      {"not an object", "[1,2,3]", 400, "expected a JSON object"},
      {"NaN literal", "{\"samples\": [NaN], \"sample_rate_hz\": 500}", 400, "malformed JSON"},
      {"overflow", "{\"samples\": [1e400], \"sample_rate_hz\": 500}", 400, "malformed JSON"},
      {"NaN string", nan_string, 400, "samples.fz[0]: expected a number, got string \"NaN\""},
      {"huge", SubmitBody(std::vector<double>(1000, 1e300)), 400, "outside the sane range"},
      {"wrong type", "{\"samples\": {\"fz\": \"abc\"}, \"sample_rate_hz\": 500}", 400, "samples.fz: expected an array"},
      {"no rate", "{\"samples\": [1,2,3]}", 400, "sample_rate_hz: missing"},
      {"rate as string", "{\"samples\": [1], \"sample_rate_hz\": \"500\"}", 400, "sample_rate_hz: expected a number"},
      {"wrong rate", SubmitBody(fz, 1000.0), 400, "1000 Hz, but task 'peg' takes 500 Hz"},
      {"wrong length", SubmitBody(short_fz), 400, "999 samples, but task 'peg' takes 1000"},
      {"no fz", "{\"samples\": {\"fx\": [1]}, \"sample_rate_hz\": 500}", 400, "samples.fz: missing"},
      {"unequal channels", "{\"samples\": {\"fz\": [1, 2], \"fx\": [1]}, \"sample_rate_hz\": 500}", 400,
       "samples.fz: 2 samples, but samples.fx has 1"},
      {"bad channel name", "{\"samples\": {\"FZ;drop\": [1]}, \"sample_rate_hz\": 500}", 400, "channel name"},
      {"unknown field", "{\"samples\": [1], \"sample_rate_hz\": 500, \"path\": \"/etc/passwd\"}", 400,
       "unknown field"},
      {"deep", std::string(100, '[') + std::string(100, ']'), 400, "nested deeper"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    auto r = s->client->Post("/v1/tasks/peg/trials", c.body, "application/json");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, c.status) << r->body;
    json j = Json(r);
    ASSERT_TRUE(j.is_object()) << r->body;
    EXPECT_NE(j["error"]["message"].get<std::string>().find(c.message_part), std::string::npos)
        << j["error"]["message"];
  }
  // Oversize: cpp-httplib discards the body (not kept in memory) and answers 413.
  {
    auto reply = RawRequest(s->service->port(), "POST /v1/tasks/peg/trials HTTP/1.1\r\nHost: x\r\n"
                                                "Content-Type: application/json\r\nContent-Length: 70000\r\n"
                                                "Connection: close\r\n\r\n" + std::string(70000, ' '));
    EXPECT_TRUE(reply.starts_with("HTTP/1.1 413")) << reply;
    EXPECT_NE(reply.find("larger than 65536 bytes"), std::string::npos) << reply;
  }
  auto unknown_task = s->client->Post("/v1/tasks/nope/trials", good, "application/json");
  ASSERT_TRUE(unknown_task);
  EXPECT_EQ(unknown_task->status, 404);
  EXPECT_EQ(Json(unknown_task)["error"]["code"], "NotFound");
  auto unknown_trial = s->client->Get("/v1/trials/424242");
  ASSERT_TRUE(unknown_trial);
  EXPECT_EQ(unknown_trial->status, 404);
  auto no_route = s->client->Get("/v1/nothing");
  ASSERT_TRUE(no_route) << httplib::to_string(no_route.error());
  EXPECT_EQ(no_route->status, 404);
  EXPECT_EQ(Json(no_route)["error"]["code"], "NotFound");
  auto bad_limit = s->client->Get("/v1/tasks/peg/trials?limit=-3");
  ASSERT_TRUE(bad_limit);
  EXPECT_EQ(bad_limit->status, 400);
  // A label body with wrong fields, with the token.
  auto bad_label = s->client->Post("/v1/trials/1/label", Auth(), "{\"label\": \"maybe\"}", "application/json");
  ASSERT_TRUE(bad_label);
  EXPECT_EQ(bad_label->status, 400);
  EXPECT_NE(Json(bad_label)["error"]["message"].get<std::string>().find("\"maybe\""), std::string::npos);
  EXPECT_EQ(TotalTrials(*s->client), 1);
  // And the service keeps serving.
  auto r = s->client->Post("/v1/tasks/peg/trials", good, "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 201);
  EXPECT_EQ(TotalTrials(*s->client), 2);
}

TEST(ServiceApi, RestartRebuildsEveryTaskFromTheStore) {
  const auto db = FreshPath("cell.db");
  auto options = TestOptions();
  TaskConfig second = options.tasks[0];
  second.name = "screw";
  options.tasks.push_back(second);
  json before;
  int64_t pending_id = 0;
  std::mt19937_64 rng(11);
  {
    auto s = RunningService::Start(options, db);
    ASSERT_TRUE(s);
    // One uncertain (bootstrap) trial left unlabelled: it must still await its label after
    // the restart.
    auto first = Feed(*s->client, rng, 1, /*label=*/false);
    ASSERT_EQ(first[0]["verify_required"], true);
    pending_id = first[0]["trial_id"];
    Feed(*s->client, rng, 50);
    auto screw = s->client->Post("/v1/tasks/screw/trials", SubmitBody(SyntheticFz(rng, true)), "application/json");
    ASSERT_TRUE(screw);
    EXPECT_EQ(screw->status, 201);
    before = Json(s->client->Get("/v1/tasks/peg/stats"));
    s->service->Stop();
  }
  ASSERT_GT(pending_id, 0);
  auto s = RunningService::Start(options, db);
  ASSERT_TRUE(s);
  json after = Json(s->client->Get("/v1/tasks/peg/stats"));
  for (const char* key : {"submitted", "decided", "uncertain", "labels", "base_size", "pending_verification",
                          "processed", "refits", "positive_verdicts"}) {
    EXPECT_EQ(after["counters"][key], before["counters"][key]) << key;
  }
  EXPECT_EQ(after["window"], before["window"]);
  EXPECT_EQ(after["counters"]["pending_verification"], 1);
  EXPECT_EQ(Json(s->client->Get("/v1/tasks/screw/stats"))["counters"]["submitted"], 1);
  auto l = s->client->Post(fmt::format("/v1/trials/{}/label", pending_id), Auth(), LabelBody(true), "application/json");
  ASSERT_TRUE(l);
  EXPECT_EQ(l->status, 201) << l->body;
  EXPECT_EQ(Json(l)["joined_base"], true);
  EXPECT_EQ(Json(s->client->Get("/v1/tasks/peg/stats"))["counters"]["base_size"],
            before["counters"]["base_size"].get<int64_t>() + 1);
}

TEST(ServiceApi, ListsAndGetsTrials) {
  auto s = RunningService::Start(TestOptions(), FreshPath("cell.db"));
  ASSERT_TRUE(s);
  std::mt19937_64 rng(5);
  auto fed = Feed(*s->client, rng, 5);
  auto list = Json(s->client->Get("/v1/tasks/peg/trials?offset=1&limit=2"));
  EXPECT_EQ(list["total"], 5);
  ASSERT_EQ(list["trials"].size(), 2u);
  EXPECT_EQ(list["trials"][0]["trial_id"], fed[1]["trial_id"]);
  EXPECT_EQ(list["trials"][0]["decision"]["verdict"], "uncertain");
  EXPECT_EQ(list["trials"][0]["label"]["label"], "negative");
  auto one = Json(s->client->Get(fmt::format("/v1/trials/{}?samples=true", fed[0]["trial_id"].get<int64_t>())));
  EXPECT_EQ(one["task"], "peg");
  EXPECT_EQ(one["num_samples"], 1000);
  ASSERT_EQ(one["samples"]["fz"].size(), 1000u);
}

TEST(ServiceApi, MetricsAreValidPrometheusText) {
  auto s = RunningService::Start(TestOptions(), FreshPath("cell.db"));
  ASSERT_TRUE(s);
  std::mt19937_64 rng(2);
  Feed(*s->client, rng, 3);
  auto r = s->client->Get("/metrics");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_NE(r->get_header_value("Content-Type").find("text/plain"), std::string::npos);
  const std::regex sample(R"(^[a-z_]+(\{[a-z_]+="[^"]*"(,[a-z_]+="[^"]*")*\})? (-?[0-9.e+-]+|NaN)$)");
  const std::regex type(R"(^# (TYPE [a-z_]+ (counter|gauge|histogram)|HELP .*)$)");
  std::istringstream in(r->body);
  std::string line;
  int samples = 0;
  while (std::getline(in, line)) {
    EXPECT_TRUE(std::regex_match(line, sample) || std::regex_match(line, type)) << line;
    samples += line[0] != '#';
  }
  EXPECT_GT(samples, 20);
  EXPECT_NE(r->body.find("forceverify_trials_total{task=\"peg\",verdict=\"uncertain\"} 3\n"), std::string::npos);
  EXPECT_NE(r->body.find("forceverify_decision_seconds_count 3\n"), std::string::npos);
  EXPECT_NE(r->body.find("forceverify_labels_total{task=\"peg\"} 3\n"), std::string::npos);
}

TEST(ServiceConfig, ParsesTasksAndNamesTheFault) {
  auto ok = ParseServiceConfig(R"(
[service]
port = 9000
token = "abcdefgh12"
[tasks.peg]
sample_rate_hz = 500.0
num_samples = 1000
rule = "lvalue:90"
features = "axis=fz savgol=15:2 reduce=10"
[tasks.screw]
k = 7
refit = "immediate"
)", "cell.toml");
  ASSERT_TRUE(ok) << ok.error().ToString();
  EXPECT_EQ(ok->port, 9000);
  ASSERT_EQ(ok->tasks.size(), 2u);
  EXPECT_EQ(ok->tasks[0].name, "peg");
  EXPECT_EQ(ok->tasks[0].num_samples, 1000);
  EXPECT_EQ(ok->tasks[0].verifier.rule, "lvalue:90");
  EXPECT_EQ(ok->tasks[1].verifier.k, 7);
  EXPECT_EQ(ok->tasks[1].verifier.refit, RefitPolicy::kImmediate);
  EXPECT_TRUE(ok->Validate());

  auto typo = ParseServiceConfig("[tasks.peg]\nrul = \"lvalue:90\"\n", "cell.toml");
  ASSERT_FALSE(typo);
  EXPECT_NE(typo.error().message.find("cell.toml:2: tasks.peg.rul: unknown key"), std::string::npos)
      << typo.error().message;
  auto type = ParseServiceConfig("[service]\nport = \"80\"\n", "cell.toml");
  ASSERT_FALSE(type);
  EXPECT_EQ(type.error().message, "cell.toml:2: service.port: expected an integer");
  auto syntax = ParseServiceConfig("[service\n", "cell.toml");
  ASSERT_FALSE(syntax);
  EXPECT_NE(syntax.error().message.find("cell.toml:1:"), std::string::npos);

  ServiceOptions remote = TestOptions();
  remote.bind = "0.0.0.0";
  ASSERT_FALSE(remote.Validate());
  EXPECT_NE(remote.Validate().error().message.find("--allow-remote"), std::string::npos);
  remote.allow_remote = true;
  EXPECT_TRUE(remote.Validate());
  ServiceOptions no_token = TestOptions();
  no_token.token = "";
  ASSERT_FALSE(no_token.Validate());
  EXPECT_NE(no_token.Validate().error().message.find("token"), std::string::npos);
}

TEST(ServiceSecurity, ConstantTimeEquals) {
  EXPECT_TRUE(ConstantTimeEquals("secret-token", "secret-token"));
  EXPECT_FALSE(ConstantTimeEquals("secret-token", "secret-tokeN"));
  EXPECT_FALSE(ConstantTimeEquals("secret-token", "secret-token2"));
  EXPECT_FALSE(ConstantTimeEquals("secret-token", "secret"));
  EXPECT_FALSE(ConstantTimeEquals("", "x"));
  EXPECT_TRUE(ConstantTimeEquals("", ""));
  std::string with_nul("ab\0c", 4);
  EXPECT_FALSE(ConstantTimeEquals(with_nul, "ab"));
}

}  // namespace
}  // namespace forceverify
