// Minimal C++ client of `forceverify serve`: what the robot PC runs after an insertion.
// Reads one per-trial CSV (Timestamp,FX_Base,FY_Base,FZ_Base,...), submits it, and when the
// service asks for verification, runs the height check (here: the label given on the command
// line) and posts its result with the token.
//
//   g++ -std=c++20 -O2 examples/client.cc -o fv-client -lpthread
//   FV_TOKEN=secret ./fv-client trial.csv [positive|negative] [--host 127.0.0.1 --port 8470 --task default]
//
// Header-only dependencies (Debian: libcpp-httplib-dev, nlohmann-json3-dev).
#include <httplib.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s trial.csv [positive|negative] [--host H] [--port P] [--task T]\n", argv[0]);
    return 2;
  }
  std::string file = argv[1], height_check, host = "127.0.0.1", task = "default";
  int port = 8470;
  for (int i = 2; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--host" && i + 1 < argc) host = argv[++i];
    else if (a == "--port" && i + 1 < argc) port = std::atoi(argv[++i]);
    else if (a == "--task" && i + 1 < argc) task = argv[++i];
    else height_check = a;
  }
  // Columns of the per-trial CSV: Timestamp, FX_Base, FY_Base, FZ_Base, MuX_Base, MuY_Base, MuZ_Base.
  std::ifstream in(file);
  if (!in) {
    std::fprintf(stderr, "%s: cannot open\n", file.c_str());
    return 1;
  }
  std::string line;
  std::getline(in, line);  // header
  const char* names[] = {"fx", "fy", "fz", "mx", "my", "mz"};
  std::vector<std::vector<double>> axes(6);
  std::vector<double> time;
  for (int row = 2; std::getline(in, line); ++row) {
    std::stringstream ss(line);
    std::string cell;
    std::vector<double> values;
    while (std::getline(ss, cell, ',')) values.push_back(std::strtod(cell.c_str(), nullptr));
    if (values.size() < 7) {
      std::fprintf(stderr, "%s:%d: expected >= 7 columns, got %zu\n", file.c_str(), row, values.size());
      return 1;
    }
    time.push_back(values[0]);
    for (int a = 0; a < 6; ++a) axes[a].push_back(values[a + 1]);
  }
  if (time.size() < 2) {
    std::fprintf(stderr, "%s: fewer than 2 samples\n", file.c_str());
    return 1;
  }
  const double rate = static_cast<double>(time.size() - 1) / (time.back() - time.front());
  nlohmann::json body = {{"sample_rate_hz", std::round(rate)}, {"trace_id", file}};
  for (int a = 0; a < 6; ++a) body["samples"][names[a]] = axes[a];

  httplib::Client client(host, port);
  client.set_connection_timeout(2);
  client.set_read_timeout(5);
  auto r = client.Post("/v1/tasks/" + task + "/trials", body.dump(), "application/json");
  // Anything but a verdict means: verify this insertion (never assume success).
  if (!r || r->status != 201) {
    std::fprintf(stderr, "no verdict (%s): verify this insertion\n",
                 r ? r->body.c_str() : httplib::to_string(r.error()).c_str());
    return 3;
  }
  auto verdict = nlohmann::json::parse(r->body);
  std::printf("trial %lld: %s (%d/%d positive votes)%s\n", verdict["trial_id"].get<long long>(),
              verdict["verdict"].get<std::string>().c_str(), verdict["positive_votes"].get<int>(),
              verdict["k"].get<int>(), verdict["verify_required"].get<bool>() ? ", verification required" : "");
  if (!verdict["verify_required"].get<bool>()) return 0;
  if (height_check.empty()) {
    std::printf("run the height check, then post its result: %s %s positive|negative\n", argv[0], file.c_str());
    return 0;
  }
  const char* token = std::getenv("FV_TOKEN");
  httplib::Headers auth = {{"Authorization", std::string("Bearer ") + (token ? token : "")}};
  nlohmann::json label = {{"label", height_check}, {"source", "height_check"}};
  auto l = client.Post("/v1/trials/" + std::to_string(verdict["trial_id"].get<long long>()) + "/label", auth,
                       label.dump(), "application/json");
  if (!l || (l->status != 201 && l->status != 200)) {
    std::fprintf(stderr, "label not recorded: %s\n", l ? l->body.c_str() : httplib::to_string(l.error()).c_str());
    return 1;
  }
  std::printf("label recorded: %s\n", l->body.c_str());
  return 0;
}
