"""A lumped heart master in Python coupled to the Stenosis2D FMU (FMI 2 and FMI 3).

Circuit (SI inside, parameters in clinical units below): constant left-atrial pressure →
mitral valve (diode + resistance) → left ventricle with a time-varying elastance (raised-cosine
activation) → aortic valve → aortic Windkessel (C, R_sys to the venous pressure). A coronary
branch leaves the aorta: the FMU is the stenosed segment, followed by a microvascular
resistance R_micro to the venous pressure. The master integrates the lumped model with explicit
Euler at 0.1 ms inside each 10 ms communication step.

Coupling of the branch: the FMU takes Q_in and P_out = P_ven + R_micro·Q_in and returns P_in,
which must equal the aortic pressure.
- explicit: Q for the next step from the last step's pressure drop,
  Q = (P_ao − P_ven − dP) / R_micro;
- implicit: per step, save the FMU state, doStep with a Q guess, compare P_in with P_ao,
  restore and repeat with a secant update until |P_in − P_ao| < 1 Pa (uses get/set state).

Asserted physiological ranges over the last beat (3 beats run, 0.8 s each): aortic systolic
90–160 mmHg, diastolic 50–100 mmHg, mean coronary flow 0.3–5 mL/s, FFR_running of the 50 %
(area) lesion in (0.85, 1) and equal to mean P_distal / mean P_in; explicit and implicit agree
on the mean coronary flow to 2 %. On the uniform level-0 mesh (`mesh_level = 0`; the default is
the graded mesh), measured (FMI 2): 126/78 mmHg, 1.60 mL/s,
FFR_running 0.988; implicit: 3 doSteps per communication step on average, largest
|P_in − P_ao| 0.008 Pa, mean flow 1.4569 mL/s against 1.4568 mL/s explicit (first beat).
"""
import math

import numpy as np
import pytest

from test_fmu_util import Slave

MMHG = 133.322387415
ML = 1e-6
PERIOD = 0.8
H = 0.01  # communication step [s]
SUB = 100  # Euler substeps per communication step
P_LA = 8 * MMHG
P_VEN = 5 * MMHG
E_MAX, E_MIN, V0 = 2.5 * MMHG / ML, 0.06 * MMHG / ML, 10 * ML
R_MV, R_AV = 0.005 * MMHG / ML, 0.005 * MMHG / ML
R_SYS, C_AO = 1.0 * MMHG / ML, 1.5 * ML / MMHG
R_MICRO = 60 * MMHG / ML  # ~1.5 mL/s at rest


def elastance(t):
    tc = t % PERIOD
    t_sys = 0.3
    act = 0.5 * (1 - math.cos(2 * math.pi * tc / t_sys)) if tc < t_sys else 0.0
    return E_MIN + (E_MAX - E_MIN) * act


def lumped_step(t, v_lv, p_ao, q_cor):
    dt = H / SUB
    for i in range(SUB):
        p_lv = elastance(t + i * dt) * (v_lv - V0)
        q_mv = max(P_LA - p_lv, 0.0) / R_MV
        q_av = max(p_lv - p_ao, 0.0) / R_AV
        v_lv += dt * (q_mv - q_av)
        p_ao += dt * (q_av - q_cor - (p_ao - P_VEN) / R_SYS) / C_AO
    return v_lv, p_ao


def simulate(version, tmp_path, implicit, beats):
    s = Slave(version, tmp_path, name=f"heart{version}{implicit}")
    v_lv, p_ao = 120 * ML, 80 * MMHG
    q = (p_ao - P_VEN) / R_MICRO
    # the uniform level-0 mesh: this checks the coupling, not the resolution
    s.init(Q_in=q, P_out=P_VEN + R_MICRO * q, max_step=H, mesh_level=0)
    dp = s.get("dP")[0]
    rows = []
    iterations = 0
    n = int(round(beats * PERIOD / H))
    for k in range(n):
        t = k * H
        v_lv, p_ao = lumped_step(t, v_lv, p_ao, q)
        if implicit:
            saved = s.get_state()
            q0, r0 = q, None
            for it in range(20):
                s.set(Q_in=q, P_out=P_VEN + R_MICRO * q)
                s.step(t, H)
                iterations += 1
                r = s.get("P_in")[0] - p_ao
                if abs(r) < 1.0:
                    break
                q_new = q - r / R_MICRO if r0 is None else q - r * (q - q0) / (r - r0)
                q0, r0, q = q, r, q_new
                s.set_state(saved)
            else:
                pytest.fail(f"implicit coupling did not converge at t = {t}")
            s.free_state(saved)
        else:
            q = (p_ao - P_VEN - dp) / R_MICRO
            s.set(Q_in=q, P_out=P_VEN + R_MICRO * q)
            s.step(t, H)
        p_in, dp, p_distal, ffr = s.get("P_in", "dP", "P_distal", "FFR_running")
        rows.append((t + H, p_ao, q, p_in, p_distal, ffr))
    s.close()
    return np.array(rows), iterations


@pytest.mark.parametrize("version", [2, 3])
def test_heart_drives_the_lesion_explicitly(version, tmp_path):
    r, _ = simulate(version, tmp_path, implicit=False, beats=3)
    last = r[r[:, 0] > 2 * PERIOD + 1e-9]
    p_ao = last[:, 1] / MMHG
    assert 90 < p_ao.max() < 160 and 50 < p_ao.min() < 100, (p_ao.max(), p_ao.min())
    q_mean = last[:, 2].mean() / ML
    assert 0.3 < q_mean < 5, q_mean
    ffr = r[-1, 5]
    assert 0.85 < ffr < 1.0
    # FFR_running is the time mean since the start (equal steps): check against the samples
    assert ffr == pytest.approx(r[:, 4].mean() / r[:, 3].mean(), rel=1e-12)


def test_implicit_coupling_with_state_restore(tmp_path):
    ex, _ = simulate(2, tmp_path, implicit=False, beats=1)
    im, iterations = simulate(2, tmp_path, implicit=True, beats=1)
    # the implicit branch satisfies P_in = P_ao at every step
    assert np.max(np.abs(im[:, 3] - im[:, 1])) < 1.0
    assert iterations < 4 * len(im)
    assert im[:, 2].mean() == pytest.approx(ex[:, 2].mean(), rel=0.02)
