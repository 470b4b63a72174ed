"""The 2D lesion model as FMI 2.0 / 3.0 co-simulation FMUs, checked with FMPy (pinned in
tools/requirements-test.txt).

The FMUs are built by `cargo run -p tools -- fmu` into target/fmu/ (`HEMOCOSIM_FMU_DIR`
overrides). Checks: FMPy's validation finds no problem; `simulate_fmu` runs both with an input
table, and FMI 2 and FMI 3 give the same outputs; a master loop driving the FMU reproduces
`hemocosim local2d` in waveform mode on the same inputs (series.csv holds shortest round-trip
decimals, so the comparison is to 1e-12 relative: both call the same solver with the same
inputs, and the only difference is the path the numbers take); a constant flow gives the steady
pressure drop of `hemocosim local2d` in steady mode (the BDF2 steps from the steady initial
condition stay on it up to the Newton tolerance, 1e-9 relative residual: asserted to 1e-6).
The FMU and `local2d` run on their default mesh, the graded one.
"""
import csv
import json
import os
import subprocess

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

BIN = os.environ.get("HEMOCOSIM_BIN", "target/debug/hemocosim")
FMU_DIR = os.environ.get("HEMOCOSIM_FMU_DIR", "target/fmu")
FMU2 = os.path.join(FMU_DIR, "Stenosis2D-fmi2.fmu")
FMU3 = os.path.join(FMU_DIR, "Stenosis2D-fmi3.fmu")
OUTPUTS = ["P_in", "dP", "P_distal", "WSS_max", "FFR_running"]
P_OUT = 10000.0  # Pa
DT = 0.005  # s, the FMU's default max_step
STEPS = 20


def flow(t):
    """A smooth positive coronary-like flow [m^3/s]."""
    return 1e-6 * (1.0 + 0.5 * np.sin(2 * np.pi * t / (STEPS * DT)))


@pytest.mark.parametrize("path", [FMU2, FMU3])
def test_validate(path):
    assert os.path.isfile(path), f"{path} missing: run `cargo run -p tools -- fmu`"
    assert validate_fmu(path) == []
    md = read_model_description(path)
    units = {v.name: v.declaredType or v.unit for v in md.modelVariables}
    assert units["Q_in"] == "m3/s" and units["P_out"] == "Pa" and units["WSS_max"] == "Pa"


def simulate(path):
    t = np.arange(STEPS + 1) * DT
    signals = np.array(
        list(zip(t, flow(t), np.full_like(t, P_OUT))),
        dtype=[("time", np.float64), ("Q_in", np.float64), ("P_out", np.float64)],
    )
    return simulate_fmu(
        path,
        stop_time=STEPS * DT,
        output_interval=DT,
        input=signals,
        output=OUTPUTS,
    )


def test_simulate_fmi2_and_fmi3_agree():
    r2 = simulate(FMU2)
    r3 = simulate(FMU3)
    assert len(r2) == STEPS + 1
    for name in OUTPUTS:
        assert np.all(np.isfinite(r2[name]))
        np.testing.assert_array_equal(r2[name], r3[name])
    # the input table drives the model (at 10 Hz the drop is mostly inertial, and it turns
    # negative while the flow decelerates), and the running FFR stays a pressure ratio below 1
    assert r2["dP"].max() - r2["dP"].min() > 100.0
    assert 0.9 < r2["FFR_running"][-1] < 1.0


def run_local2d(tmp_path, flow_section):
    case = tmp_path / "case.toml"
    case.write_text(
        "[lesion]\nseverity = 0.5\nseverity_kind = \"area\"\n"
        "[output]\nvtk = false\n" + flow_section
    )
    out = tmp_path / "out"
    subprocess.run([BIN, "local2d", str(case), "--out", str(out), "-q"], check=True)
    return out


def test_master_loop_reproduces_local2d_waveform(tmp_path):
    t = np.arange(STEPS + 1) * DT
    with open(tmp_path / "wave.csv", "w") as f:
        f.write("t_s,q_m3_s,p_out_pa\n")
        for ti in t:
            f.write(f"{float(ti)!r},{float(flow(ti))!r},{P_OUT!r}\n")
    out = run_local2d(
        tmp_path,
        f'[flow]\nmode = "waveform"\nwaveform_csv = "wave.csv"\ncycles = 1\n'
        f"steps_per_cycle = {STEPS}\n",
    )
    with open(out / "series.csv") as f:
        ref = list(csv.DictReader(f))
    assert len(ref) == STEPS

    md = read_model_description(FMU2)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    import tempfile
    import zipfile

    unzip = tempfile.mkdtemp(dir=tmp_path)
    zipfile.ZipFile(FMU2).extractall(unzip)
    fmu = FMU2Slave(
        guid=md.guid,
        unzipDirectory=unzip,
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="master",
    )
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setReal([vr["Q_in"], vr["P_out"]], [flow(0.0), P_OUT])
    fmu.exitInitializationMode()
    for k, row in enumerate(ref, start=1):
        q = float(row["q_m3_s"])
        fmu.setReal([vr["Q_in"]], [q])
        fmu.doStep(currentCommunicationPoint=(k - 1) * DT, communicationStepSize=DT)
        p_in, dp, p_distal, wss = fmu.getReal([vr[n] for n in OUTPUTS[:4]])
        for got, name in [(p_in, "p_in_pa"), (dp, "dp_pa"), (p_distal, "p_probe_pa"),
                          (wss, "wss_max_pa")]:
            assert got == pytest.approx(float(row[name]), rel=1e-12, abs=1e-9), (k, name)
    fmu.terminate()
    fmu.freeInstance()


def test_constant_flow_gives_steady_dp(tmp_path):
    out = run_local2d(tmp_path, "[flow]\nflow_ml_s = 1.0\noutlet_pressure_pa = 10000.0\n")
    steady = json.loads((out / "summary.json").read_text())["dp_pa"]
    r = simulate_fmu(
        FMU2,
        stop_time=10 * DT,
        output_interval=DT,
        start_values={"Q_in": 1e-6, "P_out": 10000.0},
        output=OUTPUTS,
    )
    assert np.allclose(r["dP"], steady, rtol=1e-6)
