//! The lumped heart as a model: physiological output of the defaults, mass conservation,
//! time-step convergence, the elastance law in isovolumic beats, the coupling sensitivity and
//! input validation.

use hemocosim::heart::{
    run_to_periodic, Activation, HeartParams, HeartScenario, HeartSolver, HeartState, LinearLoad,
    RunParams, StepError,
};
use hemocosim::units::{mmhg_to_pa, ML_M3};

fn run(steps: u32) -> hemocosim::heart::HeartRun {
    let sc = HeartScenario {
        run: RunParams {
            steps_per_beat: steps,
            tolerance: 1e-7,
            max_beats: 100,
            ..RunParams::default()
        },
        ..HeartScenario::default()
    };
    run_to_periodic(&sc).expect("default scenario runs")
}

/// The defaults give a normal resting adult at 75 bpm. Ranges asserted (normal resting adult):
/// aortic pressure 110–130 / 70–85 mmHg (ESC/ESH 2018 guideline: optimal-to-normal < 130/85);
/// stroke volume 60–100 mL and cardiac output 4–8 L/min (Guyton & Hall, Textbook of Medical
/// Physiology, ch. 9 and 20); ejection fraction 0.52–0.72 and end-diastolic volume 100–160 mL
/// (Lang et al. 2015, J Am Soc Echocardiogr 28:1, ASE/EACVI normal ranges); the LV systolic
/// peak above the aortic one (forward gradient across the open valve), the LV minimum below the
/// left-atrial pressure (diastolic filling).
/// Measured (1600 steps per beat): 121.0/79.2 mmHg, SV 69.4 mL, CO 5.20 L/min, EF 0.60.
#[test]
fn defaults_are_physiological() {
    let r = run(1600);
    let s = r.summary;
    assert!(s.converged, "{s:?}");
    assert!((110.0..130.0).contains(&s.aortic_systolic_mmhg), "{s:?}");
    assert!((70.0..85.0).contains(&s.aortic_diastolic_mmhg), "{s:?}");
    assert!((60.0..100.0).contains(&s.stroke_volume_ml), "{s:?}");
    assert!((4.0..8.0).contains(&s.cardiac_output_l_min), "{s:?}");
    assert!((0.52..0.72).contains(&s.ejection_fraction), "{s:?}");
    assert!((100.0..160.0).contains(&s.lv_volume_max_ml), "{s:?}");
    assert!(s.lv_pressure_max_mmhg > s.aortic_systolic_mmhg, "{s:?}");
    assert!(s.lv_pressure_min_mmhg < 8.8, "{s:?}");
    assert_eq!(s.heart_rate_bpm, 75.0);
    // CO = SV × HR, by definition
    assert!((s.cardiac_output_l_min - s.stroke_volume_ml * 75.0 / 1000.0).abs() < 1e-12);
}

/// Mass conservation over a periodic beat: ∫Q_mv dt = ∫Q_av dt (the BDF2 volume balance sums to
/// zero over a period; measured relative difference ~1e-9), and the stroke volume equals
/// EDV − ESV up to the regurgitation through the closed valves (R_max = 1e10 Pa·s/m³ leaks
/// ~1 mL/s at 100 mmHg, ~1 mL per beat; measured EDV − ESV = 70.33 mL vs SV 69.37 mL, 1.4 %).
#[test]
fn mass_is_conserved_over_a_beat() {
    let r = run(1600);
    let b = r.last;
    let rel = (b.aortic_volume - b.mitral_volume).abs() / b.aortic_volume;
    assert!(rel < 1e-6, "{rel:e}");
    let swing = b.v_lv.1 - b.v_lv.0;
    let rel = (swing - b.aortic_volume).abs() / b.aortic_volume;
    assert!(
        rel < 0.02,
        "EDV-ESV {} vs SV {}: {rel}",
        swing,
        b.aortic_volume
    );
    // the volume of the waveforms is consistent with the integrated flows step by step
    let dt = r.summary.dt_s;
    let w = &r.waveforms;
    let mut max_err: f64 = 0.0;
    for k in 2..w.len() {
        // BDF2: 1.5 V_k − 2 V_{k−1} + 0.5 V_{k−2} = dt (Q_mv − Q_av)_k
        let lhs =
            1.5 * w[k].lv_volume_m3 - 2.0 * w[k - 1].lv_volume_m3 + 0.5 * w[k - 2].lv_volume_m3;
        let rhs = dt * (w[k].mitral_flow_m3_s - w[k].aortic_flow_m3_s);
        max_err = max_err.max((lhs - rhs).abs());
    }
    assert!(max_err < 1e-15, "{max_err:e} m³");
}

/// Time-step convergence: halving Δt (800 → 1600 → 3200 steps per beat) changes systolic and
/// diastolic pressure and stroke volume by < 0.5 % (measured 800→1600: 8.0e-5, 8.3e-5, 1.5e-5;
/// 1600→3200: 2.1e-5, 2.1e-5, 3.4e-6), and the changes shrink by a factor > 3 per halving
/// (measured 3.8–4.3: the second order of BDF2).
#[test]
fn halving_dt_changes_pressures_below_half_a_percent() {
    let (a, b, c) = (run(800), run(1600), run(3200));
    let key = |r: &hemocosim::heart::HeartRun| {
        [
            r.summary.aortic_systolic_mmhg,
            r.summary.aortic_diastolic_mmhg,
            r.summary.stroke_volume_ml,
        ]
    };
    let (ka, kb, kc) = (key(&a), key(&b), key(&c));
    for i in 0..3 {
        let d1 = (ka[i] - kb[i]).abs() / kb[i];
        let d2 = (kb[i] - kc[i]).abs() / kc[i];
        eprintln!("index {i}: 800→1600 {d1:.2e}, 1600→3200 {d2:.2e}");
        assert!(d1 < 0.005 && d2 < 0.005, "{i}: {d1} {d2}");
        assert!(d1 / d2 > 3.0, "{i}: not second order: {d1} then {d2}");
    }
}

/// Isovolumic beats (analytic): with the aortic valve held shut by a high aortic pressure, no
/// atrial filling (P_la = 0) and near-ideal closed valves (R_max = 1e14 Pa·s/m³), V stays constant and P_lv(t) = E(t)·(V − V_rest) follows the
/// elastance law itself; checked against E_min + (E_max − E_min)·A(t) at every step, with the
/// peak equal to E_max·(V − V_rest).
#[test]
fn isovolumic_beat_follows_the_elastance_law() {
    let mut p = HeartParams::default();
    p.atrium.pressure = 0.0;
    p.mitral_valve.r_max = 1e14;
    p.aortic_valve.r_max = 1e14;
    let solver = HeartSolver::new(p).unwrap();
    let v0 = 100.0 * ML_M3;
    let mut s = HeartState::at_rest(v0);
    let dt = 1e-4;
    let load = LinearLoad::pressure(mmhg_to_pa(400.0));
    let (k, vent) = (p.ventricle.activation.normalisation(p.period), p.ventricle);
    let mut peak: f64 = 0.0;
    for _ in 0..8000 {
        let out = solver.step(&mut s, dt, load).unwrap();
        let a = vent.activation.value(s.t, p.period, k);
        let e = vent.e_min + (vent.e_max - vent.e_min) * a;
        let expect = e * (s.volume - vent.v_rest_systolic);
        assert!((out.lv_pressure - expect).abs() < 1e-9 * expect.abs().max(1.0));
        peak = peak.max(out.lv_pressure);
    }
    // the volume drifts only by the closed-valve leaks (< 0.01 mL over a beat)
    assert!(
        (s.volume - v0).abs() < 0.01 * ML_M3,
        "{}",
        (s.volume - v0) / ML_M3
    );
    let expect_peak = vent.e_max * (v0 - vent.v_rest_systolic);
    assert!(
        (peak - expect_peak).abs() / expect_peak < 0.01,
        "{peak} vs {expect_peak}"
    );
}

/// `dq_dp0` (from the converged Jacobian) against a central finite difference of two
/// independent steps with p0 ± 1 Pa, during ejection (valve open) and in diastole.
#[test]
fn flow_sensitivity_matches_finite_difference() {
    let solver = HeartSolver::new(HeartParams::default()).unwrap();
    let mut s = HeartState::at_rest(120.0 * ML_M3);
    let dt = 5e-4;
    let z = 5e6;
    let mut checked = 0;
    for i in 0..1600 {
        let p0 = mmhg_to_pa(80.0);
        let load = LinearLoad { p0, z };
        if i % 50 == 25 {
            let (mut sp, mut sm) = (s, s);
            let qp = solver
                .step(&mut sp, dt, LinearLoad { p0: p0 + 1.0, z })
                .unwrap()
                .aortic_flow;
            let qm = solver
                .step(&mut sm, dt, LinearLoad { p0: p0 - 1.0, z })
                .unwrap()
                .aortic_flow;
            let mut s0 = s;
            let out = solver.step(&mut s0, dt, load).unwrap();
            let fd = (qp - qm) / 2.0;
            let tol = 1e-4 * fd.abs().max(1e-13);
            assert!(
                (out.dq_dp0 - fd).abs() <= tol,
                "t={}: {} vs {fd}",
                s.t,
                out.dq_dp0
            );
            checked += 1;
        }
        solver.step(&mut s, dt, load).unwrap();
    }
    assert!(checked > 20);
}

/// Against a prescribed aortic pressure, a failed step leaves the state unchanged and says why;
/// the same run twice gives identical bits.
#[test]
fn bad_steps_are_refused_and_runs_are_deterministic() {
    let solver = HeartSolver::new(HeartParams::default()).unwrap();
    let mut s = HeartState::default();
    let before = s;
    assert!(matches!(
        solver.step(&mut s, 0.0, LinearLoad::pressure(1e4)),
        Err(StepError::BadTimeStep { .. })
    ));
    assert!(matches!(
        solver.step(&mut s, 1e-3, LinearLoad { p0: 1e4, z: -1.0 }),
        Err(StepError::BadLoad { .. })
    ));
    assert!(matches!(
        solver.step(&mut s, 1e-3, LinearLoad::pressure(f64::NAN)),
        Err(StepError::BadLoad { .. })
    ));
    assert_eq!(s, before);
    let (a, b) = (run(400), run(400));
    assert_eq!(a.waveforms, b.waveforms);
}

/// Every invalid parameter is refused once, by `validate`, with the field named.
#[test]
fn invalid_parameters_name_the_field() {
    type Patch = Box<dyn Fn(&mut HeartScenario)>;
    let cases: Vec<(&str, Patch)> = vec![
        ("heart.period", Box::new(|s| s.heart.period = 0.0)),
        (
            "heart.ventricle.e_min",
            Box::new(|s| s.heart.ventricle.e_min = -1.0),
        ),
        (
            "heart.ventricle.e_max",
            Box::new(|s| s.heart.ventricle.e_max = 1.0),
        ),
        (
            "heart.ventricle.inductance",
            Box::new(|s| s.heart.ventricle.inductance = f64::NAN),
        ),
        (
            "heart.ventricle.activation.tau_2",
            Box::new(|s| {
                s.heart.ventricle.activation = Activation::DoubleHill {
                    t_shift: 0.0,
                    tau_1: 0.3,
                    tau_2: 0.2,
                    m1: 1.32,
                    m2: 27.4,
                }
            }),
        ),
        (
            "heart.ventricle.activation.t_twitch",
            Box::new(|s| {
                s.heart.ventricle.activation = Activation::HalfCosine {
                    t_active: 0.5,
                    t_twitch: 0.5,
                }
            }),
        ),
        (
            "heart.mitral_valve.r_max",
            Box::new(|s| s.heart.mitral_valve.r_max = 1.0),
        ),
        (
            "heart.aortic_valve.steepness",
            Box::new(|s| s.heart.aortic_valve.steepness = 0.0),
        ),
        (
            "heart.atrium.pressure",
            Box::new(|s| s.heart.atrium.pressure = -5.0),
        ),
        (
            "windkessel.compliance",
            Box::new(|s| s.windkessel.compliance = 0.0),
        ),
        (
            "windkessel.r_distal",
            Box::new(|s| s.windkessel.r_distal = -1.0),
        ),
        (
            "run.steps_per_beat",
            Box::new(|s| s.run.steps_per_beat = 10),
        ),
        ("run.max_beats", Box::new(|s| s.run.max_beats = 1)),
        ("run.tolerance", Box::new(|s| s.run.tolerance = 0.0)),
    ];
    for (field, patch) in cases {
        let mut sc = HeartScenario::default();
        patch(&mut sc);
        let err = sc.validate().expect_err(field);
        assert_eq!(err.field, field);
        assert!(err.to_string().contains(field), "{err}");
        assert!(run_to_periodic(&sc).is_err());
    }
    HeartScenario::default().validate().unwrap();
}

/// The scenario file format: every key optional, unknown keys refused, the activation tagged.
#[test]
fn scenario_toml_round_trip_and_unknown_keys() {
    let sc: HeartScenario = toml::from_str("").unwrap();
    assert_eq!(sc, HeartScenario::default());
    let sc: HeartScenario = toml::from_str(
        "[heart]\nperiod = 1.0\n[heart.ventricle.activation]\ntype = \"half_cosine\"\nt_active = 0.0\nt_twitch = 0.5\n",
    )
    .unwrap();
    assert_eq!(sc.heart.period, 1.0);
    assert!(matches!(
        sc.heart.ventricle.activation,
        Activation::HalfCosine { .. }
    ));
    let text = toml::to_string(&HeartScenario::default()).unwrap();
    assert_eq!(
        toml::from_str::<HeartScenario>(&text).unwrap(),
        HeartScenario::default()
    );
    let err = toml::from_str::<HeartScenario>("[heart.ventricle]\ne_maxx = 1.0\n").unwrap_err();
    assert!(err.to_string().contains("e_maxx"), "{err}");
}

/// Variable steps (the 1D network's Δt follows its CFL limit): the stepper driven directly, as the
/// 1D inlet will drive it, with Δt cycling through 0.3–0.7 ms against the Windkessel's exact
/// linear load, reaches the same periodic beat as the fixed-step run (an independent path through
/// the variable-step BDF2 coefficients): systolic/diastolic pressure within 0.05 %.
#[test]
fn variable_steps_reach_the_same_beat() {
    use hemocosim::heart::{Windkessel3, WindkesselState};
    let fixed = run(1600).summary;
    let p = HeartParams::default();
    let wk = Windkessel3::default();
    let solver = HeartSolver::new(p).unwrap();
    let mut heart = HeartState::at_rest(120.0 * ML_M3);
    let mut load = WindkesselState::new(mmhg_to_pa(80.0));
    let pattern = [3e-4, 5e-4, 7e-4, 4e-4, 6e-4];
    let (mut t, mut i) = (0.0, 0);
    let (mut p_max, mut p_min) = (f64::MIN, f64::MAX);
    let beats = 20.0;
    while t < beats * p.period {
        let dt = pattern[i % pattern.len()];
        i += 1;
        let out = solver.step(&mut heart, dt, load.load(&wk, dt)).unwrap();
        load.commit(&wk, dt, out.aortic_flow);
        t += dt;
        if t > (beats - 1.0) * p.period {
            p_max = p_max.max(out.aortic_pressure);
            p_min = p_min.min(out.aortic_pressure);
        }
    }
    let sys = hemocosim::units::pa_to_mmhg(p_max);
    let dia = hemocosim::units::pa_to_mmhg(p_min);
    assert!(
        (sys / fixed.aortic_systolic_mmhg - 1.0).abs() < 5e-4,
        "{sys} vs {fixed:?}"
    );
    assert!(
        (dia / fixed.aortic_diastolic_mmhg - 1.0).abs() < 5e-4,
        "{dia} vs {fixed:?}"
    );
}

/// Near-ideal valves (k = 1 /Pa: the switch happens within ±5 Pa; R_max = 1e14 Pa·s/m³) at a
/// coarse 400 steps per beat: every step still converges (the bracketed scalar solves cannot
/// stall at a switch), and with negligible leaks the stroke volume equals EDV − ESV to 0.1 %.
#[test]
fn near_ideal_valves_converge_and_conserve_volume() {
    let mut sc = HeartScenario::default();
    for v in [&mut sc.heart.aortic_valve, &mut sc.heart.mitral_valve] {
        v.r_max = 1e14;
        v.steepness = 1.0;
    }
    sc.run.steps_per_beat = 400;
    let r = run_to_periodic(&sc).expect("stiff valves run");
    assert!(r.summary.converged);
    let b = r.last;
    let swing = b.v_lv.1 - b.v_lv.0;
    let rel = (swing - b.aortic_volume).abs() / b.aortic_volume;
    assert!(
        rel < 1e-3,
        "EDV-ESV {swing} vs SV {}: {rel}",
        b.aortic_volume
    );
    let rel = (b.aortic_volume - b.mitral_volume).abs() / b.aortic_volume;
    assert!(rel < 1e-6, "{rel:e}");
}
