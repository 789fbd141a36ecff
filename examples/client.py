#!/usr/bin/env python3
"""Minimal Python client of `forceverify serve` (standard library only).

    FV_TOKEN=secret python3 examples/client.py trial.csv [positive|negative] [--url http://127.0.0.1:8470] [--task default]

Submits the per-trial CSV (Timestamp,FX_Base,FY_Base,FZ_Base,MuX_Base,MuY_Base,MuZ_Base,...);
if the service asks for verification, posts the height check's result given on the command line.
"""
import argparse
import csv
import json
import os
import sys
import urllib.error
import urllib.request


def call(method, url, body=None, token=None):
    req = urllib.request.Request(url, method=method, data=json.dumps(body).encode() if body is not None else None)
    req.add_header("Content-Type", "application/json")
    if token:
        req.add_header("Authorization", f"Bearer {token}")
    try:
        with urllib.request.urlopen(req, timeout=5) as r:
            return r.status, json.load(r)
    except urllib.error.HTTPError as e:
        return e.code, json.load(e)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("csv")
    p.add_argument("height_check", nargs="?", choices=["positive", "negative"])
    p.add_argument("--url", default="http://127.0.0.1:8470")
    p.add_argument("--task", default="default")
    a = p.parse_args()
    with open(a.csv, newline="") as f:
        rows = list(csv.reader(f))[1:]
    t = [float(r[0]) for r in rows]
    names = ["fx", "fy", "fz", "mx", "my", "mz"]
    samples = {n: [float(r[i + 1]) for r in rows] for i, n in enumerate(names)}
    rate = round((len(t) - 1) / (t[-1] - t[0]))
    status, v = call("POST", f"{a.url}/v1/tasks/{a.task}/trials",
                     {"samples": samples, "sample_rate_hz": rate, "trace_id": os.path.basename(a.csv)})
    if status != 201:
        print(f"no verdict ({status} {v}): verify this insertion", file=sys.stderr)
        return 3
    print(f"trial {v['trial_id']}: {v['verdict']} ({v['positive_votes']}/{v['k']})",
          "verification required" if v["verify_required"] else "")
    if v["verify_required"] and a.height_check:
        status, r = call("POST", f"{a.url}/v1/trials/{v['trial_id']}/label",
                         {"label": a.height_check, "source": "height_check"}, os.environ.get("FV_TOKEN"))
        print(status, r)
        return 0 if status in (200, 201) else 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
