//! Whole-network runs: ADAN56 to periodic convergence and the right-carotid waveform of the default
//! network (the seed's Fig. 4 check against documented physiological ranges).

use crate::assert_adan56_reaches_periodic_convergence;
use crate::scheme_options;
use hemocosim::network1d::{builtin, SchemeKind, Simulation, SolverOptions};
use hemocosim::network1d::{Probe, Quantity, RunConfig, Site};
use hemocosim::units::MMHG_PA;

/// ADAN56 (Boileau 2015 case 6, openBF parameters) at 7 points per segment reaches periodic
/// convergence (cycle change < 0.1 mmHg) within 15 cycles with no junction failure and junction
/// mass conserved to round-off. Slow (≈ 10 s):
/// `cargo test --release --test network1d -- --ignored networks::adan56`.
#[test]
#[ignore]
fn adan56_reaches_periodic_convergence() {
    let opts = SolverOptions {
        points: Some(7),
        ..Default::default()
    };
    assert_adan56_reaches_periodic_convergence("adan56", &opts);
}

/// ADAN56 with openBF's own resolution (M per vessel, ≈ 1 point/mm): one cycle without junction
/// failure. Slow (≈ 6 s release):
/// `cargo test --release --test network1d -- --ignored adan56_openbf`.
#[test]
#[ignore]
fn adan56_openbf_resolution_runs() {
    let net = builtin::by_name("adan56").unwrap();
    let mut sim = Simulation::new(net, &SolverOptions::default()).unwrap();
    let cfg = RunConfig {
        max_cycles: 1,
        tolerance: None,
        samples_per_cycle: 100,
        probes: vec![],
    };
    let r = sim.run(&cfg, |_, _| {}).unwrap();
    assert!(r.max_junction_mass_error < 1e-11);
}

/// Right carotid pressure of `arterial61` (MUSCL, 21 points per segment, periodic): a systolic
/// peak of 110–150 mmHg 0.1–0.35 s into the cycle, diastolic minimum 65–90 mmHg, and a dicrotic
/// notch — a local minimum 0.3–0.5 s into the cycle followed within 0.1 s by a rise of > 1 mmHg.
/// Measured: systolic 137.9 mmHg at 0.145 s, diastolic 74.0 mmHg, notch 78.6 mmHg at 0.425 s with
/// an 8.4 mmHg rebound. (21 points, not 11: at 11 the stenosed proximal LAD, running at its own
/// Courant number 0.45–0.9 under local time stepping, keeps a ±5 mmHg oscillation and the run
/// never becomes periodic; it is stable at CFL 0.45 or from 21 points on.) (A reflected wave also gives a
/// secondary systolic peak near 0.25 s, which these ranges do not judge.)
/// Ranges: normal adult carotid pressure (Low et al., the seed's Fig. 4 shape).
/// Slow (≈ 15 s): `cargo test --release --test network1d -- --ignored carotid`.
#[test]
#[ignore]
fn right_carotid_waveform_is_physiological() {
    let net = builtin::by_name("arterial61").unwrap();
    let probe = Probe {
        vessel: net.vessel_id("r_carotid").unwrap(),
        site: Site::Mid,
        quantity: Quantity::P,
    };
    let mut sim = Simulation::new(net, &scheme_options(SchemeKind::Muscl, 21)).unwrap();
    let cfg = RunConfig {
        max_cycles: 6,
        tolerance: Some(0.05 * MMHG_PA),
        samples_per_cycle: 200,
        probes: vec![probe],
    };
    let r = sim.run(&cfg, |_, _| {}).unwrap();
    assert!(r.converged);
    let p: Vec<f64> = r.samples[0].iter().map(|p| p / MMHG_PA).collect();
    let t0 = r.times[0] - (r.times[1] - r.times[0]);
    let tau: Vec<f64> = r.times.iter().map(|t| t - t0).collect();
    let (kmax, &pmax) = p
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))
        .unwrap();
    let pmin = p.iter().cloned().fold(f64::MAX, f64::min);
    eprintln!(
        "right carotid: systolic {pmax:.1} mmHg at {:.3} s, diastolic {pmin:.1} mmHg",
        tau[kmax]
    );
    assert!((110.0..150.0).contains(&pmax) && (0.1..0.35).contains(&tau[kmax]));
    assert!((65.0..90.0).contains(&pmin));
    let window = 0.1 / (tau[1] - tau[0]);
    let notch = (kmax + 1..p.len() - 1)
        .filter(|&k| (0.3..0.5).contains(&tau[k]) && p[k] < p[k - 1] && p[k] <= p[k + 1])
        .map(|k| {
            (
                k,
                p[k + 1..(k + 1 + window as usize).min(p.len())]
                    .iter()
                    .cloned()
                    .fold(f64::MIN, f64::max)
                    - p[k],
            )
        })
        .max_by(|a, b| a.1.total_cmp(&b.1));
    let (notch, rebound) = notch.expect("a local minimum 0.3–0.5 s into the cycle");
    eprintln!(
        "dicrotic notch {:.1} mmHg at {:.3} s, rebound {rebound:.1} mmHg",
        p[notch], tau[notch]
    );
    assert!(rebound > 1.0);
}
