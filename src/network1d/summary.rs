//! `summary.json` of a 1D run (`hemocosim net1d`): what ran, how long, whether it converged.
//!
//! The file is written with its keys in alphabetical order (a JSON object), one key per line.

use super::simulation::{RunReport, Simulation};
use crate::units::MMHG_PA;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The summary of a run of [`Simulation::run`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    /// Network name.
    pub network: String,
    /// Vessels (segments).
    pub segments: usize,
    /// Nodes.
    pub nodes: usize,
    /// Scheme name (`lcg`, `muscl`, `box`).
    pub scheme: String,
    /// Grid points of all vessels.
    pub points_total: usize,
    /// Cardiac cycles run.
    pub cycles_run: usize,
    /// Cardiac period [s].
    pub period_s: f64,
    /// Simulated time at the end [s].
    pub sim_time_s: f64,
    /// Wall time of the run [s].
    pub wall_time_s: f64,
    /// Simulated time over wall time.
    pub real_time_factor: f64,
    /// Whether the cycle-to-cycle change fell below the tolerance.
    pub converged: bool,
    /// The periodicity tolerance [mmHg].
    pub tolerance_mmhg: f64,
    /// Largest probe change between consecutive cycles, per cycle from the second [mmHg].
    pub cycle_change_mmhg: Vec<f64>,
    /// Time steps taken.
    pub steps: u64,
    /// Most Newton iterations of one junction solve.
    pub max_junction_iterations: u32,
    /// Largest relative mass imbalance of a junction solve.
    pub max_junction_mass_error: f64,
}

impl RunSummary {
    /// The summary of `report`, the run of `sim` at periodicity tolerance `tolerance_mmhg`
    /// that took `wall_s` seconds.
    pub fn new(sim: &Simulation, report: &RunReport, tolerance_mmhg: f64, wall_s: f64) -> Self {
        Self {
            network: sim.network.name.clone(),
            segments: sim.network.vessels.len(),
            nodes: sim.network.nodes.len(),
            scheme: sim.solver.scheme().name().to_string(),
            points_total: sim.solver.total_points(),
            cycles_run: report.cycles_run,
            period_s: sim.period(),
            sim_time_s: sim.state.t,
            wall_time_s: wall_s,
            real_time_factor: sim.state.t / wall_s,
            converged: report.converged,
            tolerance_mmhg,
            cycle_change_mmhg: report.cycle_change.iter().map(|c| c / MMHG_PA).collect(),
            steps: report.steps,
            max_junction_iterations: report.max_junction_iterations,
            max_junction_mass_error: report.max_junction_mass_error,
        }
    }

    /// Writes the summary to `path` (pretty JSON, keys sorted, a final newline).
    pub fn write(&self, path: &Path) -> std::io::Result<()> {
        write_json(path, self)
    }
}

/// Writes `value` to `path` as pretty JSON with the keys of every object sorted and a final
/// newline: the form of every `summary.json` of the 1D runs.
pub fn write_json<T: Serialize>(path: &Path, value: &T) -> std::io::Result<()> {
    let v = serde_json::to_value(value).map_err(std::io::Error::other)?;
    let text = serde_json::to_string_pretty(&v).map_err(std::io::Error::other)?;
    std::fs::write(path, text + "\n")
}
