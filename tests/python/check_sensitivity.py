"""Checks hemocosim's designs and Sobol estimators against scipy and SALib on the same numbers.

usage: check_sensitivity.py DIR
  DIR/sobol.csv       the unscrambled Sobol points hemocosim wrote (rows, one column per dim)
  DIR/saltelli.csv    k, N, then the model outputs y in hemocosim's block order
                      (A, AB_1 .. AB_k, B; N rows each)
  DIR/indices.csv     hemocosim's S1 and ST per input
Exits non-zero with a message if anything differs.
"""

import sys

import numpy as np
from SALib.analyze import sobol as sobol_analyze
from scipy.stats import qmc


def main():
    d = sys.argv[1]
    ours = np.loadtxt(f"{d}/sobol.csv", delimiter=",", ndmin=2)
    n, dim = ours.shape
    ref = qmc.Sobol(d=dim, scramble=False, bits=32).random(n)
    bad = np.argwhere(ours != ref)
    if bad.size:
        r, c = bad[0]
        sys.exit(f"Sobol point {r} dimension {c}: hemocosim {ours[r, c]!r}, scipy {ref[r, c]!r} ({len(bad)} differ)")
    print(f"sobol: {n} points x {dim} dimensions identical to scipy's")

    with open(f"{d}/saltelli.csv") as f:
        k, base = (int(x) for x in f.readline().split(","))
        y = np.array([float(x) for x in f.read().split()])
    blocks = y.reshape(k + 2, base)
    # SALib's order without second order: per base row r, A_r, AB_r1 .. AB_rk, B_r
    y_salib = blocks.T.reshape(-1)
    problem = {"num_vars": k, "names": [f"x{i + 1}" for i in range(k)], "bounds": [[0, 1]] * k}
    res = sobol_analyze.analyze(problem, y_salib, calc_second_order=False, print_to_console=False)
    idx = np.loadtxt(f"{d}/indices.csv", delimiter=",", ndmin=2)
    for i in range(k):
        for name, salib, ours_v in [("S1", res["S1"][i], idx[i, 0]), ("ST", res["ST"][i], idx[i, 1])]:
            if abs(salib - ours_v) > 1e-10:
                sys.exit(f"x{i + 1} {name}: hemocosim {ours_v!r}, SALib {salib!r}")
        print(f"x{i + 1}: S1 {idx[i, 0]:.6f} ST {idx[i, 1]:.6f} (SALib {res['S1'][i]:.6f} {res['ST'][i]:.6f})")


if __name__ == "__main__":
    main()
