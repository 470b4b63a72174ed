//! The 1D arterial network (`hemocosim::network1d`, `hemocosim net1d`): analytic cases, the
//! explicit and implicit schemes and their order, boundary and lumped models, the built-in
//! networks against their references, local time stepping, input validation and the command.
//!
//! One test binary, a module per file: `cargo test --test network1d [FILTER]`, e.g. the filter
//! `box_scheme::` for one file's tests.

#[path = "../common/mod.rs"]
mod common;

mod box_scheme;
mod cli;
mod connectivity;
mod coronary;
mod coronary_tree;
mod inputs;
mod local_time_stepping;
mod lumped;
mod networks;
mod outlets;
mod schemes;
mod single_pulse;
mod svonedsolver;
mod taper;

use hemocosim::network1d::RunConfig;
use hemocosim::network1d::{builtin, SchemeKind, Simulation, SolverOptions};
use hemocosim::units::MMHG_PA;

/// The solver options of `scheme` at `points` points per vessel, the rest default.
fn scheme_options(scheme: SchemeKind, points: usize) -> SolverOptions {
    SolverOptions {
        scheme,
        points: Some(points),
        ..Default::default()
    }
}

/// ADAN56 (Boileau 2015 case 6, openBF parameters) with `opts` reaches periodic convergence
/// (cycle change < 0.1 mmHg) within 15 cycles with no junction failure and junction mass
/// conserved to round-off (relative imbalance < 1e-11); `label` names the run in what is printed.
fn assert_adan56_reaches_periodic_convergence(label: &str, opts: &SolverOptions) {
    let net = builtin::by_name("adan56").unwrap();
    let mut sim = Simulation::new(net, opts).unwrap();
    let cfg = RunConfig {
        max_cycles: 15,
        tolerance: Some(0.1 * MMHG_PA),
        samples_per_cycle: 100,
        probes: vec![],
    };
    let r = sim.run(&cfg, |_, _| {}).unwrap();
    eprintln!(
        "{label}: {} cycles, changes {:?} Pa, junction iterations ≤ {}, mass {:.1e}",
        r.cycles_run, r.cycle_change, r.max_junction_iterations, r.max_junction_mass_error
    );
    assert!(r.converged);
    assert!(r.max_junction_mass_error < 1e-11);
}
