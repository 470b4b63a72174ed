//! Local time stepping (each vessel at its own power-of-two sub-step, the default) against one
//! global step for the whole network (the independent second method: the same scheme with no
//! time interpolation at junctions, every vessel at the smallest vessel's step).
//!
//! The two differ by more than the junction coupling: with one global step every vessel but the
//! stiffest runs at a tiny Courant number ν, with local steps every vessel at 0.45–0.9, and the
//! schemes' discretisation errors depend on ν at fixed Δx (LCG, a Taylor–Galerkin scheme, like
//! Lax–Wendroff's ∝ Δx²(1 − ν²); MUSCL also at first order in Δt where waves cross vessel ends).
//! Measured on the single straight `boileau-cca` vessel at 21 points, ν 0.9 against 0.01: LCG
//! 0.77 %, MUSCL 1.5 % relative L2 of mid flow. So the tolerances below are set by the
//! discretisation error, and the difference shrinks with the grid
//! (`arterial61_muscl_difference_shrinks_with_the_grid`).

use hemocosim::network1d::{builtin, SchemeKind, Simulation, SolverOptions, VesselId};
use hemocosim::network1d::{Probe, Quantity, Site, StepStats, TimeStepping};

/// Mid-vessel pressure and flow of every vessel (p, q alternating) sampled every 1/100 of the
/// period up to `t_end`, the largest junction mass imbalance and the number of steps.
fn run(
    name: &str,
    scheme: SchemeKind,
    points: Option<usize>,
    stepping: TimeStepping,
    t_end: f64,
) -> (Vec<Vec<f64>>, f64, u64) {
    let net = builtin::by_name(name).unwrap();
    let mut sim = Simulation::new(
        net,
        &SolverOptions {
            scheme,
            points,
            ..Default::default()
        },
    )
    .unwrap();
    sim.solver.set_time_stepping(stepping);
    let nv = sim.network.vessels.len();
    let probes: Vec<Probe> = (0..nv)
        .flat_map(|v| {
            [Quantity::P, Quantity::Q].map(|quantity| Probe {
                vessel: VesselId(v as u32),
                site: Site::Mid,
                quantity,
            })
        })
        .collect();
    let h = sim.period() / 100.0;
    let mut samples = vec![Vec::new(); probes.len()];
    let mut acc = StepStats::default();
    let mut steps = 0;
    let mut k = 1;
    while (k as f64) * h <= t_end + 1e-12 {
        steps += sim.advance_to(k as f64 * h, &mut acc).unwrap();
        for (s, p) in samples.iter_mut().zip(&probes) {
            s.push(sim.solver.probe(&sim.network, &sim.state, p));
        }
        k += 1;
    }
    (samples, acc.max_junction_mass_error, steps)
}

/// Largest relative L2 difference over the vessels: pressure relative to the pulse (the global
/// run's deviation from its mean), flow relative to the global run's flow.
fn max_rel_l2(local: &[Vec<f64>], global: &[Vec<f64>]) -> (f64, f64) {
    let l2 = |x: &[f64]| x.iter().map(|v| v * v).sum::<f64>().sqrt();
    let (mut ep, mut eq) = (0.0f64, 0.0f64);
    for (k, (l, g)) in local.iter().zip(global).enumerate() {
        let d: Vec<f64> = l.iter().zip(g).map(|(a, b)| a - b).collect();
        if k % 2 == 0 {
            let mean = g.iter().sum::<f64>() / g.len() as f64;
            let dev: Vec<f64> = g.iter().map(|v| v - mean).collect();
            ep = ep.max(l2(&d) / l2(&dev));
        } else {
            eq = eq.max(l2(&d) / l2(g));
        }
    }
    (ep, eq)
}

/// Runs both ways; returns the largest relative L2 differences (p, q) after checking junction
/// mass to round-off in the local run.
fn compare(name: &str, scheme: SchemeKind, points: Option<usize>, t_end: f64) -> (f64, f64) {
    let (loc, mass, steps_l) = run(name, scheme, points, TimeStepping::Local, t_end);
    let (glo, _, steps_g) = run(name, scheme, points, TimeStepping::Global, t_end);
    let (ep, eq) = max_rel_l2(&loc, &glo);
    eprintln!(
        "{name} {scheme:?} {points:?}: steps local {steps_l} global {steps_g}; max rel. L2 p {ep:.2e} q {eq:.2e}; junction mass {mass:.1e}"
    );
    assert!(mass < 1e-11, "junction mass {mass:e}");
    (ep, eq)
}

/// `arterial61` (61 segments, the left main sub-stepping 64× per step of the longest segments),
/// LCG at 41 points per segment, the first cycle from rest: every vessel's mid pressure and
/// flow agree with the global-step run within 0.5 % relative L2, junction mass to round-off.
/// Measured: p 0.26 %, q 0.21 % (steps: 1516 local, 91634 global).
#[test]
fn arterial61_local_equals_global_lcg() {
    let (ep, eq) = compare("arterial61", SchemeKind::Lcg, Some(41), 1.0);
    assert!(ep < 5e-3 && eq < 5e-3, "p {ep:e}, q {eq:e}");
}

/// MUSCL on `arterial61` over the first 0.4 s (the systolic wave through the whole network): the
/// local–global difference is the scheme's dependence on the Courant number, first order at the
/// vessel ends, so it halves with Δx. Measured max relative L2 of mid flow: 9.6 % at 21
/// points, 4.9 % at 41 (ratio 2.0). Asserted: < 12 % and < 6 %, ratio > 1.5. Slow (≈ 25 s, the global 41-point run):
/// `cargo test --test network1d -- --ignored local_time_stepping::`.
#[test]
#[ignore]
fn arterial61_muscl_difference_shrinks_with_the_grid() {
    let (_, e21) = compare("arterial61", SchemeKind::Muscl, Some(21), 0.4);
    let (_, e41) = compare("arterial61", SchemeKind::Muscl, Some(41), 0.4);
    assert!(e21 < 0.12 && e41 < 0.06, "{e21:e} {e41:e}");
    assert!(e21 / e41 > 1.5, "ratio {}", e21 / e41);
}

/// Boileau 2015 case 4 (aortic bifurcation, openBF resolution), LCG and MUSCL, two cycles: within
/// 0.5 % relative L2 of the global step (the fast MUSCL check). Measured: LCG p 2.9e-6, q 1.1e-5;
/// MUSCL p 4.0e-5, q 3.3e-5.
#[test]
fn boileau_bifurcation_local_equals_global() {
    for scheme in [SchemeKind::Lcg, SchemeKind::Muscl] {
        let (ep, eq) = compare("boileau-aortic-bifurcation", scheme, None, 2.0 * 1.1);
        assert!(ep < 5e-3 && eq < 5e-3, "{scheme:?}: p {ep:e}, q {eq:e}");
    }
}

/// The plan of one local step of `stable_dt` on `arterial61` at 100 points per segment: every
/// vessel's sub-step is at most its own stable step and, when it sub-steps, more than half of it
/// (the smallest power of two), and the left main, the stiffest segment, takes the most.
#[test]
fn substeps_follow_each_vessels_stable_step() {
    let net = builtin::by_name("arterial61").unwrap();
    let mut sim = Simulation::new(
        net,
        &SolverOptions {
            points: Some(100),
            ..Default::default()
        },
    )
    .unwrap();
    let (net, st) = (sim.network.clone(), sim.state.clone());
    let dt = sim.solver.stable_dt(&net, &st);
    let m = sim.solver.substeps(&net, &st, dt);
    let lm = net.vessel_id("left_main").unwrap().index();
    for (v, &mv) in m.iter().enumerate() {
        assert!(mv.is_power_of_two());
        let dtv = sim.solver.vessel_stable_dt(&net, &st, VesselId(v as u32));
        let sub = dt / mv as f64;
        assert!(sub <= dtv * (1.0 + 1e-12), "{v}: {sub} > {dtv}");
        if mv > 1 {
            assert!(sub > 0.5 * dtv, "{v}: {sub} ≤ half of {dtv}");
        }
        assert!(mv <= m[lm]);
    }
    assert!(m[lm] >= 32, "left main sub-steps {}", m[lm]);
    // global stepping: one step for everybody
    sim.solver.set_time_stepping(TimeStepping::Global);
    assert!(sim.solver.substeps(&net, &st, dt).iter().all(|&k| k == 1));
}

/// A failing step is reported with its vessel, point and time: the single-pulse tube
/// (`boileau-single-pulse`) with the pulse inside, then one global step of 40× the stable step
/// (Courant number 36, far beyond the explicit schemes' limit of 1) drives an interior area
/// non-positive or not finite; the error names an interior point of the tube and the step's end
/// time. With local stepping the same call sub-steps and succeeds.
#[test]
fn unstable_step_reports_negative_area() {
    use hemocosim::network1d::StepError;
    let net = builtin::by_name("boileau-single-pulse").unwrap();
    let mut sim = Simulation::new(net, &SolverOptions::default()).unwrap();
    let mut acc = StepStats::default();
    sim.advance_to(0.1, &mut acc).unwrap();
    let saved = sim.state.clone();
    sim.solver.set_time_stepping(TimeStepping::Global);
    let dt = 40.0 * sim.solver.stable_dt(&sim.network, &sim.state);
    let mut failure = None;
    for _ in 0..20 {
        if let Err(e) = sim.solver.step(&sim.network, &mut sim.state, dt) {
            failure = Some(e);
            break;
        }
    }
    let err = failure.expect("a step at Courant number 36 fails");
    eprintln!("{err}");
    let StepError::NegativeArea {
        vessel,
        point,
        t,
        value,
    } = err
    else {
        panic!("expected a negative area, got {err:?}");
    };
    assert_eq!(vessel, "tube");
    assert!((1..1000).contains(&point), "point {point}");
    assert!(t > 0.1 && t <= 0.1 + 20.0 * dt + 1e-12, "t {t}");
    assert!(value.is_nan() || value <= 0.0);
    // local stepping: the same step is sub-stepped and succeeds
    let mut sim2 = Simulation::new(
        builtin::by_name("boileau-single-pulse").unwrap(),
        &SolverOptions::default(),
    )
    .unwrap();
    sim2.state = saved;
    sim2.solver
        .step(&sim2.network, &mut sim2.state, dt)
        .unwrap();
}
