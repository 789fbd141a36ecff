#!/usr/bin/python3
"""Oracle fixtures for the numeric core (signal, neighbours, votes), from scipy/sklearn.

Run with Debian's /usr/bin/python3 (python3-numpy, python3-scipy, python3-sklearn):

    /usr/bin/python3 tests/reference/make_core_fixtures.py [--out DIR]

writes DIR/{savgol,downsample,features,knn}.json (DIR defaults to
tests/reference/fixtures/core, the committed copy). All inputs come from fixed seeds
(numpy PCG64), so a rerun gives the same inputs; the outputs are whatever the installed
scipy/sklearn compute, which is what the C++ tests compare against. CTest runs this script
into the build directory and reruns the C++ fixture tests on its output (live cross-check),
so CI checks against the real libraries, not only the committed files.

Floats are written with repr() (json), i.e. round-trip exact.
"""
import argparse
import json
import os
import sys

import numpy as np
import scipy
import sklearn
from scipy.signal import savgol_coeffs, savgol_filter
from sklearn.metrics.pairwise import cosine_distances
from sklearn.neighbors import KNeighborsClassifier

HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT_OUT = os.path.join(HERE, "fixtures", "core")

# (window, order) pairs of the Savitzky-Golay table.
SAVGOL_PAIRS = [(1, 0), (3, 0), (3, 1), (5, 2), (5, 4), (7, 3), (9, 2), (11, 6), (15, 2),
                (15, 4), (21, 0), (21, 3), (31, 5), (41, 2)]


def meta():
    return {"generator": "tests/reference/make_core_fixtures.py",
            "numpy": np.__version__, "scipy": scipy.__version__,
            "sklearn": sklearn.__version__}


def tolist(a):
    return [float(v) for v in np.asarray(a, dtype=np.float64).ravel()]


def mean_downsample(x, r):
    """The authors' semantics: non-overlapping windows, the last one shorter."""
    return [float(np.mean(x[i:i + r])) for i in range(0, len(x), r)]


def force_trace(rng, positive, n=1000, rate=500.0):
    """A force-shaped Fz trace (N): approach, contact ramp, seating peak, release.

    Positive insertions seat with a sharp peak then relax; negative ones jam (a plateau
    that keeps rising) -- enough to give class structure, not a physical model.
    """
    t = np.arange(n) / rate
    contact = rng.uniform(0.3, 0.6)
    peak = contact + rng.uniform(0.4, 0.8)
    f = np.zeros(n)
    ramp = (t > contact) & (t <= peak)
    f[ramp] = -rng.uniform(15, 30) * ((t[ramp] - contact) / (peak - contact)) ** 1.5
    after = t > peak
    top = f[ramp][-1] if ramp.any() else -20.0
    if positive:
        f[after] = top * np.exp(-(t[after] - peak) / rng.uniform(0.02, 0.08)) - 2.0
    else:
        f[after] = top - rng.uniform(2, 8) * (t[after] - peak)
    f += rng.normal(0.0, 0.4, n) + rng.normal(0.0, 0.5)
    return f


def savgol_cases():
    rng = np.random.default_rng(20261213)
    cases = []
    for window, order in SAVGOL_PAIRS:
        for length in sorted({window, window + 1, 2 * window + 7, 97}):
            x = rng.normal(0.0, 3.0, length) + np.cumsum(rng.normal(0.0, 0.5, length))
            cases.append({"window": window, "order": order, "x": tolist(x),
                          "y": tolist(savgol_filter(x, window, order)),
                          "coeffs": tolist(savgol_coeffs(window, order))})
    # A force-shaped trace at the paper's defaults.
    x = force_trace(rng, True)
    cases.append({"window": 15, "order": 2, "x": tolist(x), "y": tolist(savgol_filter(x, 15, 2)),
                  "coeffs": tolist(savgol_coeffs(15, 2))})
    return cases


def downsample_cases():
    rng = np.random.default_rng(7)
    cases = []
    for length, factor in [(1, 1), (10, 1), (10, 10), (1000, 10), (1003, 10), (999, 10), (7, 3),
                           (5, 8), (101, 20), (64, 7)]:
        x = rng.normal(0.0, 10.0, length)
        cases.append({"factor": factor, "x": tolist(x), "y": mean_downsample(x, factor)})
    return cases


def feature_cases():
    """The whole pipeline: axis fz, [start, end) s with sample i at i / rate, savgol, reduce."""
    rng = np.random.default_rng(11)
    cases = []
    params = [  # (start, end, savgol window, order, reduce); end None = inf
        (0.0, None, 15, 2, 10),
        (0.2, 1.5, 15, 2, 10),
        (0.5, 1.234, 21, 3, 7),
        (0.0, None, 0, 0, 10),  # filter off
        (0.1, 1.9, 5, 2, 1),
    ]
    for i, (start, end, w, o, r) in enumerate(params):
        rate = 500.0 if i != 2 else 125.0
        x = force_trace(rng, i % 2 == 0, 1000, rate)
        t = np.arange(len(x)) / rate
        mask = (t >= start) & (t < (np.inf if end is None else end))
        cut = x[mask]
        filtered = savgol_filter(cut, w, o) if w else cut
        cases.append({"rate": rate, "start": start, "end": "inf" if end is None else end,
                      "savgol_window": w, "savgol_order": o, "reduce": r, "x": tolist(x),
                      "features": mean_downsample(filtered, r)})
    return cases


def tie_free(train, q, metric, p, k, min_gap):
    """True when the first k+1 sorted distances of q are separated by more than min_gap."""
    if metric == "cosine":
        d = cosine_distances(q[None, :], train)[0]
    else:
        pp = {"euclidean": 2, "manhattan": 1}.get(metric, p)
        d = (np.abs(train - q) ** pp).sum(axis=1) ** (1.0 / pp)
    s = np.sort(d)[:k + 1]
    return bool(np.all(np.diff(s) > min_gap * max(1.0, s[-1])))


def knn_dataset(name, train_x, train_y, query_x):
    out = {"name": name, "train_x": [tolist(r) for r in train_x], "train_y": [int(v) for v in train_y],
           "query_x": [tolist(r) for r in query_x], "runs": []}
    for metric, p in [("cosine", None), ("euclidean", None), ("manhattan", None), ("minkowski", 3.0)]:
        for k in [1, 5, 11, 12, 25]:
            kw = {"metric": metric, "algorithm": "brute", "n_neighbors": k}
            if p is not None:
                kw["p"] = p
            clf = KNeighborsClassifier(**kw).fit(train_x, train_y)
            keep = [i for i, q in enumerate(query_x) if tie_free(train_x, q, metric, p, k, 1e-9)]
            dist, ind = clf.kneighbors(query_x[keep])
            pred = clf.predict(query_x[keep])
            proba = clf.predict_proba(query_x[keep])[:, list(clf.classes_).index(1)]
            out["runs"].append({
                "metric": metric if p is None else "minkowski:%g" % p, "k": k, "queries": keep,
                "indices": ind.tolist(), "distances": [tolist(r) for r in dist],
                "predict": [int(v) for v in pred],
                "positive_votes": [int(round(v * k)) for v in proba]})
    return out


def knn_cases():
    rng = np.random.default_rng(42)
    datasets = []
    # Random vectors: gaussian with a shifted mean per class, some entries negative.
    n, dim = 300, 16
    y = rng.integers(0, 2, n + 40)
    x = rng.normal(0.0, 1.0, (n + 40, dim)) + 0.6 * y[:, None]
    datasets.append(knn_dataset("random", x[:n], y[:n], x[n:]))
    # Force-shaped vectors: the paper's pipeline (savgol 15:2, mean down-sampling) on
    # synthetic Fz traces; reduce 20 -> 50 features to keep the fixture small.
    n = 200
    y = rng.integers(0, 2, n + 30)
    feats = []
    for label in y:
        f = savgol_filter(force_trace(rng, bool(label)), 15, 2)
        feats.append(mean_downsample(f, 20))
    x = np.array(feats)
    datasets.append(knn_dataset("force", x[:n], y[:n], x[n:]))
    # sklearn's cosine for a zero row: 1 from everything (norm < 10 eps is left unscaled).
    zero = {"x": [0.0] * 4, "others": [[1.0, 2.0, 3.0, 4.0], [-1.0, 0.5, 0.0, 2.0], [0.0] * 4],
            "distances": tolist(cosine_distances(np.zeros((1, 4)),
                                                 np.array([[1.0, 2.0, 3.0, 4.0],
                                                           [-1.0, 0.5, 0.0, 2.0],
                                                           [0.0] * 4]))[0])}
    return {"datasets": datasets, "zero_cosine": zero}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=DEFAULT_OUT)
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    files = {"savgol.json": {"meta": meta(), "cases": savgol_cases()},
             "downsample.json": {"meta": meta(), "cases": downsample_cases()},
             "features.json": {"meta": meta(), "cases": feature_cases()},
             "knn.json": {"meta": meta(), **knn_cases()}}
    for name, content in files.items():
        path = os.path.join(args.out, name)
        with open(path, "w") as fh:
            json.dump(content, fh, separators=(",", ":"))
            fh.write("\n")
        print("wrote", path, os.path.getsize(path), "bytes", file=sys.stderr)


if __name__ == "__main__":
    main()
