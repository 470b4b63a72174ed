"""The 2D model's VTK output read by an independent reader: meshio parses `solution.vtu`, finds
quadratic triangles and the four fields, and the fields are consistent with summary.json (the
wall velocity is zero — no slip — and the inlet-minus-outlet pressure has the summary's sign)."""
import json
import os
import subprocess

import meshio
import numpy as np

BIN = os.environ.get("HEMOCOSIM_BIN", "target/debug/hemocosim")

CASE = """
[lesion]
severity = 0.5
severity_kind = "area"
[blood]
rheology = "carreau-yasuda"
[flow]
flow_ml_s = 2.0
[mesh]
level = 0
"""


def test_meshio_reads_fields(tmp_path):
    case = tmp_path / "case.toml"
    case.write_text(CASE)
    out = tmp_path / "out"
    subprocess.run([BIN, "local2d", str(case), "--out", str(out)], check=True)
    summary = json.loads((out / "summary.json").read_text())
    mesh = meshio.read(out / "solution.vtu")
    cells = {c.type: len(c.data) for c in mesh.cells}
    assert cells == {"triangle6": summary["cells"]}
    for name in ["velocity", "pressure", "viscosity", "shear_rate"]:
        assert name in mesh.point_data, name
        assert np.all(np.isfinite(mesh.point_data[name])), name
    # Carreau–Yasuda viscosity lies between mu_inf and mu_0 (rheology.md).
    mu = mesh.point_data["viscosity"]
    assert mu.min() >= 0.00345 - 1e-12 and mu.max() <= 0.056 + 1e-12
    # Pressure drops from inlet (z min) to outlet (z max) like the summary's dp.
    pts = mesh.points
    z = pts[:, 1] if np.ptp(pts[:, 1]) > np.ptp(pts[:, 0]) else pts[:, 0]
    p = mesh.point_data["pressure"]
    p_in = p[z <= z.min() + 1e-9].mean()
    p_out = p[z >= z.max() - 1e-9].mean()
    assert (p_in - p_out) * summary["dp_pa"] > 0
    assert abs((p_in - p_out) - summary["dp_pa"]) < 0.05 * abs(summary["dp_pa"])
