#include "forceverify/bounds.h"

#include <algorithm>
#include <boost/math/special_functions/beta.hpp>
#include <boost/math/special_functions/erf.hpp>
#include <cmath>
#include <limits>
#include <numbers>

namespace forceverify {
namespace {

// Never throw from the special functions: every input is validated before the call, and
// whatever slips through becomes NaN/inf (which makes a gate abstain).
using NoThrow = boost::math::policies::policy<
    boost::math::policies::domain_error<boost::math::policies::ignore_error>,
    boost::math::policies::pole_error<boost::math::policies::ignore_error>,
    boost::math::policies::overflow_error<boost::math::policies::ignore_error>,
    boost::math::policies::evaluation_error<boost::math::policies::ignore_error>,
    boost::math::policies::rounding_error<boost::math::policies::ignore_error>>;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

bool ValidCounts(int64_t k, int64_t n) { return n >= 1 && k >= 0 && k <= n; }
bool ValidConfidence(double c) { return c > 0 && c < 1; }

// Lower end of the two-sided Wilson / upper end of either, Newcombe's form as in scipy.
ProportionInterval Wilson(int64_t k, int64_t n, double z, bool one_sided_upper) {
  const double nn = static_cast<double>(n);
  const double p = static_cast<double>(k) / nn;
  const double q = 1 - p;
  const double denom = 2 * (nn + z * z);
  const double center = (2 * nn * p + z * z) / denom;
  const double delta = z / denom * std::sqrt(4 * nn * p * q + z * z);
  ProportionInterval out;
  out.lower = (one_sided_upper || k == 0) ? 0.0 : center - delta;
  out.upper = (k == n) ? 1.0 : center + delta;
  return out;
}

}  // namespace

double NormalQuantile(double p) {
  if (std::isnan(p) || p < 0 || p > 1) return kNaN;
  if (p == 0) return -std::numeric_limits<double>::infinity();
  if (p == 1) return std::numeric_limits<double>::infinity();
  // Phi^-1(p) = -sqrt(2) erfc^-1(2p), accurate in both tails.
  return -std::numbers::sqrt2 * boost::math::erfc_inv(2 * p, NoThrow());
}

double RegularizedIncompleteBeta(double a, double b, double x) {
  if (!(a > 0) || !(b > 0) || !(x >= 0) || !(x <= 1)) return kNaN;
  return boost::math::ibeta(a, b, x, NoThrow());
}

double BetaQuantile(double p, double a, double b) {
  if (!(a > 0) || !(b > 0) || !(p >= 0) || !(p <= 1)) return kNaN;
  if (p == 0) return 0;
  if (p == 1) return 1;
  return boost::math::ibeta_inv(a, b, p, NoThrow());
}

double BinomialCdf(int64_t k, int64_t n, double p) {
  if (n < 0 || !(p >= 0) || !(p <= 1)) return kNaN;
  if (k < 0) return 0;
  if (k >= n) return 1;
  if (p == 0) return 1;
  if (p == 1) return 0;
  // P(X <= k) = 1 - I_p(k + 1, n - k), computed as the complement directly.
  return boost::math::ibetac(static_cast<double>(k + 1), static_cast<double>(n - k), p, NoThrow());
}

ProportionInterval WilsonInterval(int64_t errors, int64_t n, double confidence) {
  if (!ValidCounts(errors, n) || !ValidConfidence(confidence)) return {kNaN, kNaN};
  return Wilson(errors, n, NormalQuantile(0.5 + 0.5 * confidence), false);
}

double WilsonUpperBound(int64_t errors, int64_t n, double confidence) {
  if (!ValidCounts(errors, n) || !ValidConfidence(confidence)) return kNaN;
  return Wilson(errors, n, NormalQuantile(confidence), true).upper;
}

ProportionInterval ClopperPearsonInterval(int64_t errors, int64_t n, double confidence) {
  if (!ValidCounts(errors, n) || !ValidConfidence(confidence)) return {kNaN, kNaN};
  const double a = (1 - confidence) / 2;
  const double k = static_cast<double>(errors);
  const double nn = static_cast<double>(n);
  ProportionInterval out;
  out.lower = errors == 0 ? 0.0 : BetaQuantile(a, k, nn - k + 1);
  out.upper = errors == n ? 1.0 : BetaQuantile(1 - a, k + 1, nn - k);
  return out;
}

double ClopperPearsonUpperBound(int64_t errors, int64_t n, double confidence) {
  if (!ValidCounts(errors, n) || !ValidConfidence(confidence)) return kNaN;
  if (errors == n) return 1.0;
  if (errors == 0) {
    // Closed form 1 - alpha^(1/n), via expm1 to keep digits when alpha^(1/n) is near 1.
    return -std::expm1(std::log1p(-confidence) / static_cast<double>(n));
  }
  const double k = static_cast<double>(errors);
  return BetaQuantile(confidence, k + 1, static_cast<double>(n) - k);
}

double BinomialTailPValue(int64_t errors, int64_t n, double alpha) {
  if (!ValidCounts(errors, n) || !(alpha > 0) || !(alpha < 1)) return kNaN;
  return BinomialCdf(errors, n, alpha);
}

double HoeffdingBentkusPValue(int64_t errors, int64_t n, double alpha) {
  if (!ValidCounts(errors, n) || !(alpha > 0) || !(alpha < 1)) return kNaN;
  const double nn = static_cast<double>(n);
  const double r = std::min(static_cast<double>(errors) / nn, alpha);
  // h(a, b) = a log(a/b) + (1-a) log((1-a)/(1-b)), with 0 log 0 = 0.
  const double h =
      (r > 0 ? r * std::log(r / alpha) : 0.0) + (1 - r) * (std::log1p(-r) - std::log1p(-alpha));
  const double hoeffding = std::exp(-nn * h);
  const double bentkus = std::numbers::e * BinomialCdf(errors, n, alpha);
  return std::min({hoeffding, bentkus, 1.0});
}

}  // namespace forceverify
