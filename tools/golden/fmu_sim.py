"""The golden check's FMU simulation: both FMUs (FMI 2 and FMI 3) driven by FMPy's
simulate_fmu over 30 steps of 5 ms with a sinusoidal inflow; every output is written with
Python's shortest round-trip repr, so equal files mean equal bits.

Usage: fmu_sim.py FMU_DIR OUT_DIR"""
import os
import sys

import numpy as np
from fmpy import simulate_fmu

OUTPUTS = ["P_in", "dP", "P_distal", "WSS_max", "FFR_running"]
DT, STEPS = 0.005, 30


def main(fmu_dir, out_dir):
    t = np.arange(STEPS + 1) * DT
    q = 1e-6 * (1.2 + 0.6 * np.sin(2 * np.pi * t / (STEPS * DT)))
    signals = np.array(list(zip(t, q, np.full_like(t, 1.2e4))),
                       dtype=[("time", np.float64), ("Q_in", np.float64), ("P_out", np.float64)])
    for version in (2, 3):
        path = os.path.join(fmu_dir, f"Stenosis2D-fmi{version}.fmu")
        res = simulate_fmu(path, stop_time=STEPS * DT, output_interval=DT, input=signals,
                           output=OUTPUTS)
        with open(os.path.join(out_dir, f"fmu-fmi{version}.csv"), "w") as f:
            f.write(",".join(res.dtype.names) + "\n")
            for row in res:
                f.write(",".join(repr(float(v)) for v in row) + "\n")


if __name__ == "__main__":
    main(*sys.argv[1:])
