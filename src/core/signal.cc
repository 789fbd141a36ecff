#include "forceverify/signal.h"

#include <Eigen/Dense>
#include <charconv>
#include <cmath>
#include <string>
#include <system_error>
#include <vector>

#include "format_util.h"

namespace forceverify {
namespace {

// The least-squares "hat" matrix H = V (V^T V)^-1 V^T of a degree-`order` polynomial fit to
// `window` equally spaced samples (window x window, row-major). Row r applied to the
// window's samples gives the fitted polynomial's value at sample r. Its middle row is
// savgol_coeffs(window, order, use='dot'); its first/last window/2 rows are what
// scipy's mode='interp' edge fit (np.polyfit + np.polyval) computes.
//
// The fitted polynomial does not depend on the basis of the polynomial space, so the
// Vandermonde matrix is built on t in [-1, 1] (well conditioned) and H = Q Q^T from a
// thin QR decomposition.
Eigen::MatrixXd HatMatrix(int window, int order) {
  const int half = window / 2;
  const double scale = half > 0 ? static_cast<double>(half) : 1.0;
  Eigen::MatrixXd v(window, order + 1);
  for (int r = 0; r < window; ++r) {
    const double t = static_cast<double>(r - half) / scale;
    double power = 1.0;
    for (int c = 0; c <= order; ++c) {
      v(r, c) = power;
      power *= t;
    }
  }
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(v);
  const Eigen::MatrixXd q = qr.householderQ() * Eigen::MatrixXd::Identity(window, order + 1);
  return q * q.transpose();
}

Status CheckSavgolArgs(int window, int order) {
  if (window < 1 || window % 2 == 0) {
    return InvalidArgument("savgol: window_length must be odd and >= 1, got " +
                           std::to_string(window));
  }
  if (order < 0) {
    return InvalidArgument("savgol: polyorder must be >= 0, got " + std::to_string(order));
  }
  if (order >= window) {
    return InvalidArgument("savgol: polyorder must be less than window_length, got polyorder " +
                           std::to_string(order) + " >= window_length " + std::to_string(window));
  }
  return {};
}

}  // namespace

Result<std::vector<double>> SavitzkyGolayCoefficients(int window, int order) {
  if (auto ok = CheckSavgolArgs(window, order); !ok) return std::unexpected(ok.error());
  const Eigen::MatrixXd hat = HatMatrix(window, order);
  const int half = window / 2;
  std::vector<double> coeffs(static_cast<size_t>(window));
  // use='conv' is the 'dot' row reversed.
  for (int j = 0; j < window; ++j) coeffs[static_cast<size_t>(window - 1 - j)] = hat(half, j);
  return coeffs;
}

Result<std::vector<double>> SavitzkyGolay(std::span<const double> x, int window, int order) {
  if (auto ok = CheckSavgolArgs(window, order); !ok) return std::unexpected(ok.error());
  const size_t n = x.size();
  const size_t w = static_cast<size_t>(window);
  if (w > n) {
    return InvalidArgument(
        "savgol: window_length must be less than or equal to the size of x, got window_length " +
        std::to_string(window) + " > size " + std::to_string(n));
  }
  // Row-major copy of the hat matrix so each output is one contiguous dot product.
  const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> hat =
      HatMatrix(window, order);
  const size_t half = w / 2;
  std::vector<double> y(n);
  const double* xs = x.data();
  // Interior: the convolution with the centre row.
  const double* centre = hat.data() + half * w;
  for (size_t i = half; i + half < n; ++i) {
    const double* seg = xs + (i - half);
    double acc = 0.0;
    for (size_t j = 0; j < w; ++j) acc += centre[j] * seg[j];
    y[i] = acc;
  }
  // Edges: the polynomial fitted to the first / last `window` samples, evaluated there.
  for (size_t r = 0; r < half; ++r) {
    const double* row = hat.data() + r * w;
    double acc = 0.0;
    for (size_t j = 0; j < w; ++j) acc += row[j] * xs[j];
    y[r] = acc;
  }
  const double* tail = xs + (n - w);
  for (size_t r = half + 1; r < w; ++r) {
    const double* row = hat.data() + r * w;
    double acc = 0.0;
    for (size_t j = 0; j < w; ++j) acc += row[j] * tail[j];
    y[n - w + r] = acc;
  }
  return y;
}

Result<std::vector<double>> MeanDownsample(std::span<const double> x, int factor) {
  if (factor < 1) {
    return InvalidArgument("reduce: factor must be >= 1, got " + std::to_string(factor));
  }
  const size_t f = static_cast<size_t>(factor);
  std::vector<double> out;
  out.reserve((x.size() + f - 1) / f);
  for (size_t i = 0; i < x.size(); i += f) {
    const size_t end = std::min(x.size(), i + f);
    double sum = 0.0;
    for (size_t j = i; j < end; ++j) sum += x[j];
    out.push_back(sum / static_cast<double>(end - i));
  }
  return out;
}

std::string FeatureParams::ToString() const {
  std::string out = "axis=";
  out += AxisName(axis);
  out += " window=" + internal::FormatDouble(window_start_s) + ":" +
         internal::FormatDouble(window_end_s);
  if (savgol_window == 0) {
    out += " savgol=off";
  } else {
    out += " savgol=" + std::to_string(savgol_window) + ":" + std::to_string(savgol_order);
  }
  out += " reduce=" + std::to_string(reduce);
  return out;
}

Status FeatureParams::Validate() const {
  if (!std::isfinite(window_start_s) || window_start_s < 0.0) {
    return InvalidArgument("feature params: window start must be finite and >= 0 s, got " +
                           internal::FormatDouble(window_start_s));
  }
  if (std::isnan(window_end_s) || window_end_s <= window_start_s) {
    return InvalidArgument("feature params: window end must be > start (" +
                           internal::FormatDouble(window_start_s) + " s), got " +
                           internal::FormatDouble(window_end_s));
  }
  if (savgol_window != 0) {
    if (savgol_window < 0 || savgol_window % 2 == 0) {
      return InvalidArgument("feature params: savgol window must be odd and >= 1 (0 = off), got " +
                             std::to_string(savgol_window));
    }
    if (savgol_order < 0 || savgol_order >= savgol_window) {
      return InvalidArgument("feature params: savgol order must be in [0, window " +
                             std::to_string(savgol_window) + "), got " +
                             std::to_string(savgol_order));
    }
  }
  if (reduce < 1) {
    return InvalidArgument("feature params: reduce must be >= 1, got " + std::to_string(reduce));
  }
  return {};
}

Result<FeatureParams> FeatureParams::Parse(std::string_view text) {
  FeatureParams params;
  const std::string whole(text);
  auto bad = [&](const std::string& what) {
    return InvalidArgument("feature params '" + whole + "': " + what);
  };
  bool seen_axis = false, seen_window = false, seen_savgol = false, seen_reduce = false;
  size_t pos = 0;
  while (pos < text.size()) {
    while (pos < text.size() && (text[pos] == ' ' || text[pos] == '\t')) ++pos;
    if (pos >= text.size()) break;
    size_t end = pos;
    while (end < text.size() && text[end] != ' ' && text[end] != '\t') ++end;
    const std::string_view token = text.substr(pos, end - pos);
    pos = end;
    const size_t eq = token.find('=');
    if (eq == std::string_view::npos) return bad("expected key=value, got '" + std::string(token) + "'");
    const std::string_view key = token.substr(0, eq);
    const std::string_view value = token.substr(eq + 1);
    auto dup = [&](bool& seen) {
      const bool was = seen;
      seen = true;
      return was;
    };
    if (key == "axis") {
      if (dup(seen_axis)) return bad("duplicate key 'axis'");
      auto axis = ParseAxis(value);
      if (!axis) return bad(axis.error().message);
      params.axis = *axis;
    } else if (key == "window") {
      if (dup(seen_window)) return bad("duplicate key 'window'");
      const size_t colon = value.find(':');
      if (colon == std::string_view::npos) {
        return bad("window: expected START:END, got '" + std::string(value) + "'");
      }
      auto start = internal::ParseDouble(value.substr(0, colon));
      auto stop = internal::ParseDouble(value.substr(colon + 1));
      if (!start || !stop) {
        return bad("window: expected START:END in seconds, got '" + std::string(value) + "'");
      }
      params.window_start_s = *start;
      params.window_end_s = *stop;
    } else if (key == "savgol") {
      if (dup(seen_savgol)) return bad("duplicate key 'savgol'");
      if (value == "off" || value == "0" || value == "0:0") {
        params.savgol_window = 0;
        params.savgol_order = 0;
      } else {
        const size_t colon = value.find(':');
        auto w = internal::ParseInt(value.substr(0, colon));
        auto o = colon == std::string_view::npos ? std::optional<int>()
                                                 : internal::ParseInt(value.substr(colon + 1));
        if (!w || !o) {
          return bad("savgol: expected WINDOW:ORDER or off, got '" + std::string(value) + "'");
        }
        params.savgol_window = *w;
        params.savgol_order = *o;
      }
    } else if (key == "reduce") {
      if (dup(seen_reduce)) return bad("duplicate key 'reduce'");
      auto r = internal::ParseInt(value);
      if (!r) return bad("reduce: expected an integer, got '" + std::string(value) + "'");
      params.reduce = *r;
    } else {
      return bad("unknown key '" + std::string(key) + "' (expected axis, window, savgol, reduce)");
    }
  }
  if (auto ok = params.Validate(); !ok) return bad(ok.error().message);
  return params;
}

Result<std::vector<double>> ExtractFeatures(const Trace& trace, const FeatureParams& params) {
  if (auto ok = params.Validate(); !ok) {
    return InvalidArgument("trace '" + trace.id + "': " + ok.error().message);
  }
  auto channel = trace.Channel(params.axis);
  if (!channel) return InvalidArgument(channel.error().message);
  if (!(trace.sample_rate_hz > 0.0) || !std::isfinite(trace.sample_rate_hz)) {
    return InvalidArgument("trace '" + trace.id + "': sample rate must be > 0 Hz, got " +
                           internal::FormatDouble(trace.sample_rate_hz));
  }
  const std::span<const double> samples = *channel;
  const size_t n = samples.size();
  const double rate = trace.sample_rate_hz;
  auto time_of = [rate](size_t i) { return static_cast<double>(i) / rate; };
  // First sample with t >= start and first with t >= end (t = i / rate, computed as numpy
  // would: np.arange(n) / rate).
  auto first_at_or_after = [&](double t) -> size_t {
    if (!(t > 0.0)) return 0;
    if (std::isinf(t)) return n;
    const double guess = std::ceil(t * rate);
    size_t i = guess >= static_cast<double>(n) ? n : static_cast<size_t>(std::max(0.0, guess));
    while (i > 0 && time_of(i - 1) >= t) --i;
    while (i < n && time_of(i) < t) ++i;
    return i;
  };
  const size_t begin = first_at_or_after(params.window_start_s);
  const size_t end = std::max(begin, first_at_or_after(params.window_end_s));
  if (begin == end) {
    return InvalidArgument("trace '" + trace.id + "': window [" +
                           internal::FormatDouble(params.window_start_s) + ", " +
                           internal::FormatDouble(params.window_end_s) +
                           ") s holds no samples (trace has " + std::to_string(n) + " samples at " +
                           internal::FormatDouble(rate) + " Hz)");
  }
  const std::span<const double> cut = samples.subspan(begin, end - begin);
  if (params.savgol_window == 0) {
    auto reduced = MeanDownsample(cut, params.reduce);
    if (!reduced) return InvalidArgument("trace '" + trace.id + "': " + reduced.error().message);
    return reduced;
  }
  if (cut.size() < static_cast<size_t>(params.savgol_window)) {
    return InvalidArgument("trace '" + trace.id + "': window [" +
                           internal::FormatDouble(params.window_start_s) + ", " +
                           internal::FormatDouble(params.window_end_s) + ") s holds " +
                           std::to_string(cut.size()) + " samples, fewer than the savgol window " +
                           std::to_string(params.savgol_window));
  }
  auto filtered = SavitzkyGolay(cut, params.savgol_window, params.savgol_order);
  if (!filtered) return InvalidArgument("trace '" + trace.id + "': " + filtered.error().message);
  auto reduced = MeanDownsample(*filtered, params.reduce);
  if (!reduced) return InvalidArgument("trace '" + trace.id + "': " + reduced.error().message);
  return reduced;
}

}  // namespace forceverify
