//! The implicit box scheme (`SchemeKind::Box`, `network1d::implicit`): agreement with the
//! explicit LCG scheme (a second, independent method) on the Boileau 2015 cases 2–4 and on
//! `arterial61` at the seed's 100 points per segment, ADAN56 to periodic convergence with junction
//! mass conserved to round-off, and its settings' errors. Its order of accuracy is checked in
//! `schemes.rs`, its exact rest of a tapered vessel in `taper.rs`, its outlet, coronary and
//! lumped-link steady states with LCG's in `outlets.rs`, `coronary.rs` and `lumped.rs`.

use crate::assert_adan56_reaches_periodic_convergence;
use crate::scheme_options;
use hemocosim::network1d::{builtin, Network, SchemeKind, Simulation, SolverOptions, VesselId};
use hemocosim::network1d::{OptionsError, Probe, Quantity, RunConfig, Site};
use hemocosim::units::MMHG_PA;

fn mid_probes(net: &Network) -> Vec<Probe> {
    (0..net.vessels.len())
        .flat_map(|k| {
            [Quantity::P, Quantity::Q].map(|quantity| Probe {
                vessel: VesselId(k as u32),
                site: Site::Mid,
                quantity,
            })
        })
        .collect()
}

/// Mid-vessel p and q of every vessel over the last cycle (periodic to 0.01 mmHg, or `cycles`).
fn last_cycle(net: Network, opts: SolverOptions, cycles: usize, tol: Option<f64>) -> Vec<Vec<f64>> {
    let probes = mid_probes(&net);
    let mut sim = Simulation::new(net, &opts).unwrap();
    let cfg = RunConfig {
        max_cycles: cycles,
        tolerance: tol,
        samples_per_cycle: 200,
        probes,
    };
    let r = sim.run(&cfg, |_, _| {}).unwrap();
    assert!(
        r.max_junction_mass_error < 1e-11,
        "{}",
        r.max_junction_mass_error
    );
    r.samples
}

fn rel_l2(a: &[f64], b: &[f64]) -> f64 {
    let num: f64 = a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum();
    let den: f64 = b.iter().map(|y| y * y).sum();
    (num / den).sqrt()
}

/// Largest relative L2 difference of mid pressure and of mid flow, box against LCG.
fn box_vs_lcg(name: &str, points: usize, cycles: usize, tol: Option<f64>) -> (f64, f64) {
    let net = builtin::by_name(name).unwrap();
    let l = last_cycle(
        net.clone(),
        scheme_options(SchemeKind::Lcg, points),
        cycles,
        tol,
    );
    let b = last_cycle(net, scheme_options(SchemeKind::Box, points), cycles, tol);
    let (mut dp, mut dq) = (0.0f64, 0.0f64);
    for (k, (x, y)) in b.iter().zip(&l).enumerate() {
        let d = rel_l2(x, y);
        if k % 2 == 0 {
            dp = dp.max(d);
        } else {
            dq = dq.max(d);
        }
    }
    eprintln!(
        "{name}: box vs LCG at {points} points: p {:.4} %, q {:.4} %",
        100.0 * dp,
        100.0 * dq
    );
    (dp, dq)
}

/// Boileau cases 2–4 at 100 points per segment, both periodic (cycle change < 0.01 mmHg): box
/// (Δt 2 ms) and LCG differ by < 1 % relative L2 in mid-vessel pressure and flow over the last
/// cycle, the criterion LCG and MUSCL meet (measured: ≤ 0.04 % in p, ≤ 0.25 % in q).
#[test]
fn box_agrees_with_lcg_on_boileau_cases() {
    for name in ["boileau-cca", "boileau-uta", "boileau-aortic-bifurcation"] {
        let (dp, dq) = box_vs_lcg(name, 100, 25, Some(1e-2 * MMHG_PA));
        assert!(dp < 0.01 && dq < 0.01, "{name}: p {dp}, q {dq}");
    }
}

/// `arterial61` at the seed's 100 points per segment, three cycles from rest: the box scheme at
/// its default Δt = 2 ms (500 steps per cycle) against LCG at its CFL-limited local steps (4.45
/// µs in the left main): < 1 % relative L2 in every vessel's mid pressure and flow over the third
/// cycle (measured 0.46 % / 0.81 %, the largest in the stenosed proximal LAD and the carotids;
/// LCG and MUSCL differ there by 0.88 % / 2.7 %).
#[test]
fn box_agrees_with_lcg_on_arterial61_at_100_points() {
    let (dp, dq) = box_vs_lcg("arterial61", 100, 3, None);
    assert!(dp < 0.01 && dq < 0.01, "p {dp}, q {dq}");
}

/// ADAN56 (Boileau 2015 case 6, openBF parameters and resolution, 8859 points) with the box
/// scheme reaches periodic convergence (cycle change < 0.1 mmHg) within 15 cycles, the junction
/// Newton never fails (every junction is part of the one linear solve) and mass is conserved at
/// every junction to round-off.
#[test]
fn box_runs_adan56_to_periodic_convergence() {
    let opts = SolverOptions {
        scheme: SchemeKind::Box,
        ..Default::default()
    };
    assert_adan56_reaches_periodic_convergence("adan56 box", &opts);
}

/// Bad box settings are refused with the field and the range.
#[test]
fn bad_box_settings_name_the_field() {
    let bad = |dt, theta| {
        SolverOptions {
            scheme: SchemeKind::Box,
            dt,
            theta,
            ..Default::default()
        }
        .validate()
        .unwrap_err()
    };
    assert_eq!(bad(Some(0.0), None), OptionsError::Dt(0.0));
    assert!(bad(Some(-1e-3), None)
        .to_string()
        .contains("field `dt` must be > 0"));
    assert!(matches!(bad(Some(f64::NAN), None), OptionsError::Dt(_)));
    assert_eq!(bad(None, Some(0.4)), OptionsError::Theta(0.4));
    assert!(bad(None, Some(1.5))
        .to_string()
        .contains("field `theta` must be in [0.5, 1]"));
}
