#!/usr/bin/python3
"""scikit-learn reference of forceverify's online self-supervised protocol.

The protocol as include/forceverify/verifier.h states it, written the way the paper's authors
would with their stack: a KNeighborsClassifier (algorithm='brute') refitted on the growing base
set, predict_proba for the votes, the l-Value rule on the majority's share.

  1. Bootstrap: every instance is verified until the base holds >= max(B, k) trials and
     >= ceil(k/2) (or --bootstrap-per-class) of each class; that instance's record fits the
     model and resets the refit counter.
  2. Afterwards each instance is decided by the model of the last refit; uncertain ->
     verified (label = truth), joins the base at once, the model only at the next refit.
  3. every_n: the counter counts every post-bootstrap instance, refit when it reaches N;
     immediate: refit after every verified instance.

Orders: `given` (stored order) or the same shuffles as the C++ experiments
(ShuffledOrder: Fisher-Yates over std::mt19937_64(seed + run) with rejection sampling),
re-implemented here so both sides replay identical streams.

Data: a features CSV as `forceverify features` writes it (id,label,x0..), or a folder of
per-trial CSVs (*_True.csv / *_False.csv, FZ_Base column) whose features are computed here
with scipy.signal.savgol_filter(15, 2) and the mean down-sampling (factor 10).

Usage:
  online_sklearn.py --data FEATURES.csv --l 100 --order given --out trials.csv
  online_sklearn.py --make-fixture DIR     (writes the committed fixture, see below)
  online_sklearn.py --check-binary FV      (live: the C++ experiment equals this, trial for trial)
"""
import argparse
import csv
import json
import math
import os
import subprocess
import sys
import tempfile

import numpy as np

MASK64 = (1 << 64) - 1


class MT19937_64:
    """std::mt19937_64 (the C++ standard's parameters and seeding)."""

    def __init__(self, seed):
        self.mt = [0] * 312
        self.mt[0] = seed & MASK64
        for i in range(1, 312):
            prev = self.mt[i - 1]
            self.mt[i] = (6364136223846793005 * (prev ^ (prev >> 62)) + i) & MASK64
        self.index = 312

    def _twist(self):
        mt = self.mt
        for i in range(312):
            x = (mt[i] & 0xFFFFFFFF80000000) | (mt[(i + 1) % 312] & 0x7FFFFFFF)
            xa = x >> 1
            if x & 1:
                xa ^= 0xB5026F5AA96619E9
            mt[i] = mt[(i + 156) % 312] ^ xa
        self.index = 0

    def __call__(self):
        if self.index >= 312:
            self._twist()
        y = self.mt[self.index]
        self.index += 1
        y ^= (y >> 29) & 0x5555555555555555
        y ^= (y << 17) & 0x71D67FFFEDA60000
        y ^= (y << 37) & 0xFFF7EEE000000000
        y ^= y >> 43
        return y & MASK64


def uniform_up_to(rng, bound):
    rng_range = bound + 1
    limit = MASK64 - ((MASK64 % rng_range) + 1) % rng_range
    while True:
        v = rng()
        if v <= limit:
            return v % rng_range


def shuffled_order(n, seed):
    order = list(range(n))
    rng = MT19937_64(seed)
    for i in range(n, 1, -1):
        j = uniform_up_to(rng, i - 1)
        order[i - 1], order[j] = order[j], order[i - 1]
    return order


def read_features_csv(path):
    ids, labels, rows = [], [], []
    with open(path, newline="") as f:
        reader = csv.reader(f)
        header = next(reader)
        if header[:2] != ["id", "label"]:
            raise SystemExit(f"{path}: expected a header id,label,x0,... got {header[:3]}")
        for line_no, row in enumerate(reader, start=2):
            ids.append(row[0])
            if row[1] not in ("0", "1"):
                raise SystemExit(f"{path}:{line_no}: field label: expected 0 or 1, got '{row[1]}'")
            labels.append(int(row[1]))
            rows.append([float(v) for v in row[2:]])
    return ids, np.array(labels, dtype=int), np.array(rows, dtype=float)


def read_trial_folder(path, window=15, order=2, reduce=10):
    from scipy.signal import savgol_filter

    names = sorted(n for n in os.listdir(path) if n.endswith("_True.csv") or n.endswith("_False.csv"))
    ids, labels, rows = [], [], []
    for name in names:
        with open(os.path.join(path, name), newline="") as f:
            reader = csv.reader(f)
            header = next(reader)
            col = header.index("FZ_Base")
            fz = np.array([float(r[col]) for r in reader])
        smooth = savgol_filter(fz, window, order)
        feats = [smooth[i:i + reduce].mean() for i in range(0, len(smooth), reduce)]
        ids.append(name.rsplit("_", 1)[0])
        labels.append(1 if name.endswith("_True.csv") else 0)
        rows.append(feats)
    return ids, np.array(labels, dtype=int), np.array(rows, dtype=float)


def read_data(path):
    if os.path.isdir(path):
        return read_trial_folder(path)
    return read_features_csv(path)


def make_classifier(k, metric, p):
    from sklearn.neighbors import KNeighborsClassifier

    if metric == "minkowski":
        return KNeighborsClassifier(n_neighbors=k, algorithm="brute", metric="minkowski", p=p)
    return KNeighborsClassifier(n_neighbors=k, algorithm="brute", metric=metric)


def run_online(X, y, order, k=11, l=100.0, metric="cosine", p=3.0, bootstrap=20,
               per_class=-1, refit="every_n", refit_every=20, window=100):
    """One run. Returns (per-trial rows, counters, window series)."""
    per_class = (k + 1) // 2 if per_class < 0 else per_class
    need_total = max(bootstrap, k)
    base = []
    model = None
    model_size = 0
    since = 0
    bootstrapping = True
    counters = dict(processed=0, bootstrap_verifications=0, uncertain_verifications=0, decided=0,
                    tp=0, fp=0, tn=0, fn=0, base_size=0, refits=0)
    trials = []
    recent = []
    series = []
    for step, idx in enumerate(order):
        verdict = "uncertain"
        pos_votes = 0
        kk = 0
        if model is not None and model_size >= k:
            proba = model.predict_proba(X[idx:idx + 1])[0]
            classes = list(model.classes_)
            p_pos = proba[classes.index(1)] if 1 in classes else 0.0
            pos_votes = int(round(p_pos * k))
            kk = k
            n_c = max(pos_votes, k - pos_votes)
            majority = "positive" if pos_votes > k - pos_votes else "negative"
            if 100.0 * n_c >= l * k * (1 - 1e-12):
                verdict = majority
        truth = int(y[idx])
        was_bootstrap = bootstrapping
        counters["processed"] += 1
        verified = verdict == "uncertain"
        if verified:
            counters["bootstrap_verifications" if bootstrapping else "uncertain_verifications"] += 1
            base.append(idx)
        else:
            counters["decided"] += 1
            said = verdict == "positive"
            key = ("tp" if truth else "fp") if said else ("fn" if truth else "tn")
            counters[key] += 1
        counters["base_size"] = len(base)
        do_refit = False
        if bootstrapping:
            npos = int(sum(y[base]))
            if len(base) >= need_total and npos >= per_class and len(base) - npos >= per_class:
                bootstrapping = False
                do_refit = True
        elif refit == "immediate":
            do_refit = verified
        else:
            since += 1
            do_refit = since >= refit_every
        if do_refit:
            model = make_classifier(k, metric, p)
            model.fit(X[base], y[base])
            model_size = len(base)
            since = 0
            counters["refits"] += 1
        trials.append(dict(step=step, index=idx, truth=truth, verdict=verdict,
                           verified=int(verified), bootstrap=int(was_bootstrap),
                           positive_votes=pos_votes, k=kk))
        recent.append((verified, verdict, truth))
        if len(recent) > window:
            recent.pop(0)
        tp = sum(1 for v, d, t in recent if not v and d == "positive" and t == 1)
        fp = sum(1 for v, d, t in recent if not v and d == "positive" and t == 0)
        unc = sum(1 for v, d, t in recent if v)
        series.append((tp / (tp + fp) if tp + fp else float("nan"), unc / len(recent)))
    return trials, counters, series


def write_trials(path, ids, trials):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["step", "index", "id", "truth", "verdict", "verified", "bootstrap",
                    "positive_votes", "k"])
        for t in trials:
            w.writerow([t["step"], t["index"], ids[t["index"]], t["truth"], t["verdict"],
                        t["verified"], t["bootstrap"], t["positive_votes"], t["k"]])


# ---- committed fixture ------------------------------------------------------------------
# A small synthetic feature dataset (numpy RandomState(20261213), stable across numpy
# versions): two overlapping classes of 30-dim "profiles" (a bump whose position and height
# depend on the class, plus noise and a few outliers), 160 trials, 70 positive. Continuous
# values, so no two distances tie. Configurations cover l, k, metric and both refit policies.
FIXTURE_CONFIGS = [
    dict(name="cos_l100_k11_every20", k=11, l=100.0, metric="cosine", refit="every_n", refit_every=20),
    dict(name="cos_l50_k11_every20", k=11, l=50.0, metric="cosine", refit="every_n", refit_every=20),
    dict(name="cos_l80_k5_every7", k=5, l=80.0, metric="cosine", refit="every_n", refit_every=7),
    dict(name="cos_l100_k11_immediate", k=11, l=100.0, metric="cosine", refit="immediate", refit_every=20),
    dict(name="euc_l100_k11_every20", k=11, l=100.0, metric="euclidean", refit="every_n", refit_every=20),
    dict(name="man_l90_k7_every20", k=7, l=90.0, metric="manhattan", refit="every_n", refit_every=20),
    dict(name="mink3_l100_k11_every20", k=11, l=100.0, metric="minkowski", refit="every_n", refit_every=20),
]


def make_fixture_data():
    rs = np.random.RandomState(20261213)
    n, dim, n_pos = 160, 30, 70
    labels = np.array([1] * n_pos + [0] * (n - n_pos))
    rs.shuffle(labels)
    t = np.arange(dim)
    rows = []
    for lab in labels:
        centre = (15.0 if lab else 11.0) + rs.normal(0, 1.5)
        height = (20.0 if lab else 24.0) * math.exp(rs.normal(0, 0.2))
        x = -4.0 + rs.normal(0, 0.8) + height / (1 + np.exp(-(t - centre) * 1.2)) + rs.normal(0, 1.0, dim)
        if rs.rand() < 0.05:
            x[rs.randint(dim)] += rs.uniform(15, 30)
        rows.append(x)
    ids = [f"syn_{i:03d}" for i in range(n)]
    return ids, labels, np.array(rows)


def make_fixture(out_dir):
    os.makedirs(out_dir, exist_ok=True)
    ids, y, X = make_fixture_data()
    with open(os.path.join(out_dir, "features.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["id", "label"] + [f"x{i}" for i in range(X.shape[1])])
        for i in range(len(ids)):
            w.writerow([ids[i], int(y[i])] + [repr(float(v)) for v in X[i]])
    orders = {"given": list(range(len(ids))), "shuffled_seed7": shuffled_order(len(ids), 7)}
    manifest = {"generator": "tests/reference/online_sklearn.py --make-fixture", "configs": []}
    for cfg in FIXTURE_CONFIGS:
        for order_name, order in orders.items():
            trials, counters, _ = run_online(X, y, order, k=cfg["k"], l=cfg["l"],
                                             metric=cfg["metric"], p=3.0, refit=cfg["refit"],
                                             refit_every=cfg["refit_every"])
            name = f"{cfg['name']}_{order_name}"
            write_trials(os.path.join(out_dir, name + ".csv"), ids, trials)
            manifest["configs"].append(dict(cfg, name=name, order=order_name, p=3.0,
                                            bootstrap=20, counters=counters))
    manifest["orders"] = orders
    with open(os.path.join(out_dir, "manifest.json"), "w") as f:
        json.dump(manifest, f, indent=1)
    print(f"fixture written to {out_dir}: {len(manifest['configs'])} streams")


def check_binary(binary):
    """Live check: simulate a small cell with the C++ binary, run its experiment in stored
    order, run this reference on the same trial files, compare every decision."""
    with tempfile.TemporaryDirectory() as tmp:
        data = os.path.join(tmp, "sim")
        subprocess.run([binary, "simulate", "--out", data, "--trials", "150", "--positives", "63",
                        "--seed", "5"], check=True, stdout=subprocess.DEVNULL)
        ids, y, X = read_trial_folder(data)
        failures = 0
        for l, refit in ((100, "every_n"), (50, "every_n"), (100, "immediate")):
            report = os.path.join(tmp, f"r_{l}_{refit}")
            subprocess.run([binary, "experiment", "online", "--data", data, "--order", "given",
                            "--l", str(l), "--refit", refit, "--report", report, "--no-figures",
                            "--quiet"], check=True)
            with open(os.path.join(report, "online_trials.csv"), newline="") as f:
                cpp = list(csv.DictReader(f))
            trials, counters, _ = run_online(X, y, list(range(len(ids))), l=float(l), refit=refit)
            if len(cpp) != len(trials):
                print(f"l={l} {refit}: {len(cpp)} C++ trials vs {len(trials)}")
                failures += 1
                continue
            for c, t in zip(cpp, trials):
                if (c["id"] != ids[t["index"]] or c["verdict"] != t["verdict"]
                        or int(c["positive_votes"]) != t["positive_votes"]):
                    print(f"l={l} {refit}: step {t['step']} trial {ids[t['index']]}: C++ "
                          f"{c['verdict']} ({c['positive_votes']} votes), sklearn {t['verdict']} "
                          f"({t['positive_votes']} votes)")
                    failures += 1
                    break
            print(f"l={l} {refit}: {len(trials)} trials compared, counters {counters}")
        if failures:
            sys.exit(1)
        print("OK: the C++ experiment equals the scikit-learn reference trial for trial")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data")
    ap.add_argument("--k", type=int, default=11)
    ap.add_argument("--l", type=float, default=100.0)
    ap.add_argument("--metric", default="cosine")
    ap.add_argument("--p", type=float, default=3.0)
    ap.add_argument("--bootstrap", type=int, default=20)
    ap.add_argument("--bootstrap-per-class", type=int, default=-1)
    ap.add_argument("--refit", default="every_n", choices=["every_n", "immediate"])
    ap.add_argument("--refit-every", type=int, default=20)
    ap.add_argument("--order", default="given", help="given, or shuffled:SEED")
    ap.add_argument("--out", help="per-trial CSV")
    ap.add_argument("--make-fixture")
    ap.add_argument("--check-binary")
    a = ap.parse_args()
    if a.make_fixture:
        make_fixture(a.make_fixture)
        return
    if a.check_binary:
        check_binary(a.check_binary)
        return
    if not a.data:
        ap.error("--data is required")
    ids, y, X = read_data(a.data)
    order = list(range(len(ids))) if a.order == "given" else shuffled_order(len(ids), int(a.order.split(":")[1]))
    trials, counters, _ = run_online(X, y, order, k=a.k, l=a.l, metric=a.metric, p=a.p,
                                     bootstrap=a.bootstrap, per_class=a.bootstrap_per_class,
                                     refit=a.refit, refit_every=a.refit_every)
    if a.out:
        write_trials(a.out, ids, trials)
    print(json.dumps(counters))


if __name__ == "__main__":
    main()
