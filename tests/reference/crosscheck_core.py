#!/usr/bin/python3
"""Live scipy/sklearn oracle on the real FERA traces (read in place, never copied).

    /usr/bin/python3 tests/reference/crosscheck_core.py --fera DIR

prints one JSON object on stdout: for every DIR/*_True.csv / *_False.csv (sorted by name)
the FZ_Base features under each parameter set of PARAMS (Savitzky-Golay with
scipy.signal.savgol_filter, then the authors' mean down-sampling), and, for the default
parameters, sklearn's KNeighborsClassifier(algorithm='brute') neighbours of the second half
of the files against the first half, for cosine and euclidean. Sample i is at i / 500 s
(the recorder's 500 Hz). tests/core/core_crosscheck_test.cc runs this and compares.
Nothing here is written to disk; the output is derived from unlicensed data.
"""
import argparse
import glob
import json
import os

import numpy as np
from scipy.signal import savgol_filter
from sklearn.neighbors import KNeighborsClassifier

RATE = 500.0
# (text form as FeatureParams prints it, start, end, savgol window, order, reduce)
PARAMS = [
    ("axis=fz window=0:inf savgol=15:2 reduce=10", 0.0, np.inf, 15, 2, 10),
    ("axis=fz window=0.5:1.5 savgol=31:4 reduce=7", 0.5, 1.5, 31, 4, 7),
    ("axis=fz window=0.25:inf savgol=off reduce=20", 0.25, np.inf, 0, 0, 20),
]


def features(fz, start, end, w, o, r):
    t = np.arange(len(fz)) / RATE
    cut = fz[(t >= start) & (t < end)]
    if w:
        cut = savgol_filter(cut, w, o)
    return [float(np.mean(cut[i:i + r])) for i in range(0, len(cut), r)]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--fera", required=True)
    args = ap.parse_args()
    files = sorted(glob.glob(os.path.join(args.fera, "*_True.csv")) +
                   glob.glob(os.path.join(args.fera, "*_False.csv")))
    out = {"files": [os.path.basename(f) for f in files], "features": {}, "knn": []}
    labels = np.array([1 if f.endswith("_True.csv") else 0 for f in files])
    fz_all = []
    for f in files:
        with open(f, newline="") as fh:
            header = fh.readline().strip().split(",")
        data = np.loadtxt(f, delimiter=",", skiprows=1, ndmin=2)
        fz_all.append(data[:, header.index("FZ_Base")])
    for text, start, end, w, o, r in PARAMS:
        out["features"][text] = [features(fz, start, end, w, o, r) for fz in fz_all]
    x = np.array(out["features"][PARAMS[0][0]])
    half = len(files) // 2
    for metric in ["cosine", "euclidean"]:
        for k in [1, 5, 11]:
            clf = KNeighborsClassifier(n_neighbors=k, metric=metric, algorithm="brute")
            clf.fit(x[:half], labels[:half])
            dist, ind = clf.kneighbors(x[half:])
            out["knn"].append({"metric": metric, "k": k, "train": half,
                               "indices": ind.tolist(), "distances": dist.tolist(),
                               "predict": clf.predict(x[half:]).tolist()})
    print(json.dumps(out))


if __name__ == "__main__":
    main()
