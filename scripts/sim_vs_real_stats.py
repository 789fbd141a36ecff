#!/usr/bin/python3
"""Statistics of Fz insertion traces, real vs simulated, as the Markdown table of docs/SIMULATOR.md.

Usage: scripts/sim_vs_real_stats.py REAL_DIR SIM_DIR
  REAL_DIR, SIM_DIR: folders of per-trial CSVs (Timestamp,FX_Base,FY_Base,FZ_Base,...; label from
  the *_True.csv / *_False.csv suffix), e.g. /work/shared/data/fera and the output of
  `forceverify simulate --out SIM_DIR`.
Each statistic is computed per trace, then summarised over the traces of a folder as
median [10th - 90th percentile]. Needs numpy and scipy (Debian python3-numpy, python3-scipy).
"""
import glob
import os
import sys

import numpy as np
from scipy.signal import savgol_filter


def trace_stats(path):
    a = np.genfromtxt(path, delimiter=',', names=True)
    t, fz = a['Timestamp'], a['FZ_Base']
    resid = fz - savgol_filter(fz, 15, 2)
    smooth = savgol_filter(fz, 15, 2)
    bias = np.median(fz[:100])                      # first 0.2 s: approach
    above = np.nonzero(smooth > bias + 6.0)[0]      # contact: smoothed Fz 6 N above the bias
    return {
        'approach level (median Fz, 0-0.2 s) [N]': bias,
        'approach sd (Fz, 0-0.3 s) [N]': np.std(fz[:150]),
        'noise sd while moving (Fz - savgol 15:2, 0-0.3 s) [N]': np.std(resid[:150]),
        'noise sd at rest (Fz - savgol 15:2, last 0.5 s) [N]': np.std(resid[-250:]),
        'contact time (savgol Fz > level + 6 N) [s]': t[above[0]] if above.size else np.nan,
        'peak Fz [N]': fz.max(),
        'min Fz [N]': fz.min(),
        'final level (mean Fz, last 0.2 s) [N]': fz[-100:].mean(),
        'label': 1 if path.endswith('_True.csv') else 0,
    }


def summarise(values):
    v = np.asarray([x for x in values if np.isfinite(x)])
    if v.size == 0:
        return 'n/a'
    return '%.2f [%.2f - %.2f]' % (np.median(v), np.percentile(v, 10), np.percentile(v, 90))


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    folders = sys.argv[1:]
    stats = []
    for folder in folders:
        files = sorted(glob.glob(os.path.join(folder, '*_True.csv')) +
                       glob.glob(os.path.join(folder, '*_False.csv')))
        if not files:
            sys.exit('%s: no *_True.csv / *_False.csv files' % folder)
        stats.append([trace_stats(f) for f in files])
    keys = [k for k in stats[0][0] if k != 'label']
    print('| statistic | class | real (%d traces) | simulated (%d traces) |' % (len(stats[0]), len(stats[1])))
    print('|---|---|---|---|')
    for k in keys:
        for label, name in ((1, 'positive'), (0, 'negative')):
            cells = [summarise(s[k] for s in st if s['label'] == label) for st in stats]
            print('| %s | %s | %s | %s |' % (k, name, cells[0], cells[1]))
    for i, st in enumerate(stats):
        missing = sum(1 for s in st if not np.isfinite(s['contact time (savgol Fz > level + 6 N) [s]']))
        print('\n%s: %d of %d traces never rise 6 N above their approach level.' % (
            folders[i], missing, len(st)), end='')
    print()


if __name__ == '__main__':
    main()
