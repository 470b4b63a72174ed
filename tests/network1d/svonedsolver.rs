//! svOneDSolver's own test cases (`tests/data/network1d/*.in`, copied unchanged; provenance in
//! that folder's SOURCE.txt) read by the importer and run by the box scheme: the closed forms
//! where the file gives one or the cards imply one, and the image-based left coronary tree to a
//! periodic state.

use std::path::Path;

use hemocosim::network1d::boundary::Outlet;
use hemocosim::network1d::svonedsolver::{self, SvModel};
use hemocosim::network1d::{
    io, Network, Probe, RunConfig, SchemeKind, Simulation, SolverOptions, StepStats,
};
use hemocosim::units::{DYN_PER_CM2_PA, ML_M3, MMHG_PA};

fn data(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/network1d")
        .join(name)
}

fn model(name: &str) -> SvModel {
    svonedsolver::parse(&std::fs::read_to_string(data(name)).unwrap()).unwrap()
}

/// The box scheme at θ = 0.6: the steady cases wait for the start-up transient of a rigid tube
/// to decay, which θ = ½ leaves undamped (see `lumped.rs`).
fn steady_options() -> SolverOptions {
    SolverOptions {
        scheme: SchemeKind::Box,
        theta: Some(0.6),
        ..Default::default()
    }
}

fn probe(sim: &Simulation, name: &str) -> f64 {
    let p = Probe::parse(name, &sim.network).unwrap();
    sim.solver.probe(&sim.network, &sim.state, &p)
}

/// `tube_stenosis_r.in`: three rigid segments, the middle one a Young–Tsai `STENOSIS` loss,
/// 100 cm³/s into a resistance of 100 dyn·s/cm⁵. The file's closed form: P_in = 10 150.682 and
/// P_out = 10 000 dyn/cm²; both within 0.1 %, and the pressure drop between them (150.68
/// dyn/cm²: the two segments' Poiseuille drops and the stenosis' 130.576) within 0.1 % as well.
#[test]
fn tube_stenosis_matches_its_closed_form() {
    let net = io::load(&data("tube_stenosis_r.in")).unwrap();
    assert_eq!((net.vessels.len(), net.links.len()), (2, 1));
    let mut sim = Simulation::new(net, &steady_options()).unwrap();
    sim.advance_to(2.0, &mut StepStats::default()).unwrap();
    let p_in = probe(&sim, "seg0.inlet.p") / DYN_PER_CM2_PA;
    let p_out = probe(&sim, "seg2.outlet.p") / DYN_PER_CM2_PA;
    let q = probe(&sim, "seg2.outlet.q") / ML_M3;
    eprintln!("tube_stenosis_r: P_in {p_in:.3}, P_out {p_out:.3} dyn/cm², Q {q:.6} mL/s");
    assert!((q - 100.0).abs() < 1e-3, "{q}");
    assert!((p_in / 10_150.682 - 1.0).abs() < 1e-3, "{p_in}");
    assert!((p_out / 10_000.0 - 1.0).abs() < 1e-3, "{p_out}");
    let dp = p_in - p_out;
    assert!((dp / 150.682 - 1.0).abs() < 1e-3, "ΔP {dp}");
}

/// `tube_rcr.in`: one rigid tube of 1 cm², 10 cm, 100 cm³/s into an RCR (R_p = R_d = 50
/// dyn·s/cm⁵). The file states no answer; the steady state is closed-form: P_out = Q (R_p +
/// R_d) = 10 000 dyn/cm² and P_in = P_out + 8πμLQ/A² = 11 005.31 dyn/cm². Both within 0.1 %
/// after the Windkessel's time constant (R_d C = 0.05 s) has passed 40 times.
#[test]
fn tube_rcr_reaches_its_steady_state() {
    let net = io::load(&data("tube_rcr.in")).unwrap();
    let mut sim = Simulation::new(net, &steady_options()).unwrap();
    sim.advance_to(2.0, &mut StepStats::default()).unwrap();
    let p_in = probe(&sim, "seg0.inlet.p") / DYN_PER_CM2_PA;
    let p_out = probe(&sim, "seg0.outlet.p") / DYN_PER_CM2_PA;
    let poiseuille = 8.0 * std::f64::consts::PI * 0.04 * 10.0 * 100.0 / 1.0;
    eprintln!("tube_rcr: P_in {p_in:.3}, P_out {p_out:.3} dyn/cm² (Poiseuille {poiseuille:.3})");
    assert!((p_out / 10_000.0 - 1.0).abs() < 1e-3, "{p_out}");
    assert!(
        (p_in / (10_000.0 + poiseuille) - 1.0).abs() < 1e-3,
        "{p_in}"
    );
    assert!(
        ((p_in - p_out) / poiseuille - 1.0).abs() < 1e-3,
        "{}",
        p_in - p_out
    );
}

/// `bifurcation_RCR.in` (compliant, pulsatile) at its periodic state: each outlet's mean
/// pressure equals its mean flow times R_p + R_d (the capacitor's mean current vanishes over a
/// period), the two symmetric daughters share the flow equally, and the inflow's mean (the
/// table's, 7.5571 cm³/s) arrives at the outlets. The file's "analytical" figures do not belong
/// to its cards (SOURCE.txt); what is asserted follows from the cards alone.
#[test]
fn bifurcation_rcr_obeys_its_outlets_at_the_periodic_state() {
    let m = model("bifurcation_RCR.in");
    let Some(Outlet::Windkessel3 { r1, r2, .. }) = m.spec.vessels[1].outlet.clone() else {
        panic!("seg1 has no RCR outlet")
    };
    let hemocosim::network1d::boundary::Inlet::Flow { waveform: w } = &m.spec.inlet else {
        panic!("a flow inlet")
    };
    let period = *w.t.last().unwrap();
    let table_mean =
        w.t.windows(2)
            .zip(w.v.windows(2))
            .map(|(t, v)| (t[1] - t[0]) * (v[0] + v[1]) / 2.0)
            .sum::<f64>()
            / period;
    let net = Network::new(m.spec).unwrap();
    let mut sim = Simulation::new(
        net,
        &SolverOptions {
            scheme: SchemeKind::Box,
            dt: Some(m.options.time_step),
            ..Default::default()
        },
    )
    .unwrap();
    let names = [
        "seg0.inlet.q",
        "seg1.outlet.q",
        "seg2.outlet.q",
        "seg1.outlet.p",
        "seg2.outlet.p",
    ];
    let probes = names
        .iter()
        .map(|n| Probe::parse(n, &sim.network).unwrap())
        .collect();
    let report = sim
        .run(
            &RunConfig {
                max_cycles: 30,
                tolerance: Some(0.01 * MMHG_PA),
                samples_per_cycle: 255,
                probes,
            },
            |_, _| {},
        )
        .unwrap();
    assert!(report.converged, "{:?}", report.cycle_change);
    let mean = |k: usize| report.samples[k].iter().sum::<f64>() / report.samples[k].len() as f64;
    let (q0, q1, q2, p1, p2) = (mean(0), mean(1), mean(2), mean(3), mean(4));
    eprintln!(
        "bifurcation_RCR: {} cycles; mean Q in {:.4}, out {:.4} + {:.4} mL/s; mean P out {:.1}, {:.1} dyn/cm² against Q (R_p + R_d) = {:.1}",
        report.cycles_run,
        q0 / ML_M3,
        q1 / ML_M3,
        q2 / ML_M3,
        p1 / DYN_PER_CM2_PA,
        p2 / DYN_PER_CM2_PA,
        q1 * (r1 + r2) / DYN_PER_CM2_PA
    );
    assert!(
        (q0 / table_mean - 1.0).abs() < 1e-3,
        "{} against {}",
        q0,
        table_mean
    );
    assert!(((q1 + q2) / q0 - 1.0).abs() < 5e-3);
    assert!((q1 / q2 - 1.0).abs() < 1e-6);
    for (p, q) in [(p1, q1), (p2, q2)] {
        assert!(
            (p / (q * (r1 + r2)) - 1.0).abs() < 5e-3,
            "{p} against {}",
            q * (r1 + r2)
        );
    }
}

/// The image-based left coronary tree (86 segments, 6 Kim coronary outlets with their P_im
/// tables, an aortic pressure wave): it runs to a periodic state — the mean inflow of the tenth
/// cycle within 0.1 % of the ninth's (the beds' slowest time constant, R_v1 C_c ≈ 0.35 s, has
/// decayed by then; the mid-vessel pressures, which follow the prescribed aortic pressure, settle
/// sooner and are no measure of it) — the six outlets' mean flows add up to the inflow, the inflow is a coronary one (0.5–5 mL/s
/// for a left coronary tree at rest) and every outlet's mean pressure lies between its bed's
/// venous pressure and the mean aortic pressure. The figures are printed for the docs.
#[test]
fn left_coronary_tree_runs_to_a_periodic_state() {
    let m = model("Left_coronary_inlet_pressure_wave_outlet_coronary.in");
    assert_eq!(m.spec.vessels.len(), 86);
    let outlets: Vec<String> = m
        .spec
        .vessels
        .iter()
        .filter(|v| matches!(v.outlet, Some(Outlet::Coronary(_))))
        .map(|v| v.name.clone())
        .collect();
    assert_eq!(outlets.len(), 6);
    let root = m.spec.vessels[0].name.clone();
    let net = Network::new(m.spec).unwrap();
    let mut sim = Simulation::new(
        net,
        &SolverOptions {
            scheme: SchemeKind::Box,
            ..Default::default()
        },
    )
    .unwrap();
    let mut names = vec![format!("{root}.inlet.q"), format!("{root}.inlet.p")];
    for o in &outlets {
        names.push(format!("{o}.outlet.q"));
        names.push(format!("{o}.outlet.p"));
    }
    let probes: Vec<Probe> = names
        .iter()
        .map(|n| Probe::parse(n, &sim.network).unwrap())
        .collect();
    let config = |cycles| RunConfig {
        max_cycles: cycles,
        tolerance: None,
        samples_per_cycle: 200,
        probes: probes.clone(),
    };
    let ninth = sim.run(&config(9), |_, _| {}).unwrap();
    let report = sim.run(&config(1), |_, _| {}).unwrap();
    let mean_of = |r: &hemocosim::network1d::RunReport, k: usize| {
        r.samples[k].iter().sum::<f64>() / r.samples[k].len() as f64
    };
    let mean = |k: usize| mean_of(&report, k);
    let (q_in, p_in) = (mean(0), mean(1));
    let drift = q_in / mean_of(&ninth, 0) - 1.0;
    assert!(
        drift.abs() < 1e-3,
        "inflow changed by {drift:e} from cycle 9 to 10"
    );
    eprintln!(
        "left coronary: 10 cycles, {} steps; inflow {:.3} mL/s (change from cycle 9: {drift:.1e}), mean aortic {:.1} mmHg",
        ninth.steps + report.steps,
        q_in / ML_M3,
        p_in / MMHG_PA
    );
    let mut q_sum = 0.0;
    for (k, o) in outlets.iter().enumerate() {
        let (q, p) = (mean(2 + 2 * k), mean(3 + 2 * k));
        q_sum += q;
        eprintln!(
            "  {o}: {:.3} mL/s ({:.1} %), mean pressure {:.1} mmHg",
            q / ML_M3,
            100.0 * q / q_in,
            p / MMHG_PA
        );
        // P_v = 31 992 dyn/cm² = 24.0 mmHg in every bed of the file
        assert!(p > 3199.2 && p < p_in, "{o}: {p}");
        assert!(q > 0.0, "{o}: {q}");
    }
    assert!((q_sum / q_in - 1.0).abs() < 5e-3, "{q_sum} against {q_in}");
    assert!(q_in / ML_M3 > 0.5 && q_in / ML_M3 < 5.0, "{}", q_in / ML_M3);
}

/// Bad files through `io::load`: the error names the file kind and the line.
#[test]
fn a_bad_file_names_its_line() {
    let dir = crate::common::tmp_dir("bad_file");
    let text = std::fs::read_to_string(data("tube_rcr.in"))
        .unwrap()
        .replace(
            "SEGMENT seg0 0 10.0 50 0 1 1.0 1.0",
            "SEGMENT seg0 0 10.0 50 0 1 -1.0 1.0",
        );
    let path = dir.join("bad.in");
    std::fs::write(&path, text).unwrap();
    let e = io::load(&path).unwrap_err().to_string();
    assert_eq!(
        e,
        "svOneDSolver file: line 6: SEGMENT seg0: inlet area must be > 0, is -1"
    );
}
