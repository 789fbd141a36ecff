// Signal processing of one channel, and the feature pipeline
// (axis -> time window -> Savitzky-Golay -> mean down-sampling).
#pragma once

#include <limits>
#include <span>
#include <string>
#include <vector>

#include "forceverify/status.h"
#include "forceverify/trace.h"

namespace forceverify {

// scipy.signal.savgol_filter(x, window, order) with its defaults (deriv=0, delta=1,
// mode='interp'): interior samples are the least-squares convolution; the first and last
// window/2 samples are the values of the polynomial fitted to the first / last `window`
// samples. Preconditions checked (InvalidArgument): window odd and >= 1, 0 <= order < window,
// window <= x.size(). Output has x.size() samples. Coefficients and edge fits come from one
// least-squares projection (QR of a Vandermonde matrix on [-1, 1]); measured against exact
// rational arithmetic it is within ~1e-14, closer than scipy itself (up to 6e-11 off at
// (31, 5) edges), and within 1e-9 of scipy (tests/core/signal_test.cc). Pure; thread-safe.
Result<std::vector<double>> SavitzkyGolay(std::span<const double> x, int window, int order);

// The convolution coefficients of savgol_coeffs(window, order) (use='conv'), for tests.
Result<std::vector<double>> SavitzkyGolayCoefficients(int window, int order);

// Mean of non-overlapping windows of `factor` samples; the last window is shorter when
// x.size() % factor != 0: [mean(x[i:i+factor]) for i in range(0, len(x), factor)].
// factor >= 1 (InvalidArgument otherwise). Output has ceil(x.size() / factor) values.
Result<std::vector<double>> MeanDownsample(std::span<const double> x, int factor);

// Every parameter of the feature pipeline, as one value. Printed and parsed as
// "axis=fz window=0:inf savgol=15:2 reduce=10"; stored with each trial so features can be
// recomputed when it changes.
struct FeatureParams {
  Axis axis = Axis::kFz;
  double window_start_s = 0.0;  // [start, end) relative to sample 0, seconds; >= 0
  double window_end_s = std::numeric_limits<double>::infinity();  // > start; inf = to the end
  int savgol_window = 15;       // odd, >= 1; 0 disables the filter
  int savgol_order = 2;         // < savgol_window
  int reduce = 10;              // mean down-sampling factor, >= 1 (1 = off)

  bool operator==(const FeatureParams&) const = default;
  std::string ToString() const;
  static Result<FeatureParams> Parse(std::string_view text);
  Status Validate() const;
};

// Features of one trace: the chosen axis, cut to [start, end) (sample i is at
// i / rate seconds; samples with start <= t < end are kept), filtered, down-sampled.
// InvalidArgument naming the trace id when the axis is missing or the window is empty or
// shorter than the filter window. Output has ceil(kept samples / reduce) values (100 for a
// 1000-sample trace at the defaults). Pure; thread-safe; about 10 us for 1000 samples.
Result<std::vector<double>> ExtractFeatures(const Trace& trace, const FeatureParams& params);

}  // namespace forceverify
