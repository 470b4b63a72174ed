"""Checks hemocosim's distribution quantiles against scipy.stats on the same probabilities.

usage: check_distributions.py DIR
  DIR/quantiles.csv  a header, then rows name,kind,loc,scale,min,max,u,x: hemocosim's quantile x
                     at probability u of distribution `kind` (normal: loc = mean, scale = sd;
                     log-normal: loc = median, scale = sigma, the bounds applying to ln X),
                     truncated to [min, max] where given ("none" otherwise)
Exits non-zero with a message if a quantile differs from scipy's by more than 1e-12 relative.

References: norm.ppf, lognorm.ppf, and truncnorm.ppf for the truncated ones. scipy forms the
truncated Phi(x) = Phi(a) + u * mass in log space, which loses the small 1 - Phi(x) near u = 1
when the upper bound is far (b = inf: one-sided lower truncations), far beyond 1e-12; so above
u = 1/2 the reference is the reflection Q(u; a, b) = -Q(1 - u; -b, -a) of the symmetric normal
(1 - u is exact there), which scipy evaluates in its accurate lower tail. The direct
truncnorm.ppf(u) error is printed alongside, for information.
"""

import csv
import math
import sys
from collections import defaultdict

import numpy as np
from scipy.stats import lognorm, norm, truncnorm

TOL = 1e-12


def standard_bounds(kind, loc, scale, lo, hi):
    """The truncation in standard-normal units."""
    if kind == "normal":
        return ((lo - loc) / scale if lo is not None else -np.inf,
                (hi - loc) / scale if hi is not None else np.inf)
    a = -np.inf if lo is None or lo == 0.0 else math.log(lo / loc) / scale
    b = np.inf if hi is None else math.log(hi / loc) / scale
    return a, b


def truncated_z(u, a, b):
    """scipy's truncated standard normal quantile, reflected above u = 1/2."""
    return truncnorm.ppf(u, a, b) if u <= 0.5 else -truncnorm.ppf(1.0 - u, -b, -a)


def reference(kind, loc, scale, lo, hi, u):
    """scipy's quantile at u, and the direct truncnorm.ppf(u) (None when not truncated)."""
    if lo is None and hi is None:
        if kind == "normal":
            return norm.ppf(u, loc=loc, scale=scale), None
        return lognorm.ppf(u, s=scale, scale=loc), None
    a, b = standard_bounds(kind, loc, scale, lo, hi)
    z, direct = truncated_z(u, a, b), truncnorm.ppf(u, a, b)
    if kind == "normal":
        return loc + scale * z, loc + scale * direct
    return loc * math.exp(scale * z), loc * math.exp(scale * direct)


def main():
    rows = defaultdict(list)
    with open(f"{sys.argv[1]}/quantiles.csv") as f:
        for r in csv.DictReader(f):
            bound = lambda v: None if v == "none" else float(v)
            key = (r["name"], r["kind"], float(r["loc"]), float(r["scale"]), bound(r["min"]),
                   bound(r["max"]))
            rows[key].append((float(r["u"]), float(r["x"])))
    worst_all, failures = 0.0, []
    for (name, kind, loc, scale, lo, hi), points in rows.items():
        worst, worst_u, worst_direct = 0.0, None, 0.0
        for u, x in points:
            ref, direct = reference(kind, loc, scale, lo, hi, u)
            err = abs(x - ref) / abs(ref)
            if err > worst:
                worst, worst_u = err, u
            if direct is not None:
                worst_direct = max(worst_direct, abs(x - direct) / abs(direct))
            if not err <= TOL:
                failures.append(f"{name} at u = {u!r}: hemocosim {x!r}, scipy {ref!r} "
                                f"(relative error {err:.3e})")
        worst_all = max(worst_all, worst)
        extra = f"; direct truncnorm.ppf {worst_direct:.2e}" if lo is not None or hi is not None else ""
        print(f"{name:22s} {len(points)} quantiles, max relative error {worst:.2e} "
              f"(at u = {worst_u!r}){extra}")
    if failures:
        sys.exit(f"{len(failures)} quantiles differ from scipy by more than {TOL:g}:\n"
                 + "\n".join(failures[:20]))
    print(f"all quantiles within {TOL:g} of scipy (max relative error {worst_all:.2e})")


if __name__ == "__main__":
    main()
