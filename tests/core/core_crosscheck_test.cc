// Live cross-check on the real FERA traces: features and neighbours computed here equal what
// scipy/sklearn compute (tests/reference/crosscheck_core.py, run now with FV_PYTHON) on the
// same files, read in place from FV_SHARED_DIR/data/fera.
#include <gtest/gtest.h>

#include <charconv>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "forceverify/neighbors.h"
#include "forceverify/signal.h"

namespace forceverify {
namespace {

const std::string kFeraDir = std::string(FV_SHARED_DIR) + "/data/fera";

// Runs `command` and returns its stdout; fails the test on a non-zero exit.
std::string RunCommand(const std::string& command) {
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(command.c_str(), "r"), pclose);
  if (!pipe) {
    ADD_FAILURE() << "cannot run " << command;
    return {};
  }
  std::string out;
  char buf[65536];
  size_t got = 0;
  while ((got = fread(buf, 1, sizeof(buf), pipe.get())) > 0) out.append(buf, got);
  const int status = pclose(pipe.release());
  EXPECT_EQ(status, 0) << command;
  return out;
}

// The FZ_Base column of a per-trial CSV (a minimal reader so this test checks the numeric
// core alone, independent of the io loaders).
std::vector<double> ReadFz(const std::string& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in) << path;
  std::string line;
  std::getline(in, line);
  if (!line.empty() && line.back() == '\r') line.pop_back();
  int column = -1, c = 0;
  std::stringstream header(line);
  for (std::string field; std::getline(header, field, ','); ++c) {
    if (field == "FZ_Base") column = c;
  }
  EXPECT_GE(column, 0) << path << ": no FZ_Base column";
  std::vector<double> fz;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    size_t begin = 0;
    for (int i = 0; i < column; ++i) begin = line.find(',', begin) + 1;
    const size_t end = std::min(line.find(',', begin), line.size());
    double value = 0.0;
    const auto res = std::from_chars(line.data() + begin, line.data() + end, value);
    EXPECT_EQ(res.ec, std::errc()) << path << ": " << line;
    fz.push_back(value);
  }
  return fz;
}

TEST(FeraCrosscheck, FeaturesAndNeighboursEqualScipySklearnOnRealTraces) {
  ASSERT_TRUE(std::filesystem::is_directory(kFeraDir)) << kFeraDir;
  const std::string out = RunCommand(std::string(FV_PYTHON) + " " + FV_SOURCE_DIR +
                                     "/tests/reference/crosscheck_core.py --fera " + kFeraDir);
  const auto oracle = nlohmann::json::parse(out);
  const auto files = oracle["files"].get<std::vector<std::string>>();
  ASSERT_GE(files.size(), 20u);

  std::vector<Trace> traces;
  for (const auto& name : files) {
    Trace trace;
    trace.id = name;
    trace.sample_rate_hz = 500.0;
    auto fz = ReadFz(kFeraDir + "/" + name);
    ASSERT_EQ(fz.size(), 1000u) << name;
    ASSERT_TRUE(trace.SetChannel("fz", std::move(fz)));
    traces.push_back(std::move(trace));
  }

  std::vector<std::vector<double>> default_features;
  for (const auto& [text, expected_all] : oracle["features"].items()) {
    auto params = FeatureParams::Parse(text);
    ASSERT_TRUE(params) << params.error().ToString();
    EXPECT_EQ(params->ToString(), text);
    for (size_t t = 0; t < traces.size(); ++t) {
      auto features = ExtractFeatures(traces[t], *params);
      ASSERT_TRUE(features) << features.error().ToString();
      const auto expected = expected_all[t].get<std::vector<double>>();
      ASSERT_EQ(features->size(), expected.size()) << text << " " << files[t];
      for (size_t i = 0; i < expected.size(); ++i) {
        ASSERT_NEAR((*features)[i], expected[i], 1e-9) << text << " " << files[t] << " x" << i;
      }
      if (*params == FeatureParams{}) default_features.push_back(*features);
    }
  }
  ASSERT_EQ(default_features.size(), traces.size());

  for (const auto& run : oracle["knn"]) {
    auto metric = Metric::Parse(run["metric"].get<std::string>());
    ASSERT_TRUE(metric);
    const int k = run["k"];
    const size_t train = run["train"];
    NeighborIndex index(*metric, default_features.front().size());
    for (size_t i = 0; i < train; ++i) {
      ASSERT_TRUE(index.Add(static_cast<int64_t>(i), default_features[i],
                            files[i].ends_with("_True.csv") ? Label::kPositive : Label::kNegative));
    }
    for (size_t q = train; q < default_features.size(); ++q) {
      auto found = index.Search(default_features[q], k);
      ASSERT_TRUE(found);
      const auto indices = run["indices"][q - train].get<std::vector<size_t>>();
      const auto distances = run["distances"][q - train].get<std::vector<double>>();
      for (size_t r = 0; r < indices.size(); ++r) {
        EXPECT_EQ((*found)[r].index, indices[r]) << metric->ToString() << " k=" << k << " "
                                                 << files[q] << " rank " << r;
        EXPECT_NEAR((*found)[r].distance, distances[r], 1e-9 * (1.0 + distances[r]));
      }
    }
  }
}

}  // namespace
}  // namespace forceverify
