#!/usr/bin/env python3
"""Reference values for include/forceverify/bounds.h, computed with scipy.stats.

  make_bound_fixtures.py                 rewrite tests/reference/fixtures/bounds/bounds.json
  make_bound_fixtures.py --check FILE    recompute every case of FILE live, exit 1 on a mismatch
  make_bound_fixtures.py --eval          read query lines from stdin, print one answer line each
                                         (the live cross-check in tests/core/bounds_test.cc)

Each case names the C++ function and its arguments; "want" is scipy's value:
  normal_quantile(p)              scipy.stats.norm.ppf(p)
  betainc(a, b, x)                scipy.special.betainc(a, b, x)
  beta_ppf(p, a, b)               scipy.stats.beta.ppf(p, a, b)
  binom_cdf(k, n, p)              scipy.stats.binom.cdf(k, n, p)
  wilson(k, n, c)                 binomtest(k, n).proportion_ci(c, 'wilson')        [lo, hi]
  wilson_upper(k, n, c)           binomtest(k, n, alternative='less')...('wilson').high
  exact(k, n, c)                  binomtest(k, n).proportion_ci(c, 'exact')         [lo, hi]
  cp_upper(k, n, c)               beta.ppf(c, k+1, n-k) (1 if k == n); also compared with
                                  binomtest(k, n, alternative='less').proportion_ci(c, 'exact')
  binom_pvalue(k, n, alpha)       binom.cdf(k, n, alpha)
  hb_pvalue(k, n, alpha)          min(exp(-n h(min(k/n, alpha), alpha)), e binom.cdf(k, n, alpha), 1)
"""
import json
import math
import os
import sys

import numpy as np
from scipy import special, stats

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, "fixtures", "bounds", "bounds.json")


def hb_pvalue(k, n, alpha):
    r = min(k / n, alpha)
    h = (r * math.log(r / alpha) if r > 0 else 0.0) + (1 - r) * (math.log1p(-r) - math.log1p(-alpha))
    return min(math.exp(-n * h), math.e * stats.binom.cdf(k, n, alpha), 1.0)


def cp_upper(k, n, c):
    return 1.0 if k == n else float(stats.beta.ppf(c, k + 1, n - k))


def evaluate(fn, args):
    if fn == "normal_quantile":
        return [float(stats.norm.ppf(args[0]))]
    if fn == "betainc":
        return [float(special.betainc(*args))]
    if fn == "beta_ppf":
        p, a, b = args
        return [float(stats.beta.ppf(p, a, b))]
    if fn == "binom_cdf":
        k, n, p = args
        return [float(stats.binom.cdf(int(k), int(n), p))]
    k, n, c = int(args[0]), int(args[1]), args[2]
    if fn == "wilson":
        ci = stats.binomtest(k, n).proportion_ci(c, method="wilson")
        return [float(ci.low), float(ci.high)]
    if fn == "wilson_upper":
        return [float(stats.binomtest(k, n, alternative="less").proportion_ci(c, method="wilson").high)]
    if fn == "exact":
        ci = stats.binomtest(k, n).proportion_ci(c, method="exact")
        return [float(ci.low), float(ci.high)]
    if fn == "cp_upper":
        return [cp_upper(k, n, c)]
    if fn == "binom_pvalue":
        return [float(stats.binom.cdf(k, n, c))]
    if fn == "hb_pvalue":
        return [hb_pvalue(k, n, c)]
    raise ValueError(f"unknown function {fn!r}")


def cases():
    out = []
    for p in [1e-12, 1e-6, 0.001, 0.01, 0.025, 0.05, 0.1, 0.3, 0.5, 0.7, 0.9, 0.95, 0.975, 0.99, 0.999]:
        out.append(("normal_quantile", [p]))
    for a, b, x in [(1, 1, 0.3), (0.5, 0.5, 0.2), (2, 11, 0.05), (12, 1, 0.9), (5, 7, 0.41),
                    (50, 450, 0.1), (0.1, 3, 1e-4), (300, 2, 0.995), (1, 300, 0.002)]:
        out.append(("betainc", [a, b, x]))
    for p, a, b in [(0.95, 1, 11), (0.95, 2, 10), (0.99, 4, 8), (0.05, 3, 9), (0.5, 12, 1),
                    (0.975, 1, 300), (0.9, 31, 270), (1e-6, 2, 2), (0.999999, 0.5, 40)]:
        out.append(("beta_ppf", [p, a, b]))
    for k, n, p in [(0, 11, 0.05), (1, 11, 0.05), (3, 11, 0.5), (0, 300, 0.01), (2, 300, 0.01),
                    (10, 1000, 0.02), (50, 100, 0.5), (99, 100, 0.9), (5, 20, 0.001)]:
        out.append(("binom_cdf", [k, n, p]))
    kn = [(0, 1), (1, 1), (0, 5), (2, 5), (5, 5), (0, 11), (1, 11), (2, 11), (5, 11), (11, 11),
          (0, 30), (3, 30), (0, 100), (1, 100), (7, 250), (40, 1000), (0, 5000)]
    for fn in ["wilson", "wilson_upper", "exact", "cp_upper"]:
        for k, n in kn:
            for c in [0.8, 0.95, 0.99]:
                out.append((fn, [k, n, c]))
    for fn in ["binom_pvalue", "hb_pvalue"]:
        for k, n in kn:
            if k == n and n > 1:
                continue
            for alpha in [0.01, 0.05, 0.2]:
                out.append((fn, [k, n, alpha]))
    return out


def main():
    if len(sys.argv) > 1 and sys.argv[1] == "--eval":
        for line in sys.stdin:
            parts = line.split()
            if not parts:
                continue
            vals = evaluate(parts[0], [float(x) for x in parts[1:]])
            print(" ".join(repr(v) for v in vals))
        return 0
    if len(sys.argv) > 2 and sys.argv[1] == "--check":
        with open(sys.argv[2]) as f:
            data = json.load(f)
        bad = 0
        for case in data["cases"]:
            got = evaluate(case["fn"], case["args"])
            for g, w in zip(got, case["want"]):
                if not math.isclose(g, w, rel_tol=1e-12, abs_tol=1e-15):
                    print(f"mismatch {case['fn']}{case['args']}: fixture {w!r}, scipy now {g!r}")
                    bad += 1
            if case["fn"] == "cp_upper":  # the Beta form equals scipy's root-finding exact CI
                k, n, c = case["args"]
                hi = stats.binomtest(int(k), int(n), alternative="less").proportion_ci(c, method="exact").high
                if not math.isclose(hi, case["want"][0], rel_tol=1e-9, abs_tol=5e-12):
                    print(f"mismatch cp_upper{case['args']} vs binomtest exact: {hi!r}")
                    bad += 1
        print(f"{len(data['cases'])} cases, {bad} mismatches")
        return 1 if bad else 0
    data = {
        "generator": "tests/reference/make_bound_fixtures.py",
        "scipy": __import__("scipy").__version__,
        "numpy": np.__version__,
        "cases": [{"fn": fn, "args": args, "want": evaluate(fn, args)} for fn, args in cases()],
    }
    os.makedirs(os.path.dirname(OUT), exist_ok=True)
    with open(OUT, "w") as f:
        json.dump(data, f, indent=1)
        f.write("\n")
    print(f"wrote {len(data['cases'])} cases to {OUT}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
