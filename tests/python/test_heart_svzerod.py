"""Cross-check of the lumped heart against SimVascular's svZeroDSolver (`svzerod` on PyPI).

The same circuit is built on both sides from one parameter set: a constant left-atrial pressure
(svZeroDSolver `PRESSURE` boundary condition) -> mitral `ValveTanh` -> `ChamberElastanceInductor`
(the left ventricle with its outflow inertance) -> aortic `ValveTanh` -> `RCR` Windkessel. The
hemocosim side is run as a user runs it (`hemocosim heart SCENARIO.toml --out DIR`); the
svZeroDSolver side is configured in CGS units (dyn/cm^2, mL, s), the units SimVascular uses.
Both are run to periodic state with 1600 steps per beat; systolic and diastolic aortic pressure
and stroke volume must agree within 2 % (issue #8's acceptance), and so must the whole aortic and
LV pressure waveforms (largest deviation relative to the peak). Measured: all within 5e-5 for the
indices and 2e-4 for the waveforms, for both activation laws.

Notes on svZeroDSolver 3.2 (the pinned version): the chamber's activation is an
`activation_function` object next to `values` (older releases had `t_active`/`t_twitch` inside
`values`); `ValveTanh` reports an extra `valve_status` variable; its generalised-alpha Newton
fails with the steady initialisation and with valves stiffer than R_max/R_min = 1e4,
k = 0.01 /Pa, hence `steady_initial: false`, `absolute_tolerance: 1e-7` and hemocosim's valve
defaults.
"""
import json
import os
import subprocess

import numpy as np
import pytest
import svzerod  # pinned in tools/requirements-test.txt


BIN = os.environ.get("HEMOCOSIM_BIN", "target/debug/hemocosim")
MMHG = 133.322387415  # Pa
ML = 1e-6  # m^3
TOLERANCE = 0.02
STEPS = 1600

# The scenario, SI (as hemocosim reads it): the literature defaults of src/heart/params.rs
# written out, so that the test does not depend on them staying the same.
PERIOD = 0.8
HEART = {
    "period": PERIOD,
    "ventricle": {
        "e_max": 3.0 * MMHG / ML,
        "e_min": 8.0e6,
        "v_rest_diastolic": 10.0 * ML,
        "v_rest_systolic": 10.0 * ML,
        "inductance": 6.5e4,
    },
    "mitral_valve": {"r_min": 5.0e5, "r_max": 1.0e10, "steepness": 0.01},
    "aortic_valve": {"r_min": 1.0e6, "r_max": 1.0e10, "steepness": 0.01},
    "atrium": {"pressure": 8.8 * MMHG},
}
WINDKESSEL = {
    "r_proximal": 0.04 * MMHG / ML,
    "compliance": 1.6 * ML / MMHG,
    "r_distal": 1.1 * MMHG / ML,
    "p_distal": 0.0,
}
ACTIVATIONS = {
    # Mynard et al. 2012 double Hill (svZeroDSolver "two_hill")
    "double_hill": {"t_shift": 0.0, "tau_1": 0.269 * PERIOD, "tau_2": 0.452 * PERIOD,
                    "m1": 1.32, "m2": 27.4},
    # svZeroDSolver "half_cosine"
    "half_cosine": {"t_active": 0.05, "t_twitch": 0.45},
}
SVZEROD_ACTIVATION = {"double_hill": "two_hill", "half_cosine": "half_cosine"}

# SI -> CGS
P_CGS = 10.0  # Pa -> dyn/cm^2
V_CGS = 1e6  # m^3 -> mL
R_CGS = P_CGS / V_CGS  # Pa s/m^3 -> dyn s/cm^5 (also elastance, inductance)


def toml_table(name, d):
    lines = [f"[{name}]"]
    for k, v in d.items():
        lines.append(f'{k} = "{v}"' if isinstance(v, str) else f"{k} = {v!r}")
    return "\n".join(lines) + "\n"


def run_hemocosim(tmp_path, activation):
    act = {"type": activation, **ACTIVATIONS[activation]}
    heart = {k: v for k, v in HEART.items() if not isinstance(v, dict)}
    text = toml_table("heart", heart)
    for sub in ("mitral_valve", "aortic_valve", "atrium", "ventricle"):
        text += toml_table(f"heart.{sub}", HEART[sub])
    text += toml_table("heart.ventricle.activation", act)
    text += toml_table("windkessel", WINDKESSEL)
    text += toml_table("run", {"steps_per_beat": STEPS, "max_beats": 80, "tolerance": 1e-7})
    scenario = tmp_path / "scenario.toml"
    scenario.write_text(text)
    out = tmp_path / "out"
    subprocess.run([BIN, "-q", "heart", str(scenario), "--out", str(out)], check=True)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["converged"], summary
    waves = np.genfromtxt(out / "waveforms.csv", delimiter=",", names=True)
    return summary, waves


def svzerod_config(activation):
    v, mv, av, la = (HEART[k] for k in ("ventricle", "mitral_valve", "aortic_valve", "atrium"))
    act = {"type": SVZEROD_ACTIVATION[activation], **ACTIVATIONS[activation]}

    def valve(name, p, up, down):
        return {"type": "ValveTanh", "name": name, "params": {
            "Rmax": p["r_max"] * R_CGS, "Rmin": p["r_min"] * R_CGS,
            "Steepness": p["steepness"] / P_CGS,
            "upstream_block": up, "downstream_block": down}}

    return {
        "simulation_parameters": {
            "number_of_cardiac_cycles": 40,
            "number_of_time_pts_per_cardiac_cycle": STEPS + 1,
            "output_all_cycles": False,
            "output_variable_based": True,
            "maximum_nonlinear_iterations": 100,
            # residuals in CGS (pressures ~1e5 dyn/cm^2): 1e-7 is ~1e-12 relative; the default
            # 1e-8 makes its Newton fail at some valve switches
            "absolute_tolerance": 1e-7,
            # the steady initialisation fails to converge with closed valves
            "steady_initial": False,
        },
        "boundary_conditions": [
            {"bc_name": "LA", "bc_type": "PRESSURE",
             "bc_values": {"P": [la["pressure"] * P_CGS] * 2, "t": [0.0, PERIOD]}},
            {"bc_name": "AORTA", "bc_type": "RCR", "bc_values": {
                "Rp": WINDKESSEL["r_proximal"] * R_CGS,
                "C": WINDKESSEL["compliance"] * V_CGS / P_CGS,
                "Rd": WINDKESSEL["r_distal"] * R_CGS,
                "Pd": WINDKESSEL["p_distal"] * P_CGS}},
        ],
        "junctions": [],
        "vessels": [],
        "valves": [valve("mitral", mv, "LA", "lv"), valve("aortic", av, "lv", "AORTA")],
        "chambers": [{
            "type": "ChamberElastanceInductor", "name": "lv",
            "values": {"Emax": v["e_max"] * R_CGS, "Emin": v["e_min"] * R_CGS,
                       "Vrd": v["v_rest_diastolic"] * V_CGS, "Vrs": v["v_rest_systolic"] * V_CGS,
                       "Impedance": v["inductance"] * R_CGS},
            "activation_function": act,
        }],
        "initial_condition": {"Vc:lv": 120.0, "pressure_c:AORTA": 80.0 * MMHG * P_CGS},
    }


def run_svzerod(activation):
    r = svzerod.simulate(svzerod_config(activation))

    def y(name):
        return r[r["name"] == name]["y"].to_numpy()

    t = r[r["name"] == "Vc:lv"]["time"].to_numpy()
    p_ao = y("pressure:aortic:AORTA") / P_CGS / MMHG
    q_ao = y("flow:aortic:AORTA")  # mL/s
    return {
        "aortic_systolic_mmhg": p_ao.max(),
        "aortic_diastolic_mmhg": p_ao.min(),
        "stroke_volume_ml": np.trapezoid(q_ao, t),
        "lv_volume_max_ml": y("Vc:lv").max(),
        "lv_volume_min_ml": y("Vc:lv").min(),
        "duration": t[-1] - t[0],
        # the last cycle's waveforms [Pa], time from the start of that cycle
        "t": t - t[0],
        "p_ao_pa": y("pressure:aortic:AORTA") / P_CGS,
        "p_lv_pa": y("pressure:mitral:lv") / P_CGS,
    }


@pytest.mark.parametrize("activation", ["double_hill", "half_cosine"])
def test_heart_agrees_with_svzerodsolver(tmp_path, activation):
    ours, waves = run_hemocosim(tmp_path, activation)
    ref = run_svzerod(activation)
    assert ref["duration"] == pytest.approx(PERIOD, rel=1e-9)
    # a physiological operating point, so that the comparison is of a working heart
    assert 90 < ref["aortic_systolic_mmhg"] < 160 and 50 < ref["aortic_diastolic_mmhg"] < 100
    report = {}
    for key in ("aortic_systolic_mmhg", "aortic_diastolic_mmhg", "stroke_volume_ml",
                "lv_volume_max_ml", "lv_volume_min_ml"):
        report[key] = (ours[key], ref[key], ours[key] / ref[key] - 1.0)
    print(activation, json.dumps(report, indent=1))
    for key in ("aortic_systolic_mmhg", "aortic_diastolic_mmhg", "stroke_volume_ml"):
        assert abs(report[key][2]) < TOLERANCE, (key, report[key])
    # The whole beat, not only its extremes: both last cycles start at a multiple of the period,
    # so svZeroDSolver's samples are interpolated onto ours; the largest deviation of the aortic
    # and LV pressure waveforms must stay within 2 % of the peak (measured ~2e-4 of the pulse
    # pressure, i.e. < 1e-4 of the peak).
    for ours_key, ref_key in (("aortic_pressure_pa", "p_ao_pa"), ("lv_pressure_pa", "p_lv_pa")):
        ref_on_ours = np.interp(waves["time_s"], ref["t"], ref[ref_key])
        dev = np.abs(waves[ours_key] - ref_on_ours).max() / np.abs(waves[ours_key]).max()
        print(activation, ours_key, "max deviation / peak = %.2e" % dev)
        assert dev < TOLERANCE, (ours_key, dev)
