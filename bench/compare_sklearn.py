#!/usr/bin/python3
"""The experiment suite written with scikit-learn, the paper's own stack, for a speed comparison
with `forceverify experiment suite` on the same data and configurations.

  online : R runs (same seeded shuffles as the C++ side) x l in {100, 50}, k = 11, cosine,
           a KNeighborsClassifier(algorithm='brute') refitted every 20 instances, one
           predict_proba per instance (tests/reference/online_sklearn.py:run_online);
  grid   : the 8 configurations of Table II (cosine k = 5, 11, 15, 21, 25; euclidean,
           manhattan, minkowski p = 3 with k = 11), l = 100, R runs;
  offline: `seeds` seeds x train fractions 0.15..1.0 (step 0.05) x the l grid 6/11..11/11:
           fit on the first round(f * train) train trials, predict_proba on validation and test.

Prints `suite_seconds online=.. grid=.. offline=.. total=..` (compute only; loading excluded)
and, with --check-report DIR (a `forceverify experiment suite --report DIR` folder), compares the
online and grid means with the C++ numbers and exits 1 on a difference.

Usage: compare_sklearn.py --data FEATURES.csv [--runs 30] [--seeds 10] [--check-report DIR]
"""
import argparse
import json
import math
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "reference"))
import online_sklearn as ref  # noqa: E402


def summarize(runs):
    keys = ["tp", "fp", "tn", "fn", "decided", "base_size", "bootstrap_verifications"]
    out = {k: float(np.mean([c[k] for c in runs])) for k in keys}
    prec = [c["tp"] / (c["tp"] + c["fp"]) for c in runs if c["tp"] + c["fp"] > 0]
    out["precision"] = float(np.mean(prec)) if prec else float("nan")
    return out


def online(X, y, runs, seed, ls=(100.0, 50.0)):
    res = {}
    n = len(y)
    for l in ls:
        counters = []
        for r in range(runs):
            order = ref.shuffled_order(n, seed + r)
            _, c, _ = ref.run_online(X, y, order, k=11, l=l, metric="cosine")
            counters.append(c)
        res[l] = summarize(counters)
    return res


GRID = [("cosine", 5), ("cosine", 11), ("cosine", 15), ("cosine", 21), ("cosine", 25),
        ("euclidean", 11), ("manhattan", 11), ("minkowski", 11)]


def grid(X, y, runs, seed):
    res = []
    n = len(y)
    for metric, k in GRID:
        counters = []
        for r in range(runs):
            order = ref.shuffled_order(n, seed + r)
            _, c, _ = ref.run_online(X, y, order, k=k, l=100.0, metric=metric, p=3.0)
            counters.append(c)
        res.append(((metric, k), summarize(counters)))
    return res


def offline(X, y, seeds, seed, k=11):
    n = len(y)
    test = 100 if 100 <= n // 4 else max(1, round(n * 100 / 704))
    rest = n - test
    val = min(max(1, round(rest * 0.2)), rest - 1)
    train = rest - val
    fractions = [i / 100 for i in range(15, 101, 5)]
    ls = [100.0 * c / k for c in range((k + 1) // 2, k + 1)]
    cells = {}
    for s in range(seeds):
        order = ref.shuffled_order(n, seed + s)
        te, va, tr = order[:test], order[test:test + val], order[test + val:]
        for f in fractions:
            m = min(train, max(1, int(math.floor(f * train + 0.5))))
            if m < k:
                continue
            clf = ref.make_classifier(k, "cosine", 2.0)
            clf.fit(X[tr[:m]], y[tr[:m]])
            for split, idx in (("validation", va), ("test", te)):
                proba = clf.predict_proba(X[idx])
                classes = list(clf.classes_)
                p_pos = proba[:, classes.index(1)] if 1 in classes else np.zeros(len(idx))
                votes = np.rint(p_pos * k).astype(int)
                for l in ls:
                    maj = np.maximum(votes, k - votes)
                    accept = 100.0 * maj >= l * k * (1 - 1e-12)
                    said_pos = votes > k - votes
                    truth = y[idx] == 1
                    c = cells.setdefault((f, l, split), np.zeros(5))
                    c += [np.sum(accept & said_pos & truth), np.sum(accept & said_pos & ~truth),
                          np.sum(accept & ~said_pos & ~truth), np.sum(accept & ~said_pos & truth),
                          np.sum(~accept)]
    return {key: v / seeds for key, v in cells.items()}


def check(report_dir, on, gr):
    bad = 0
    with open(os.path.join(report_dir, "online.json")) as f:
        cpp = json.load(f)
    for s in cpp["summaries"]:
        py = on[float(s["l_percent"])]
        for key in ("tp", "fp", "tn", "fn"):
            if abs(py[key] - s[key]) > 1e-9:
                print(f"online l={s['l_percent']}: {key} C++ {s[key]} vs sklearn {py[key]}")
                bad += 1
    with open(os.path.join(report_dir, "grid.json")) as f:
        cpp = json.load(f)
    for s, ((metric, k), py) in zip(cpp["rows"], gr):
        for key in ("tp", "fp", "tn", "fn"):
            if abs(py[key] - s[key]) > 1e-9:
                print(f"grid {metric} k={k}: {key} C++ {s[key]} vs sklearn {py[key]}")
                bad += 1
    print("numbers: C++ == scikit-learn for every online and grid mean" if not bad else
          f"numbers: {bad} differences")
    return bad


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", required=True, help="features CSV (forceverify features) or trial folder")
    ap.add_argument("--runs", type=int, default=30)
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--check-report")
    a = ap.parse_args()
    _, y, X = ref.read_data(a.data)
    c0 = time.process_time()
    t0 = time.perf_counter()
    on = online(X, y, a.runs, a.seed)
    t1 = time.perf_counter()
    gr = grid(X, y, a.runs, a.seed)
    t2 = time.perf_counter()
    offline(X, y, a.seeds, a.seed)
    t3 = time.perf_counter()
    for l, s in on.items():
        print(f"online l={l:g}: " + ", ".join(f"{k}={v:.2f}" for k, v in s.items()))
    for (metric, k), s in gr:
        print(f"grid {metric} k={k}: precision={s['precision']:.4f} tp={s['tp']:.1f} fp={s['fp']:.1f}")
    print(f"suite_seconds online={t1 - t0:.4f} grid={t2 - t1:.4f} offline={t3 - t2:.4f} total={t3 - t0:.4f} "
          f"cpu={time.process_time() - c0:.4f}")
    if a.check_report and check(a.check_report, on, gr):
        sys.exit(1)


if __name__ == "__main__":
    main()
