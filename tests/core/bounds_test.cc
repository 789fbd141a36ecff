// bounds.h against scipy.stats: the committed fixtures (tests/reference/make_bound_fixtures.py)
// and a live cross-check through /usr/bin/python3 on seeded random arguments.
#include "forceverify/bounds.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace forceverify {
namespace {

constexpr double kRelTol = 1e-9;

// Calls the C++ function a fixture case names; one value per bound end.
std::vector<double> Evaluate(const std::string& fn, const std::vector<double>& a) {
  if (fn == "normal_quantile") return {NormalQuantile(a[0])};
  if (fn == "betainc") return {RegularizedIncompleteBeta(a[0], a[1], a[2])};
  if (fn == "beta_ppf") return {BetaQuantile(a[0], a[1], a[2])};
  const auto k = static_cast<int64_t>(a[0]);
  const auto n = static_cast<int64_t>(a[1]);
  if (fn == "binom_cdf") return {BinomialCdf(k, n, a[2])};
  if (fn == "wilson") {
    const auto ci = WilsonInterval(k, n, a[2]);
    return {ci.lower, ci.upper};
  }
  if (fn == "wilson_upper") return {WilsonUpperBound(k, n, a[2])};
  if (fn == "exact") {
    const auto ci = ClopperPearsonInterval(k, n, a[2]);
    return {ci.lower, ci.upper};
  }
  if (fn == "cp_upper") return {ClopperPearsonUpperBound(k, n, a[2])};
  if (fn == "binom_pvalue") return {BinomialTailPValue(k, n, a[2])};
  if (fn == "hb_pvalue") return {HoeffdingBentkusPValue(k, n, a[2])};
  ADD_FAILURE() << "unknown fixture function " << fn;
  return {};
}

// scipy's exact interval comes from brentq (xtol 2e-12), so an absolute slack of 1e-11 is
// allowed there; everything else is held to 1e-9 relative.
void ExpectClose(double got, double want, double abs_tol, const std::string& what) {
  EXPECT_NEAR(got, want, std::max(kRelTol * std::abs(want), abs_tol)) << what;
}

TEST(BoundsTest, MatchesScipyFixtures) {
  const std::string path =
      std::string(FV_SOURCE_DIR) + "/tests/reference/fixtures/bounds/bounds.json";
  std::ifstream in(path);
  ASSERT_TRUE(in) << "cannot open " << path;
  const auto data = nlohmann::json::parse(in);
  int checked = 0;
  for (const auto& c : data.at("cases")) {
    const auto fn = c.at("fn").get<std::string>();
    const auto args = c.at("args").get<std::vector<double>>();
    const auto want = c.at("want").get<std::vector<double>>();
    const auto got = Evaluate(fn, args);
    ASSERT_EQ(got.size(), want.size()) << fn;
    for (size_t i = 0; i < got.size(); ++i) {
      ExpectClose(got[i], want[i], fn == "exact" ? 1e-11 : 1e-300, c.dump());
      ++checked;
    }
  }
  EXPECT_GT(checked, 300);
}

TEST(BoundsTest, ClopperPearsonZeroErrorsClosedForm) {
  for (int n : {1, 2, 11, 30, 100, 1000}) {
    for (double conf : {0.9, 0.95, 0.99}) {
      EXPECT_NEAR(ClopperPearsonUpperBound(0, n, conf), 1 - std::pow(1 - conf, 1.0 / n), 1e-15)
          << n << " " << conf;
    }
  }
  // About 3/n at 95% (the rule of three).
  EXPECT_NEAR(ClopperPearsonUpperBound(0, 1000, 0.95) * 1000, 3.0, 0.01);
}

TEST(BoundsTest, BinomialPValueInvertsClopperPearson) {
  // p(k; n, alpha) <= delta exactly when the one-sided CP bound at 1 - delta is <= alpha.
  for (int n : {5, 11, 60, 300}) {
    for (int k = 0; k < n; k += std::max(1, n / 7)) {
      const double delta = 0.05;
      const double ub = ClopperPearsonUpperBound(k, n, 1 - delta);
      EXPECT_NEAR(BinomialTailPValue(k, n, ub), delta, 1e-9) << k << "/" << n;
      EXPECT_LE(BinomialTailPValue(k, n, ub * 1.001), delta);
      EXPECT_GT(BinomialTailPValue(k, n, ub * 0.999), delta);
    }
  }
}

TEST(BoundsTest, HoeffdingBentkusIsMoreConservativeThanExact) {
  for (int n : {20, 100, 500}) {
    for (int k = 0; k <= n / 10; ++k) {
      EXPECT_GE(HoeffdingBentkusPValue(k, n, 0.1), BinomialTailPValue(k, n, 0.1) - 1e-15);
    }
  }
}

TEST(BoundsTest, InvalidInputsAreNaN) {
  EXPECT_TRUE(std::isnan(WilsonUpperBound(3, 2, 0.95)));
  EXPECT_TRUE(std::isnan(WilsonUpperBound(-1, 2, 0.95)));
  EXPECT_TRUE(std::isnan(WilsonUpperBound(0, 0, 0.95)));
  EXPECT_TRUE(std::isnan(ClopperPearsonUpperBound(1, 10, 1.0)));
  EXPECT_TRUE(std::isnan(ClopperPearsonUpperBound(1, 10, 0.0)));
  EXPECT_TRUE(std::isnan(ClopperPearsonInterval(1, 10, std::nan("")).upper));
  EXPECT_TRUE(std::isnan(BinomialTailPValue(1, 10, 0.0)));
  EXPECT_TRUE(std::isnan(BetaQuantile(0.5, -1, 2)));
  EXPECT_TRUE(std::isnan(NormalQuantile(1.5)));
  EXPECT_EQ(NormalQuantile(0), -INFINITY);
  EXPECT_EQ(NormalQuantile(1), INFINITY);
  EXPECT_EQ(ClopperPearsonUpperBound(7, 7, 0.95), 1.0);
  EXPECT_EQ(WilsonInterval(0, 7, 0.95).lower, 0.0);
}

// Live: seeded random arguments, answered by scipy now (not by the committed file).
TEST(BoundsTest, LiveCrossCheckWithScipy) {
  std::mt19937_64 rng(20261213);
  std::vector<std::pair<std::string, std::vector<double>>> queries;
  std::uniform_int_distribution<int> n_dist(1, 400);
  std::uniform_real_distribution<double> conf_dist(0.6, 0.999);
  const char* fns[] = {"wilson", "wilson_upper", "exact", "cp_upper", "binom_pvalue", "hb_pvalue"};
  for (int i = 0; i < 120; ++i) {
    const int n = n_dist(rng);
    const int k = std::uniform_int_distribution<int>(0, std::min(n, 1 + n / 4))(rng);
    std::string fn = fns[i % 6];
    double c = conf_dist(rng);
    if (fn == "binom_pvalue" || fn == "hb_pvalue") c = 1 - c;  // alpha
    queries.push_back({fn, {double(k), double(n), c}});
  }
  for (int i = 0; i < 20; ++i) {
    const double p = std::uniform_real_distribution<double>(1e-6, 1 - 1e-6)(rng);
    const double a = std::uniform_real_distribution<double>(0.2, 50)(rng);
    const double b = std::uniform_real_distribution<double>(0.2, 50)(rng);
    queries.push_back({"beta_ppf", {p, a, b}});
    queries.push_back({"betainc", {a, b, p}});
    queries.push_back({"normal_quantile", {p}});
  }
  const std::string in_path = ::testing::TempDir() + "/bounds_live_queries.txt";
  {
    std::ofstream out(in_path);
    out.precision(17);
    for (const auto& [fn, args] : queries) {
      out << fn;
      for (double a : args) out << ' ' << a;
      out << '\n';
    }
  }
  const std::string cmd = std::string(FV_PYTHON) + " " + FV_SOURCE_DIR +
                          "/tests/reference/make_bound_fixtures.py --eval < " + in_path;
  FILE* pipe = popen(cmd.c_str(), "r");
  ASSERT_NE(pipe, nullptr) << cmd;
  std::string text;
  char buf[4096];
  while (size_t got = fread(buf, 1, sizeof buf, pipe)) text.append(buf, got);
  ASSERT_EQ(pclose(pipe), 0) << cmd;
  std::istringstream lines(text);
  std::string line;
  size_t i = 0;
  for (; std::getline(lines, line) && i < queries.size(); ++i) {
    // Re-read the arguments as printed so both sides see identical doubles.
    std::istringstream want_line(line);
    std::vector<double> want;
    for (double v; want_line >> v;) want.push_back(v);
    const auto got = Evaluate(queries[i].first, queries[i].second);
    ASSERT_EQ(got.size(), want.size()) << line;
    for (size_t j = 0; j < got.size(); ++j) {
      ExpectClose(got[j], want[j], queries[i].first == "exact" ? 1e-11 : 1e-300,
                  queries[i].first + " query " + std::to_string(i));
    }
  }
  EXPECT_EQ(i, queries.size()) << "python answered fewer lines than asked";
}

}  // namespace
}  // namespace forceverify
