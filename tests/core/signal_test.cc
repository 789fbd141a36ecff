#include "forceverify/signal.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numeric>
#include <string>
#include <vector>

#include "core/core_fixture_util.h"

namespace forceverify {
namespace {

using ::forceverify::testing::Doubles;
using ::forceverify::testing::LoadCoreFixture;

constexpr double kInf = std::numeric_limits<double>::infinity();

// --- REFERENCE.md check values -------------------------------------------------------------

TEST(SavitzkyGolay, ReferenceCoefficients15x2) {
  auto c = SavitzkyGolayCoefficients(15, 2);
  ASSERT_TRUE(c) << c.error().ToString();
  const std::vector<double> expected = {-78, -13, 42, 87, 122, 147, 162, 167,
                                        162, 147, 122, 87, 42,  -13, -78};
  ASSERT_EQ(c->size(), expected.size());
  for (size_t i = 0; i < expected.size(); ++i) EXPECT_NEAR((*c)[i], expected[i] / 1105.0, 1e-15);
}

TEST(SavitzkyGolay, ReferenceCheckValuesSinePlusSawtooth) {
  std::vector<double> x;
  for (int i = 0; i < 20; ++i) x.push_back(std::sin(0.3 * i) + (i % 3));
  auto y = SavitzkyGolay(x, 15, 2);
  ASSERT_TRUE(y) << y.error().ToString();
  const std::vector<std::pair<int, double>> expected = {
      {0, 0.851297864301},  {1, 1.147812837712},  {6, 1.82569195159},   {7, 1.800328623729},
      {10, 1.130840079122}, {12, 0.567090655556}, {13, 0.408058076536}, {19, 0.082300759161}};
  for (const auto& [i, v] : expected) EXPECT_NEAR((*y)[i], v, 1e-11) << "sample " << i;
}

TEST(SavitzkyGolay, ScipyDocstringExample) {
  const std::vector<double> x = {2, 2, 5, 2, 1, 0, 1, 4, 9};
  auto y = SavitzkyGolay(x, 5, 2);
  ASSERT_TRUE(y);
  // Exact values: [58/35, 111/35, 124/35, 20/7, 23/35, 6/35, 1, 4, 9].
  const std::vector<double> expected = {58.0 / 35, 111.0 / 35, 124.0 / 35, 20.0 / 7, 23.0 / 35,
                                        6.0 / 35,  1,          4,          9};
  for (size_t i = 0; i < x.size(); ++i) EXPECT_NEAR((*y)[i], expected[i], 1e-13) << i;
}

TEST(SavitzkyGolay, QuadraticPassesThroughUnchanged) {
  std::vector<double> x;
  for (int i = 0; i < 40; ++i) x.push_back(0.5 * i * i - 3.0 * i + 7.0);
  auto y = SavitzkyGolay(x, 15, 2);
  ASSERT_TRUE(y);
  for (size_t i = 0; i < x.size(); ++i) EXPECT_NEAR((*y)[i], x[i], 1e-9 * std::abs(x[i]) + 1e-11);
}

TEST(SavitzkyGolay, WindowOneIsIdentity) {
  const std::vector<double> x = {3.5, -1.0, 2.25};
  auto y = SavitzkyGolay(x, 1, 0);
  ASSERT_TRUE(y);
  EXPECT_EQ(*y, x);
}

TEST(SavitzkyGolay, ErrorsNameTheArgument) {
  const std::vector<double> x(10, 1.0);
  auto even = SavitzkyGolay(x, 4, 2);
  ASSERT_FALSE(even);
  EXPECT_EQ(even.error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(even.error().message, "savgol: window_length must be odd and >= 1, got 4");
  auto zero = SavitzkyGolay(x, 0, 0);
  ASSERT_FALSE(zero);
  EXPECT_EQ(zero.error().message, "savgol: window_length must be odd and >= 1, got 0");
  auto order = SavitzkyGolay(x, 5, 5);
  ASSERT_FALSE(order);
  EXPECT_EQ(order.error().message,
            "savgol: polyorder must be less than window_length, got polyorder 5 >= "
            "window_length 5");
  auto negative = SavitzkyGolay(x, 5, -1);
  ASSERT_FALSE(negative);
  EXPECT_EQ(negative.error().message, "savgol: polyorder must be >= 0, got -1");
  auto too_long = SavitzkyGolay(x, 11, 2);
  ASSERT_FALSE(too_long);
  EXPECT_EQ(too_long.error().message,
            "savgol: window_length must be less than or equal to the size of x, got "
            "window_length 11 > size 10");
  auto coeffs = SavitzkyGolayCoefficients(6, 2);
  ASSERT_FALSE(coeffs);
  EXPECT_EQ(coeffs.error().message, "savgol: window_length must be odd and >= 1, got 6");
}

// --- scipy fixtures (committed, and regenerated live by ctest) -----------------------------

TEST(SavgolFixture, MatchesScipyWithin1e9IncludingEdges) {
  const auto fixture = LoadCoreFixture("savgol.json");
  ASSERT_GT(fixture["cases"].size(), 40u);
  for (const auto& c : fixture["cases"]) {
    const int window = c["window"], order = c["order"];
    const auto x = Doubles(c["x"]);
    const auto expected = Doubles(c["y"]);
    auto y = SavitzkyGolay(x, window, order);
    ASSERT_TRUE(y) << y.error().ToString();
    ASSERT_EQ(y->size(), expected.size());
    for (size_t i = 0; i < expected.size(); ++i) {
      ASSERT_NEAR((*y)[i], expected[i], 1e-9)
          << "window " << window << " order " << order << " n " << x.size() << " sample " << i;
    }
    auto coeffs = SavitzkyGolayCoefficients(window, order);
    ASSERT_TRUE(coeffs);
    const auto expected_coeffs = Doubles(c["coeffs"]);
    ASSERT_EQ(coeffs->size(), expected_coeffs.size());
    for (size_t i = 0; i < expected_coeffs.size(); ++i) {
      ASSERT_NEAR((*coeffs)[i], expected_coeffs[i], 1e-12)
          << "coeff " << i << " of (" << window << ", " << order << ")";
    }
  }
}

TEST(DownsampleFixture, MatchesNumpyExpressionIncludingPartialLastWindow) {
  const auto fixture = LoadCoreFixture("downsample.json");
  bool saw_partial = false;
  for (const auto& c : fixture["cases"]) {
    const int factor = c["factor"];
    const auto x = Doubles(c["x"]);
    const auto expected = Doubles(c["y"]);
    saw_partial |= x.size() % static_cast<size_t>(factor) != 0;
    auto y = MeanDownsample(x, factor);
    ASSERT_TRUE(y);
    ASSERT_EQ(y->size(), expected.size()) << "n " << x.size() << " factor " << factor;
    for (size_t i = 0; i < expected.size(); ++i) {
      ASSERT_NEAR((*y)[i], expected[i], 1e-12 * (1.0 + std::abs(expected[i])))
          << "n " << x.size() << " factor " << factor << " window " << i;
    }
  }
  EXPECT_TRUE(saw_partial);
}

TEST(FeaturesFixture, PipelineMatchesScipy) {
  const auto fixture = LoadCoreFixture("features.json");
  for (const auto& c : fixture["cases"]) {
    Trace trace;
    trace.id = "fixture";
    trace.sample_rate_hz = c["rate"];
    ASSERT_TRUE(trace.SetChannel("fz", Doubles(c["x"])));
    FeatureParams params;
    params.window_start_s = c["start"];
    params.window_end_s = c["end"].is_string() ? kInf : c["end"].get<double>();
    params.savgol_window = c["savgol_window"];
    params.savgol_order = c["savgol_order"];
    params.reduce = c["reduce"];
    auto features = ExtractFeatures(trace, params);
    ASSERT_TRUE(features) << features.error().ToString();
    const auto expected = Doubles(c["features"]);
    ASSERT_EQ(features->size(), expected.size()) << params.ToString();
    for (size_t i = 0; i < expected.size(); ++i) {
      ASSERT_NEAR((*features)[i], expected[i], 1e-9) << params.ToString() << " feature " << i;
    }
  }
}

// --- Mean down-sampling ----------------------------------------------------------------------

TEST(MeanDownsample, LastWindowShorter) {
  const std::vector<double> x = {1, 2, 3, 4, 5, 6, 7};
  auto y = MeanDownsample(x, 3);
  ASSERT_TRUE(y);
  EXPECT_THAT(*y, ::testing::ElementsAre(2.0, 5.0, 7.0));
  auto one = MeanDownsample(x, 1);
  ASSERT_TRUE(one);
  EXPECT_EQ(*one, x);
  auto big = MeanDownsample(x, 100);
  ASSERT_TRUE(big);
  EXPECT_THAT(*big, ::testing::ElementsAre(4.0));
  auto empty = MeanDownsample(std::vector<double>{}, 10);
  ASSERT_TRUE(empty);
  EXPECT_TRUE(empty->empty());
}

TEST(MeanDownsample, FactorBelowOneRefused) {
  auto y = MeanDownsample(std::vector<double>{1, 2}, 0);
  ASSERT_FALSE(y);
  EXPECT_EQ(y.error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(y.error().message, "reduce: factor must be >= 1, got 0");
}

TEST(MeanDownsample, ThousandSamplesGiveHundredFeatures) {
  std::vector<double> x(1000);
  std::iota(x.begin(), x.end(), 0.0);
  auto y = MeanDownsample(x, 10);
  ASSERT_TRUE(y);
  ASSERT_EQ(y->size(), 100u);
  EXPECT_DOUBLE_EQ((*y)[0], 4.5);
  EXPECT_DOUBLE_EQ((*y)[99], 994.5);
}

// --- FeatureParams ---------------------------------------------------------------------------

TEST(FeatureParams, DefaultsPrintAsDocumented) {
  EXPECT_EQ(FeatureParams{}.ToString(), "axis=fz window=0:inf savgol=15:2 reduce=10");
}

TEST(FeatureParams, RoundTripsThroughText) {
  FeatureParams p;
  p.axis = Axis::kMx;
  p.window_start_s = 0.1;
  p.window_end_s = 1.2345678901234567;
  p.savgol_window = 21;
  p.savgol_order = 3;
  p.reduce = 7;
  auto parsed = FeatureParams::Parse(p.ToString());
  ASSERT_TRUE(parsed) << parsed.error().ToString();
  EXPECT_EQ(*parsed, p);
  FeatureParams off;
  off.savgol_window = 0;
  off.savgol_order = 0;
  EXPECT_EQ(off.ToString(), "axis=fz window=0:inf savgol=off reduce=10");
  auto parsed_off = FeatureParams::Parse(off.ToString());
  ASSERT_TRUE(parsed_off);
  EXPECT_EQ(*parsed_off, off);
  EXPECT_NE(off, FeatureParams{});
}

TEST(FeatureParams, ParseFillsDefaultsForMissingKeys) {
  auto parsed = FeatureParams::Parse("reduce=5");
  ASSERT_TRUE(parsed);
  FeatureParams expected;
  expected.reduce = 5;
  EXPECT_EQ(*parsed, expected);
  auto empty = FeatureParams::Parse("");
  ASSERT_TRUE(empty);
  EXPECT_EQ(*empty, FeatureParams{});
}

TEST(FeatureParams, ParseErrorsNameTheText) {
  struct Case {
    std::string text, message;
  };
  const std::vector<Case> cases = {
      {"axis=fq", "feature params 'axis=fq': unknown axis 'fq' (expected fx, fy, fz, mx, my or mz)"},
      {"colour=red",
       "feature params 'colour=red': unknown key 'colour' (expected axis, window, savgol, reduce)"},
      {"reduce", "feature params 'reduce': expected key=value, got 'reduce'"},
      {"reduce=ten", "feature params 'reduce=ten': reduce: expected an integer, got 'ten'"},
      {"reduce=0", "feature params 'reduce=0': feature params: reduce must be >= 1, got 0"},
      {"savgol=14:2",
       "feature params 'savgol=14:2': feature params: savgol window must be odd and >= 1 (0 = "
       "off), got 14"},
      {"savgol=15:15",
       "feature params 'savgol=15:15': feature params: savgol order must be in [0, window 15), "
       "got 15"},
      {"savgol=15", "feature params 'savgol=15': savgol: expected WINDOW:ORDER or off, got '15'"},
      {"window=2:1",
       "feature params 'window=2:1': feature params: window end must be > start (2 s), got 1"},
      {"window=-1:2",
       "feature params 'window=-1:2': feature params: window start must be finite and >= 0 s, "
       "got -1"},
      {"window=1", "feature params 'window=1': window: expected START:END, got '1'"},
      {"reduce=2 reduce=3", "feature params 'reduce=2 reduce=3': duplicate key 'reduce'"},
  };
  for (const auto& c : cases) {
    auto parsed = FeatureParams::Parse(c.text);
    ASSERT_FALSE(parsed) << c.text;
    EXPECT_EQ(parsed.error().code, ErrorCode::kInvalidArgument);
    EXPECT_EQ(parsed.error().message, c.message);
  }
}

// --- ExtractFeatures -------------------------------------------------------------------------

Trace RampTrace(size_t n, double rate) {
  Trace trace;
  trace.id = "t7";
  trace.sample_rate_hz = rate;
  std::vector<double> fz(n), fx(n);
  for (size_t i = 0; i < n; ++i) {
    fz[i] = static_cast<double>(i);
    fx[i] = -static_cast<double>(i);
  }
  EXPECT_TRUE(trace.SetChannel("fz", fz));
  EXPECT_TRUE(trace.SetChannel("fx", fx));
  return trace;
}

TEST(ExtractFeatures, WindowKeepsStartInclusiveEndExclusive) {
  const Trace trace = RampTrace(100, 10.0);  // sample i at i / 10 s
  FeatureParams p;
  p.savgol_window = 0;
  p.reduce = 1;
  p.window_start_s = 0.3;
  p.window_end_s = 0.7;
  auto f = ExtractFeatures(trace, p);
  ASSERT_TRUE(f) << f.error().ToString();
  // 3/10 = 0.3 (kept); 7/10 = 0.7 (not kept).
  EXPECT_THAT(*f, ::testing::ElementsAre(3.0, 4.0, 5.0, 6.0));
  p.axis = Axis::kFx;
  auto fx = ExtractFeatures(trace, p);
  ASSERT_TRUE(fx);
  EXPECT_THAT(*fx, ::testing::ElementsAre(-3.0, -4.0, -5.0, -6.0));
}

TEST(ExtractFeatures, DefaultPipelineOnALinearRampIsTheWindowMeans) {
  const Trace trace = RampTrace(1000, 500.0);
  auto f = ExtractFeatures(trace, FeatureParams{});
  ASSERT_TRUE(f);
  ASSERT_EQ(f->size(), 100u);
  for (size_t i = 0; i < f->size(); ++i) EXPECT_NEAR((*f)[i], 10.0 * i + 4.5, 1e-9);
}

TEST(ExtractFeatures, ErrorsNameTheTrace) {
  const Trace trace = RampTrace(100, 10.0);
  FeatureParams p;
  p.axis = Axis::kMz;
  auto missing = ExtractFeatures(trace, p);
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(missing.error().message, "trace 't7' has no channel 'mz'");

  p = FeatureParams{};
  p.window_start_s = 20.0;
  auto empty = ExtractFeatures(trace, p);
  ASSERT_FALSE(empty);
  EXPECT_EQ(empty.error().message,
            "trace 't7': window [20, inf) s holds no samples (trace has 100 samples at 10 Hz)");

  p.window_start_s = 0.0;
  p.window_end_s = 1.0;
  auto short_window = ExtractFeatures(trace, p);
  ASSERT_FALSE(short_window);
  EXPECT_EQ(short_window.error().message,
            "trace 't7': window [0, 1) s holds 10 samples, fewer than the savgol window 15");

  p.window_end_s = 0.0;
  auto invalid = ExtractFeatures(trace, p);
  ASSERT_FALSE(invalid);
  EXPECT_EQ(invalid.error().message,
            "trace 't7': feature params: window end must be > start (0 s), got 0");
}

}  // namespace
}  // namespace forceverify
