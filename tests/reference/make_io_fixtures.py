#!/usr/bin/python3
"""Writes the .npy fixtures of tests/core/io_npy_test.cc (NpyFixtureTest) with numpy.

    make_io_fixtures.py --out DIR     write the fixtures into DIR
    make_io_fixtures.py --check DIR   regenerate in a temporary folder and compare with DIR
                                      (dtype, shape, memory order, values), exit 1 if different

The arrays are pure formulas (no random numbers), so the C++ test recomputes the expected
values itself: X[i, j] = (4 * i + j) / 7.0 - 0.5 for a 3 x 4 array.
"""
import argparse
import os
import sys
import tempfile

import numpy as np


def arrays():
    x = np.arange(12, dtype=np.float64).reshape(3, 4) / 7.0 - 0.5
    return {
        'f8_v1.npy': (x, (1, 0)),
        'f8_v2.npy': (x, (2, 0)),
        'f4.npy': (x.astype('<f4'), (1, 0)),
        'i8.npy': (np.array([0, 1, -5, 2**40], dtype='<i8'), (1, 0)),
        'i4.npy': (np.array([0, 1, -5], dtype='<i4'), (1, 0)),
        'u1.npy': (np.array([0, 1, 255], dtype='|u1'), (1, 0)),
        'b1.npy': (np.array([True, False, True]), (1, 0)),
        'fortran.npy': (np.asfortranarray(x), (1, 0)),
        'big_endian.npy': (x.astype('>f8'), (1, 0)),
    }


def write(out):
    os.makedirs(out, exist_ok=True)
    for name, (a, version) in arrays().items():
        with open(os.path.join(out, name), 'wb') as f:
            np.lib.format.write_array(f, a, version=version)


def check(committed):
    with tempfile.TemporaryDirectory() as tmp:
        write(tmp)
        bad = []
        for name in arrays():
            a = np.load(os.path.join(committed, name))
            b = np.load(os.path.join(tmp, name))
            same = (a.dtype == b.dtype and a.shape == b.shape and
                    a.flags['F_CONTIGUOUS'] == b.flags['F_CONTIGUOUS'] and np.array_equal(a, b))
            if not same:
                bad.append(name)
        if bad:
            print('fixtures differ from what numpy writes now:', ', '.join(bad))
            return 1
    print('io fixtures equal numpy %s output' % np.__version__)
    return 0


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument('--out')
    g.add_argument('--check')
    args = p.parse_args()
    if args.out:
        write(args.out)
        return 0
    return check(args.check)


if __name__ == '__main__':
    sys.exit(main())
