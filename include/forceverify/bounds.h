// Confidence bounds on a binomial proportion (an error rate) and the binomial p-values the
// calibrated gates test with. Every function matches scipy.stats to ~1e-12 relative
// (tests/reference/make_bound_fixtures.py); the special functions come from Boost.Math.
//
// Conventions: `errors` k and trials n with 0 <= k <= n, n >= 1; confidence in (0, 1).
// Inputs outside those ranges return NaN (never a bound that could accept anything: a gate
// comparing NaN <= target abstains). All functions are pure and thread-safe.
#pragma once

#include <cstdint>

namespace forceverify {

// A closed interval [lower, upper] inside [0, 1].
struct ProportionInterval {
  double lower = 0;
  double upper = 1;
};

// Standard normal quantile Phi^-1(p) (scipy.stats.norm.ppf). p in (0, 1); -inf at 0, +inf
// at 1, NaN outside [0, 1].
double NormalQuantile(double p);

// Regularised incomplete beta function I_x(a, b) (scipy.special.betainc). a, b > 0,
// x in [0, 1].
double RegularizedIncompleteBeta(double a, double b, double x);

// Quantile of Beta(a, b) at probability p (scipy.stats.beta.ppf(p, a, b)). a, b > 0,
// p in [0, 1].
double BetaQuantile(double p, double a, double b);

// P(X <= k) for X ~ Binomial(n, p) (scipy.stats.binom.cdf). k < 0 -> 0, k >= n -> 1;
// n >= 0, p in [0, 1].
double BinomialCdf(int64_t k, int64_t n, double p);

// Wilson score interval without continuity correction, exactly as
// scipy.stats.binomtest(k, n).proportion_ci(confidence, method='wilson'):
// z = Phi^-1((1 + confidence) / 2), lower = 0 when k == 0, upper = 1 when k == n.
ProportionInterval WilsonInterval(int64_t errors, int64_t n, double confidence);

// One-sided Wilson upper bound: the upper end of proportion_ci(confidence, 'wilson') with
// alternative='less' (z = Phi^-1(confidence)); 1 when k == n. Approximate: its coverage can
// fall below `confidence` for small n (use ClopperPearsonUpperBound for an exact guarantee).
double WilsonUpperBound(int64_t errors, int64_t n, double confidence);

// Clopper-Pearson ("exact") two-sided interval, as
// binomtest(k, n).proportion_ci(confidence, method='exact'):
// [Beta.ppf(a/2; k, n-k+1), Beta.ppf(1-a/2; k+1, n-k)] with a = 1 - confidence.
ProportionInterval ClopperPearsonInterval(int64_t errors, int64_t n, double confidence);

// One-sided Clopper-Pearson upper bound Beta.ppf(confidence; k+1, n-k) (alternative='less');
// 1 when k == n; with k == 0 it is 1 - (1 - confidence)^(1/n). P(true rate > bound) <= 1 -
// confidence for every true rate.
double ClopperPearsonUpperBound(int64_t errors, int64_t n, double confidence);

// Exact binomial p-value of H0: rate >= alpha after `errors` losses in n trials,
// P(Bin(n, alpha) <= errors) (the p-value that inverts ClopperPearsonUpperBound: it is
// <= delta iff ClopperPearsonUpperBound(errors, n, 1 - delta) <= alpha). alpha in (0, 1).
double BinomialTailPValue(int64_t errors, int64_t n, double alpha);

// Hoeffding-Bentkus p-value of H0: rate >= alpha (Learn-then-Test, arXiv 2110.01052, eq. 9):
// min(exp(-n h(min(r, alpha), alpha)), e * P(Bin(n, alpha) <= ceil(n r))) with r = errors / n
// and h(a, b) = a log(a/b) + (1-a) log((1-a)/(1-b)). Valid (super-uniform) but more
// conservative than BinomialTailPValue for 0/1 losses; kept for losses in [0, 1].
double HoeffdingBentkusPValue(int64_t errors, int64_t n, double alpha);

}  // namespace forceverify
