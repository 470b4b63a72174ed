//! The simple path for callers ([`Simulation`]): a network, its solver and its state together,
//! run cardiac cycle after cycle to periodic convergence while probes are sampled.
//!
//! Stages of [`Simulation::run`], per cycle: advance to each of the cycle's sample times with the
//! solver's preferred steps (landing on each exactly); sample every vessel's mid pressure and the
//! probes there; compare the mid pressures with the previous cycle's, and stop once the largest
//! change is below the tolerance (or after the last cycle).

use super::boundary::Inlet;
use super::network::{Network, VesselId};
use super::options::{OptionsError, SolverOptions};
use super::probe::{Probe, Quantity, Site};
use super::solver::Solver;
use super::state::{State, StepError, StepStats};

/// How to run cycles.
#[derive(Debug, Clone, PartialEq)]
pub struct RunConfig {
    /// At most this many cardiac cycles.
    pub max_cycles: usize,
    /// Stop once the largest change of mid-vessel pressure between consecutive cycles, over all
    /// vessels and sample times, is below this [Pa]; `None`: run all `max_cycles`.
    pub tolerance: Option<f64>,
    /// Samples per cycle for probes and the convergence check (≥ 2).
    pub samples_per_cycle: usize,
    /// Probes recorded over the last cycle.
    pub probes: Vec<Probe>,
}

/// Result of [`Simulation::run`].
#[derive(Debug, Clone, PartialEq)]
pub struct RunReport {
    /// Cycles run.
    pub cycles_run: usize,
    /// Whether the tolerance was met.
    pub converged: bool,
    /// Largest mid-vessel pressure change versus the previous cycle [Pa], per cycle from the second.
    pub cycle_change: Vec<f64>,
    /// Sample times of the last cycle [s].
    pub times: Vec<f64>,
    /// Probe samples of the last cycle, one vector per probe (same order as the config).
    pub samples: Vec<Vec<f64>>,
    /// Time steps taken.
    pub steps: u64,
    /// Largest junction Newton iteration count seen.
    pub max_junction_iterations: u32,
    /// Largest relative junction mass imbalance seen.
    pub max_junction_mass_error: f64,
}

/// Network, solver and state together: the simple path.
#[derive(Debug)]
pub struct Simulation {
    /// The network.
    pub network: Network,
    /// The solver.
    pub solver: Solver,
    /// The current state.
    pub state: State,
}

impl Simulation {
    /// Discretises `network` and sets the initial state.
    pub fn new(network: Network, opts: &SolverOptions) -> Result<Self, OptionsError> {
        let solver = Solver::new(&network, opts)?;
        let state = solver.initial_state(&network);
        Ok(Simulation {
            network,
            solver,
            state,
        })
    }

    /// Cardiac period [s] (from the inlet).
    pub fn period(&self) -> f64 {
        match &self.network.inlet {
            Inlet::FlowFile { .. } => unreachable!("validated networks have resolved inlets"),
            i => i.period(),
        }
    }

    /// Advances to time `t_end` [s] with CFL-limited steps, landing on it exactly.
    pub fn advance_to(&mut self, t_end: f64, acc: &mut StepStats) -> Result<u64, StepError> {
        let mut steps = 0;
        while self.state.t < t_end - 1e-12 {
            let max_dt = t_end - self.state.t;
            let s = self
                .solver
                .step_stable(&self.network, &mut self.state, max_dt)?;
            acc.fold(&s);
            steps += 1;
        }
        Ok(steps)
    }

    /// Runs cycles; `on_cycle(cycle, change)` is called after each.
    pub fn run(
        &mut self,
        cfg: &RunConfig,
        mut on_cycle: impl FnMut(usize, Option<f64>),
    ) -> Result<RunReport, StepError> {
        let period = self.period();
        let s = cfg.samples_per_cycle.max(2);
        let nv = self.network.vessels.len();
        let mids: Vec<Probe> = (0..nv)
            .map(|k| Probe {
                vessel: VesselId(k as u32),
                site: Site::Mid,
                quantity: Quantity::P,
            })
            .collect();
        let mut prev = vec![f64::NAN; s * nv];
        let mut cur = vec![0.0; s * nv];
        let mut samples = vec![vec![0.0; s]; cfg.probes.len()];
        let mut times = vec![0.0; s];
        let mut report = RunReport {
            cycles_run: 0,
            converged: false,
            cycle_change: Vec::new(),
            times: Vec::new(),
            samples: Vec::new(),
            steps: 0,
            max_junction_iterations: 0,
            max_junction_mass_error: 0.0,
        };
        let mut acc = StepStats::default();
        for cycle in 0..cfg.max_cycles {
            let t0 = self.state.t;
            for k in 0..s {
                let tk = t0 + period * (k + 1) as f64 / s as f64;
                report.steps += self.advance_to(tk, &mut acc)?;
                times[k] = self.state.t;
                for (j, p) in mids.iter().enumerate() {
                    cur[k * nv + j] = self.solver.probe(&self.network, &self.state, p);
                }
                for (j, p) in cfg.probes.iter().enumerate() {
                    samples[j][k] = self.solver.probe(&self.network, &self.state, p);
                }
            }
            report.cycles_run = cycle + 1;
            let change = (cycle > 0).then(|| {
                cur.iter()
                    .zip(&prev)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max)
            });
            if let Some(c) = change {
                report.cycle_change.push(c);
            }
            on_cycle(cycle + 1, change);
            std::mem::swap(&mut prev, &mut cur);
            if let (Some(tol), Some(c)) = (cfg.tolerance, change) {
                if c < tol {
                    report.converged = true;
                    break;
                }
            }
        }
        report.times = times;
        report.samples = samples;
        report.max_junction_iterations = acc.max_junction_iterations;
        report.max_junction_mass_error = acc.max_junction_mass_error;
        Ok(report)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::network1d::builtin;
    use crate::network1d::options::SchemeKind;

    /// Determinism (an independent second run): the same network, options and run give the
    /// same samples bit for bit, for an explicit scheme and the box scheme; the cycle ends on
    /// the period.
    #[test]
    fn runs_are_deterministic() {
        for scheme in [SchemeKind::Lcg, SchemeKind::Box] {
            let run = || {
                let net = builtin::by_name("boileau-aortic-bifurcation").unwrap();
                let opts = SolverOptions {
                    scheme,
                    points: Some(11),
                    ..Default::default()
                };
                let mut sim = Simulation::new(net, &opts).unwrap();
                let probes = (0..sim.network.vessels.len())
                    .map(|k| Probe {
                        vessel: VesselId(k as u32),
                        site: Site::Outlet,
                        quantity: Quantity::Q,
                    })
                    .collect();
                let cfg = RunConfig {
                    max_cycles: 1,
                    tolerance: None,
                    samples_per_cycle: 20,
                    probes,
                };
                let report = sim.run(&cfg, |_, _| {}).unwrap();
                assert!(
                    (sim.state.t - sim.period()).abs() < 1e-12,
                    "{}",
                    sim.state.t
                );
                report
            };
            let (a, b) = (run(), run());
            let bits = |r: &RunReport| -> Vec<u64> {
                r.samples.iter().flatten().map(|x| x.to_bits()).collect()
            };
            assert_eq!(bits(&a), bits(&b), "{scheme:?}");
            assert_eq!(a.steps, b.steps);
        }
    }
}
