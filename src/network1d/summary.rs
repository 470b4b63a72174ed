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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::network1d::{builtin, RunConfig, SolverOptions};

    /// The summary of a two-cycle run of the aortic bifurcation holds the run's own figures
    /// (counts from the network and the solver, the cycle change converted to mmHg, the
    /// real-time factor as simulated over wall time), and its file has sorted keys, a final
    /// newline and reads back to the same summary.
    #[test]
    fn summary_of_a_run_is_its_figures_and_reads_back() {
        let net = builtin::by_name("boileau-aortic-bifurcation").unwrap();
        let opts = SolverOptions {
            points: Some(21),
            ..Default::default()
        };
        let mut sim = Simulation::new(net, &opts).unwrap();
        let cfg = RunConfig {
            max_cycles: 2,
            tolerance: None,
            samples_per_cycle: 10,
            probes: vec![],
        };
        let report = sim.run(&cfg, |_, _| {}).unwrap();
        let s = RunSummary::new(&sim, &report, 0.5, 2.0);
        assert_eq!(s.network, sim.network.name);
        assert_eq!((s.segments, s.nodes), (3, sim.network.nodes.len()));
        assert_eq!(s.scheme, "lcg");
        assert_eq!(s.points_total, 3 * 21);
        assert_eq!(s.cycles_run, 2);
        assert_eq!(s.sim_time_s, sim.state.t);
        assert!((s.sim_time_s - 2.0 * s.period_s).abs() < 1e-9);
        assert_eq!(s.real_time_factor, sim.state.t / 2.0);
        assert_eq!(s.cycle_change_mmhg.len(), 1);
        assert_eq!(s.cycle_change_mmhg[0], report.cycle_change[0] / MMHG_PA);
        assert_eq!(s.steps, report.steps);

        let path =
            std::env::temp_dir().join(format!("hemocosim-summary-{}.json", std::process::id()));
        s.write(&path).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        std::fs::remove_file(&path).unwrap();
        assert!(text.ends_with("}\n"));
        let keys: Vec<&str> = text
            .lines()
            .filter(|l| l.starts_with("  \""))
            .map(|l| l.trim().split('"').nth(1).unwrap())
            .collect();
        let mut sorted = keys.clone();
        sorted.sort_unstable();
        assert_eq!(keys, sorted);
        assert_eq!(keys.len(), 16);
        let back: RunSummary = serde_json::from_str(&text).unwrap();
        assert_eq!(back, s);
    }
}
