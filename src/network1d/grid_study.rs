//! The grid study of `hemocosim net1d --grid-study`: the peak velocity at the middle of the
//! network's stenosed vessel over one cycle run per resolution, each against the finest.
//!
//! Stages: find the stenosed vessel → per resolution, a [`Simulation`] at that many points per
//! vessel (the other options as given) run with one probe, `u` at the vessel's middle → the
//! largest sample of the last cycle.

use super::network::{Network, VesselId};
use super::options::{OptionsError, SolverOptions};
use super::probe::{Probe, Quantity, Site};
use super::simulation::{RunConfig, Simulation};
use super::state::StepError;

/// The peak velocity of one resolution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridRun {
    /// Points per vessel.
    pub points: usize,
    /// Largest velocity at the middle of the stenosed vessel over the last cycle [m/s].
    pub peak_u: f64,
}

/// The result of [`run`].
#[derive(Debug, Clone, PartialEq)]
pub struct GridStudy {
    /// The stenosed vessel (the first one with a stenosis).
    pub vessel: VesselId,
    /// One run per resolution, in the order asked.
    pub runs: Vec<GridRun>,
}

impl GridStudy {
    /// The peak velocity at the most points (the last such run); NaN if there is no run.
    pub fn finest(&self) -> f64 {
        self.runs
            .iter()
            .max_by_key(|r| r.points)
            .map(|r| r.peak_u)
            .unwrap_or(f64::NAN)
    }

    /// The difference of `run` from the finest [%].
    pub fn percent_from_finest(&self, run: &GridRun) -> f64 {
        let finest = self.finest();
        100.0 * (run.peak_u - finest) / finest
    }
}

/// Why a grid study failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GridStudyError {
    /// The network has no stenosed vessel.
    #[error("network `{0}` has no stenosed vessel for the grid study")]
    NoStenosis(String),
    /// The options are invalid at this resolution.
    #[error("solver options at {points} points: {source}")]
    Options {
        /// Points per vessel.
        points: usize,
        /// The reason.
        source: OptionsError,
    },
    /// A run failed.
    #[error("grid study at {points} points: {source}")]
    Step {
        /// Points per vessel.
        points: usize,
        /// Where and why.
        source: StepError,
    },
}

/// Runs `net` at each of `points` per vessel with `opts` otherwise (its `points` and `dx` are
/// replaced) and `cfg` (its probes are replaced by the one probe of the study).
pub fn run(
    net: &Network,
    opts: &SolverOptions,
    cfg: &RunConfig,
    points: &[usize],
) -> Result<GridStudy, GridStudyError> {
    let Some(k) = net.vessels.iter().position(|v| v.stenosis.is_some()) else {
        return Err(GridStudyError::NoStenosis(net.name.clone()));
    };
    let vessel = VesselId(k as u32);
    let probe = Probe {
        vessel,
        site: Site::Mid,
        quantity: Quantity::U,
    };
    let cfg = RunConfig {
        probes: vec![probe],
        ..cfg.clone()
    };
    let mut runs = Vec::with_capacity(points.len());
    for &n in points {
        let opts = SolverOptions {
            points: Some(n),
            dx: None,
            ..*opts
        };
        let mut sim = Simulation::new(net.clone(), &opts)
            .map_err(|source| GridStudyError::Options { points: n, source })?;
        let r = sim
            .run(&cfg, |_, _| {})
            .map_err(|source| GridStudyError::Step { points: n, source })?;
        let peak_u = r.samples[0].iter().cloned().fold(f64::MIN, f64::max);
        runs.push(GridRun { points: n, peak_u });
    }
    Ok(GridStudy { vessel, runs })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::network1d::builtin;

    /// The finest is the run at the most points, whatever the order asked; a network without
    /// a stenosis is refused by name.
    #[test]
    fn finest_is_the_most_points_and_an_unstenosed_network_is_refused() {
        let s = GridStudy {
            vessel: VesselId(0),
            runs: vec![
                GridRun {
                    points: 41,
                    peak_u: 2.0,
                },
                GridRun {
                    points: 11,
                    peak_u: 1.0,
                },
            ],
        };
        assert_eq!(s.finest(), 2.0);
        assert_eq!(s.percent_from_finest(&s.runs[1]), -50.0);
        assert_eq!(s.percent_from_finest(&s.runs[0]), 0.0);

        let net = builtin::by_name("boileau-aortic-bifurcation").unwrap();
        let cfg = RunConfig {
            max_cycles: 1,
            tolerance: None,
            samples_per_cycle: 10,
            probes: vec![],
        };
        let err = run(&net, &SolverOptions::default(), &cfg, &[11]).unwrap_err();
        assert_eq!(
            err.to_string(),
            format!(
                "network `{}` has no stenosed vessel for the grid study",
                net.name
            )
        );
    }
}
