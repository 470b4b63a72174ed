//! Coupling behaviour of the co-simulation: implicit coupling converges with its residuals
//! logged, subcycling, and one-way coupling reproducing the uncoupled 1D network.

use crate::common::cosim::*;
use crate::common::tmp_dir;
use hemocosim::cosim::net1d::WARMUP_SLICES;
use hemocosim::cosim::{run_in_process, setup, Net1dOptions, SchemeName};
use hemocosim::msgs::{flags, CouplingIteration, InterfaceState, LesionResponse, RunId};
use hemocosim::network1d::Simulation;
use hemocosim::network1d::StepStats;
use hemocosim::record::RecordedRun;

/// Implicit coupling (IQN-ILS) with 20 ms windows and a 10 ms 2D step (two subcycles per window)
/// converges in every window: each window's last logged iteration is flagged converged with
/// both residuals (pressure, flow) at or below the tolerance, the earlier ones are not; every
/// exchange but the closing one logs one iteration; the 2D side restored its checkpoint once
/// per repeated iteration and took two steps per solve. The accepted solution agrees with
/// explicit coupling of the same windows (an independent second method, whose splitting error
/// is first order in the window) to 5 % in the mean pressure drop and 1e-3 in FFR.
#[test]
fn implicit_coupling_converges_and_logs_its_residuals() {
    let mut s = implicit_scenario();
    let tol = s.coupling.convergence.rel_tol;
    let dir = tmp_dir("implicit");
    let id = RunId::new(&run_id("impl")).unwrap();
    let (sum, rep) = run_in_process(&s, id, &Net1dOptions::new(&dir)).unwrap();
    eprintln!(
        "implicit: {} windows, {} exchanges, {:.2} iterations per window (max {}), {} restores",
        sum.windows, sum.exchanges, sum.iterations_mean, sum.iterations_max, rep.restores
    );
    assert_eq!(sum.windows, 50);
    assert!(sum.iterations_max > 1, "implicit coupling iterates");
    let run = RecordedRun::open(dir.join("run.mcap")).unwrap();
    let its: Vec<CouplingIteration> = messages(&run);
    assert_eq!(its.len() as u64, sum.exchanges - 1);
    assert_eq!(rep.restores, sum.exchanges - 1 - sum.windows);
    assert_eq!(rep.solver_steps, 2 * (sum.exchanges - 1));
    for step in 0..sum.windows {
        let w: Vec<&CouplingIteration> = its.iter().filter(|i| i.step == step).collect();
        let (last, rest) = w.split_last().expect("every window logs iterations");
        assert!(last.flags & flags::CONVERGED != 0, "step {step}");
        assert!(last.residual_p <= tol && last.residual_q <= tol, "{last:?}");
        for (k, i) in rest.iter().enumerate() {
            assert_eq!(i.iteration as usize, k);
            assert!(i.flags & flags::CONVERGED == 0);
            assert!(i.residual_p > tol || i.residual_q > tol, "{i:?}");
        }
    }
    let states: Vec<InterfaceState> = messages(&run);
    let responses: Vec<LesionResponse> = messages(&run);
    assert!(states
        .iter()
        .filter(|s| s.iteration > 0)
        .all(|s| s.flags & flags::RESTORED != 0));
    assert!(states
        .iter()
        .zip(&responses)
        .all(|(s, r)| s.step == r.step && s.iteration == r.iteration));

    s.coupling.scheme = SchemeName::Explicit;
    let dir = tmp_dir("explicit10");
    let id = RunId::new(&run_id("expl")).unwrap();
    let (exp, _) = run_in_process(&s, id, &Net1dOptions::new(&dir)).unwrap();
    eprintln!(
        "ffr implicit {:.6} explicit {:.6}; mean dp {:.3} / {:.3} Pa",
        sum.ffr, exp.ffr, sum.dp_mean_pa, exp.dp_mean_pa
    );
    assert!((sum.ffr - exp.ffr).abs() < 1e-3);
    assert!((sum.dp_mean_pa - exp.dp_mean_pa).abs() < 0.05 * exp.dp_mean_pa.abs());
}

/// One-way coupling: the 1D side keeps its Young–Tsai link, so every interface state it sends
/// equals, bit for bit, the uncoupled network (the same split network, simulated here without
/// any transport, warm-up slices and window ends landed on the same times); the 2D side still
/// answers every state and the states carry the ONE_WAY flag.
#[test]
fn one_way_reproduces_the_uncoupled_network() {
    let mut s = fast_scenario();
    s.coupling.one_way = true;
    s.coupling.window_s = 5e-3;
    s.lesion.dt_s = 5e-3;
    let dir = tmp_dir("oneway");
    let id = RunId::new(&run_id("oneway")).unwrap();
    let (sum, rep) = run_in_process(&s, id, &Net1dOptions::new(&dir)).unwrap();
    assert!(sum.one_way);
    let run = RecordedRun::open(dir.join("run.mcap")).unwrap();
    let states: Vec<InterfaceState> = messages(&run);
    assert_eq!(states.len() as u64, rep.exchanges);
    assert!(states
        .iter()
        .all(|s| s.flags & flags::ONE_WAY != 0 || s.flags & flags::FINAL != 0));

    let (net, site) = setup::coupled_network(&s).unwrap();
    let mut sim = Simulation::new(net, &setup::solver_options(&s)).unwrap();
    let period = sim.period();
    let mut acc = StepStats::default();
    for k in 1..=WARMUP_SLICES * s.run.warmup_cycles as usize {
        sim.advance_to(period * k as f64 / WARMUP_SLICES as f64, &mut acc)
            .unwrap();
    }
    let t0 = sim.state.t;
    let w = s.coupling.window_s;
    for (k, st) in states.iter().take(sum.windows as usize).enumerate() {
        // Window ends exactly as the coupler forms them: (t0 + k·Δt) + Δt.
        let t = t0 + k as f64 * w;
        sim.advance_to(t + w, &mut acc).unwrap();
        let u = sim
            .solver
            .interface_state(&sim.network, &sim.state, site.link);
        assert_eq!(st.q_in_m3_s.to_bits(), u.q_in_m3_s.to_bits(), "window {k}");
        assert_eq!(st.p_proximal_pa.to_bits(), u.p_proximal_pa.to_bits());
        assert_eq!(st.p_distal_pa.to_bits(), u.p_distal_pa.to_bits());
    }
}

/// Hyperaemia (coronary microvascular resistances divided by 4, the study's default) raises the
/// lesion flow, so the coupled run's pressure drop grows and FFR falls below the resting Pd/Pa —
/// the physiological reason FFR is measured in hyperaemia. The hyperaemic value is checked
/// against an independent second method, the one-way study of `clinical::study` (same network —
/// the study's `arterial61-coronary-wk`, pinned — lesion and factor): FFR 0.887–0.933 for the 70 % lesions across rheologies and geometries
/// (docs/study.md); the coarse coupled mesh here must land in the same band widened by
/// 0.03. The clinical sensors (`sensors`) read a lower FFR: their P_d lies past the 2D
/// outlet. Measured: rest 0.982 (ΔP 222 Pa), hyperaemia 0.914 (ΔP 1033 Pa). A network without
/// resistive outlets cannot be made hyperaemic: refused naming the field.
#[test]
fn hyperaemia_lowers_ffr_and_raises_the_pressure_drop() {
    let mut rest_s = fast_scenario();
    rest_s.network.name = hemocosim::study::STUDY_NETWORK.into();
    let mut hyp_s = rest_s.clone();
    hyp_s.network.hyperaemia_factor = Some(4.0);
    let run = |s: &hemocosim::cosim::Scenario, tag: &str| {
        let dir = tmp_dir(tag);
        let id = RunId::new(&run_id(tag)).unwrap();
        run_in_process(s, id, &Net1dOptions::new(&dir)).unwrap().0
    };
    let rest = run(&rest_s, "rest");
    let hyp = run(&hyp_s, "hyperaemia");
    eprintln!("{}\n{}", rest.table(), hyp.table());
    assert!(rest.physiological_state.starts_with("rest"));
    assert!(hyp.physiological_state.starts_with("hyperaemia"));
    assert!(hyp.dp_mean_pa > 2.0 * rest.dp_mean_pa, "{rest:?} {hyp:?}");
    assert!(hyp.ffr < rest.ffr - 0.03, "{rest:?} {hyp:?}");
    assert!((0.857..0.963).contains(&hyp.ffr), "{hyp:?}");
    // The clinical sensors: P_a at the left-main ostium, P_d 25 mm past the lesion (its 2.5 mm
    // post-lesion piece, then 22.5 mm into the tapering lad_distal). The ostium is 7.5 mm
    // upstream of the 2D inlet, across the left-main division: the same mean pressure within
    // 1 mmHg. The static pressure there rises by what the dynamic head loses where the flow
    // slows (the junctions conserve total pressure; the left main carries LAD and LCx flow):
    // measured 0.003 mmHg at rest, 0.67 mmHg in hyperaemia. The
    // wire is downstream of the 2D outlet with forward mean flow: a lower mean pressure, so
    // the clinical FFR is below the lesion's own.
    for s in [&rest, &hyp] {
        let c = s.sensors.as_ref().expect("the clinical sensors");
        assert_eq!(c.p_a_site, "left_main at 0.0 mm (ostium)");
        assert_eq!(c.p_d_site, "lad_distal at 22.5 mm (25 mm past the lesion)");
        let f = &c.indices;
        assert!((f.p_a_mean_mmhg - s.p_a_mean_mmhg).abs() < 1.0, "{s:?}");
        assert!(
            s.p_a_mean_mmhg > s.p_d_mean_mmhg && s.p_d_mean_mmhg > f.p_d_mean_mmhg,
            "{s:?}"
        );
        assert!(f.ffr < s.ffr && f.dp_mean_pa > s.dp_mean_pa, "{s:?}");
    }

    let mut bad = fast_scenario();
    bad.network.name = "arterial61".into();
    bad.network.hyperaemia_factor = Some(4.0);
    let e = setup::coupled_network(&bad).unwrap_err();
    assert!(e.to_string().contains("network.hyperaemia_factor"), "{e}");
}

/// The periodicity stop: a run ends after its second or a later coupled cycle once that cycle
/// repeats the one before within `run.periodic_tol_mmhg`. Checked against runs without the
/// stop (tolerance 0) of the same inputs: a tolerance equal to cycle 2's measured change ends
/// the run after cycle 2 with that run's numbers bit for bit; one just below it runs on, and
/// the change falls from cycle to cycle (the coupled run converges to a periodic state).
#[test]
fn the_periodicity_stop_ends_a_run_that_repeats() {
    let run = |cycles: u32, tol: f64, tag: &str| {
        let mut s = fast_scenario();
        s.coupling.window_s = 20e-3;
        s.lesion.dt_s = 10e-3;
        s.run.cycles = cycles;
        s.run.periodic_tol_mmhg = tol;
        let dir = tmp_dir(tag);
        let id = RunId::new(&run_id(tag)).unwrap();
        run_in_process(&s, id, &Net1dOptions::new(&dir)).unwrap().0
    };
    let per_cycle = |s: &hemocosim::cosim::Summary| s.windows / u64::from(s.cycles);
    let two = run(2, 0.0, "periodic-2");
    let c2 = two.cycle_change_mmhg.expect("two cycles have a change");
    assert_eq!(two.cycles, 2);
    assert!(c2 > 0.0, "{two:?}");

    let stopped = run(6, c2, "periodic-stop");
    eprintln!("{}", stopped.table());
    assert_eq!((stopped.cycles, stopped.windows), (2, two.windows));
    assert_eq!(stopped.cycle_change_mmhg, Some(c2));
    assert_eq!(stopped.ffr.to_bits(), two.ffr.to_bits());
    assert_eq!(stopped.dp_mean_pa.to_bits(), two.dp_mean_pa.to_bits());

    let on = run(6, 0.999 * c2, "periodic-on");
    assert!(on.cycles > 2, "{on:?}");
    assert_eq!(on.windows, u64::from(on.cycles) * per_cycle(&two));
    let c_last = on.cycle_change_mmhg.unwrap();
    assert!(
        c_last < c2,
        "cycle {}: {c_last} mmHg, cycle 2: {c2}",
        on.cycles
    );
    eprintln!(
        "cycle 2 changed by {c2:.2e} mmHg, cycle {} by {c_last:.2e}",
        on.cycles
    );
}

/// The 2D side checks every accepted step against its domain: with the co-simulation's 6 D
/// downstream, the recirculation past the 70 % (area) lesion reattaches inside at every step
/// (the longest reattachment is reported and lies before the outlet); with 1 D downstream it
/// reaches the outlet, and the report counts the steps where it did.
#[test]
fn recirculation_is_checked_against_the_2d_domain() {
    for (downstream_d, inside) in [(6.0, true), (1.0, false)] {
        let mut s = implicit_scenario();
        s.lesion.downstream_d = downstream_d;
        let dir = tmp_dir(&format!("recirculation-{downstream_d}"));
        let id = RunId::new(&run_id("recirc")).unwrap();
        let (sum, rep) = run_in_process(&s, id, &Net1dOptions::new(&dir)).unwrap();
        // every coupled window is one accepted 2D step, the last one (closed by the FINAL
        // exchange) included: the warning's "N of M steps" counts them all
        assert_eq!(rep.steps, sum.windows);
        assert!(rep.recirculation_at_outlet_steps <= rep.steps);
        eprintln!(
            "{downstream_d} D: longest reattachment {:?} D, outlet {} D, {} steps at the outlet",
            rep.reattachment_max_d, rep.outlet_d, rep.recirculation_at_outlet_steps
        );
        if inside {
            assert_eq!(rep.recirculation_at_outlet_steps, 0);
            let r = rep
                .reattachment_max_d
                .expect("a recirculation past a 70 % lesion");
            assert!(r < rep.outlet_d, "{r} vs {}", rep.outlet_d);
        } else {
            assert!(rep.recirculation_at_outlet_steps > 0);
        }
    }
}

/// The 2D side's adaptive predictor (`[lesion] predictor`, default on) changes where each
/// step's Newton iteration starts, not where it ends: against the same run started from the
/// linear extrapolation alone (second method), three coupled cycles give FFR and iFR within
/// 1e-5 and the mean ΔP within 5e-4 relative (the step's Newton tolerance is 1e-4 on the
/// velocity update; measured 2.3e-6 in FFR and 0.027 Pa of 225 Pa in ΔP, below the run's own
/// change from cycle 2 to 3, 3–5e-3 mmHg = 0.4–0.6 Pa), in fewer Newton iterations (measured
/// 605 against 837: from the second cycle the state one cycle before is a guess at hand).
#[test]
fn the_2d_predictor_keeps_the_answer_in_fewer_iterations() {
    let (on, on2d) = three_cycles("predictor-on", |_| {});
    let (off, off2d) = three_cycles("predictor-off", |s| s.lesion.predictor = false);
    eprintln!(
        "Newton iterations {} with the predictor, {} without; FFR {} / {}; ΔP {} / {} Pa; \
         cycle changes {:?} / {:?} mmHg",
        on2d.newton_iterations,
        off2d.newton_iterations,
        on.ffr,
        off.ffr,
        on.dp_mean_pa,
        off.dp_mean_pa,
        on.cycle_change_mmhg,
        off.cycle_change_mmhg
    );
    assert_eq!(on2d.solver_steps, off2d.solver_steps);
    assert!((on.ffr - off.ffr).abs() < 1e-5, "{on:?} {off:?}");
    assert!((on.ifr.unwrap() - off.ifr.unwrap()).abs() < 1e-5);
    assert!((on.dp_mean_pa / off.dp_mean_pa - 1.0).abs() < 5e-4);
    assert!(on2d.newton_iterations < off2d.newton_iterations);
}

/// `[lesion] step_tol` loosens the 2D time steps' Newton tolerance: 1e-3 against the default
/// 1e-4 (second method: the same run), three coupled cycles give FFR and iFR within 1e-5 and
/// the mean ΔP within 1e-3 relative, in fewer Newton iterations. Measured: FFR 4.4e-7 apart,
/// ΔP 2.3e-5 relative, 389 against 605 Newton iterations.
#[test]
fn a_looser_2d_step_tolerance_keeps_the_indices() {
    let (loose, loose2d) = three_cycles("step-tol-loose", |s| s.lesion.step_tol = 1e-3);
    let (tight, tight2d) = three_cycles("step-tol-default", |_| {});
    eprintln!(
        "Newton iterations {} at 1e-3, {} at 1e-4; FFR {} / {}; ΔP {} / {} Pa",
        loose2d.newton_iterations,
        tight2d.newton_iterations,
        loose.ffr,
        tight.ffr,
        loose.dp_mean_pa,
        tight.dp_mean_pa
    );
    assert!((loose.ffr - tight.ffr).abs() < 1e-5, "{loose:?} {tight:?}");
    assert!((loose.ifr.unwrap() - tight.ifr.unwrap()).abs() < 1e-5);
    assert!((loose.dp_mean_pa / tight.dp_mean_pa - 1.0).abs() < 1e-3);
    assert!(loose2d.newton_iterations < tight2d.newton_iterations);
}

/// The fast scenario with 20 ms windows of two 10 ms 2D steps, three coupled cycles without the
/// periodicity stop, changed by `edit`, run in this process.
fn three_cycles(
    tag: &str,
    edit: impl Fn(&mut hemocosim::cosim::Scenario),
) -> (hemocosim::cosim::Summary, hemocosim::cosim::Local2dReport) {
    let mut s = fast_scenario();
    s.coupling.window_s = 20e-3;
    s.lesion.dt_s = 10e-3;
    s.run.cycles = 3;
    s.run.periodic_tol_mmhg = 0.0;
    edit(&mut s);
    let dir = tmp_dir(tag);
    let id = RunId::new(&run_id(tag)).unwrap();
    run_in_process(&s, id, &Net1dOptions::new(&dir)).unwrap()
}
