#!/usr/bin/env python3
"""The peer of `myoteleop bench modeswitch`: scikit-learn's SVC (LIBSVM) with C = 1, gamma = 10
on the same files.

    myoteleop bench modeswitch --points 20000 --save-data /tmp/msbench
    /usr/bin/time -v python3 benches/modeswitch_sklearn.py /tmp/msbench

Prints fit time, support vectors, test accuracy, one prediction's median latency and the
fraction of test labels equal to the Rust model's (rust_test_labels.csv).
"""

import sys
import time
from pathlib import Path

import numpy as np
from sklearn.svm import SVC


def load(path):
    a = np.loadtxt(path, delimiter=",", skiprows=1)
    return a[:, :2], a[:, 2].astype(int)


def main():
    d = Path(sys.argv[1] if len(sys.argv) > 1 else "/tmp/msbench")
    x, y = load(d / "train.csv")
    tx, ty = load(d / "test.csv")
    # cache_size 200 MB: scikit-learn's default, and what the Rust side uses
    m = SVC(C=1.0, gamma=10.0, kernel="rbf", cache_size=200)
    t = time.perf_counter()
    m.fit(x, y)
    fit_s = time.perf_counter() - t
    pred = m.predict(tx)
    lat = []
    for v in tx[:2000]:
        v = v.reshape(1, 2)
        t = time.perf_counter()
        m.predict(v)
        lat.append((time.perf_counter() - t) * 1e6)
    print(f"scikit-learn {__import__('sklearn').__version__} SVC(C=1, gamma=10), {len(x)} points")
    print(f"  fit               {fit_s:.2f} s")
    print(f"  support vectors   {int(m.n_support_.sum())}")
    print(f"  test accuracy     {100 * np.mean(pred == ty):.2f}% ({len(ty)} points)")
    print(f"  predict (1 point) median {np.median(lat):.1f} µs (Python call overhead included)")
    rust = d / "rust_test_labels.csv"
    if rust.exists():
        r = np.loadtxt(rust, skiprows=1).astype(int)
        print(f"  labels equal to the Rust model's: {100 * np.mean(r == pred):.2f}%")


if __name__ == "__main__":
    main()
