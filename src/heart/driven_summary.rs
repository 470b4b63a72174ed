//! `summary.json` of a heart-driven 1D run (`hemocosim net1d --inlet heart`): the network run's
//! figures, the coupling's, and the heart's own summary over the last beat.

use super::coupled::HeartDrivenReport;
use super::run::HeartSummary;
use crate::network1d::summary::write_json;
use crate::network1d::Simulation;
use crate::units::MMHG_PA;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The summary of [`run_heart_driven`](super::run_heart_driven).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HeartDrivenSummary {
    /// Network name.
    pub network: String,
    /// Vessels (segments).
    pub segments: usize,
    /// Nodes.
    pub nodes: usize,
    /// Scheme name.
    pub scheme: String,
    /// What drove the inlet: `heart`.
    pub inlet: String,
    /// Grid points of all vessels.
    pub points_total: usize,
    /// Beats run.
    pub cycles_run: usize,
    /// The heart's period [s].
    pub period_s: f64,
    /// Simulated time at the end [s].
    pub sim_time_s: f64,
    /// Wall time of the run [s].
    pub wall_time_s: f64,
    /// Simulated time over wall time.
    pub real_time_factor: f64,
    /// Whether the beat-to-beat change fell below the tolerance.
    pub converged: bool,
    /// The periodicity tolerance [mmHg].
    pub tolerance_mmhg: f64,
    /// Time steps taken.
    pub steps: u64,
    /// Most Newton iterations of one junction solve.
    pub max_junction_iterations: u32,
    /// Largest relative mass imbalance of a junction solve.
    pub max_junction_mass_error: f64,
    /// Volume through the 1D inlet over the last beat [mL].
    pub inlet_volume_ml: f64,
    /// Largest heart–network interface pressure gap of any beat [Pa].
    pub max_interface_gap_pa: f64,
    /// Most interface iterations of one step.
    pub max_coupling_iterations: Option<u32>,
    /// Aortic systolic pressure of each beat [mmHg].
    pub beat_systolic_mmhg: Vec<f64>,
    /// Aortic diastolic pressure of each beat [mmHg].
    pub beat_diastolic_mmhg: Vec<f64>,
    /// The heart's own summary; in the file its keys sit beside the run's, and where both
    /// have a key (`converged`) the run's is written.
    #[serde(skip)]
    pub heart: Option<HeartSummary>,
}

impl HeartDrivenSummary {
    /// The summary of `report`, the heart-driven run of `sim` with heart period `period_s`,
    /// at periodicity tolerance `tolerance_mmhg`, that took `wall_s` seconds.
    pub fn new(
        sim: &Simulation,
        report: &HeartDrivenReport,
        period_s: f64,
        tolerance_mmhg: f64,
        wall_s: f64,
    ) -> Self {
        let last = report.beats.last().expect("at least one beat");
        Self {
            network: sim.network.name.clone(),
            segments: sim.network.vessels.len(),
            nodes: sim.network.nodes.len(),
            scheme: sim.solver.scheme().name().to_string(),
            inlet: "heart".into(),
            points_total: sim.solver.total_points(),
            cycles_run: report.beats.len(),
            period_s,
            sim_time_s: sim.state.t,
            wall_time_s: wall_s,
            real_time_factor: sim.state.t / wall_s,
            converged: report.converged,
            tolerance_mmhg,
            steps: report.steps,
            max_junction_iterations: report.max_junction_iterations,
            max_junction_mass_error: report.max_junction_mass_error,
            inlet_volume_ml: last.inlet_volume * 1e6,
            max_interface_gap_pa: report
                .beats
                .iter()
                .map(|b| b.max_gap_pa)
                .fold(0.0, f64::max),
            max_coupling_iterations: report.beats.iter().map(|b| b.max_iterations).max(),
            beat_systolic_mmhg: report
                .beats
                .iter()
                .map(|b| b.indices.p_sys / MMHG_PA)
                .collect(),
            beat_diastolic_mmhg: report
                .beats
                .iter()
                .map(|b| b.indices.p_dia / MMHG_PA)
                .collect(),
            heart: Some(report.summary),
        }
    }

    /// The file's object: the run's keys, then the heart summary's keys the run has not.
    pub fn to_json(&self) -> serde_json::Value {
        let mut v = serde_json::to_value(self).expect("a summary serialises");
        if let (Some(obj), Some(h)) = (v.as_object_mut(), &self.heart) {
            if let Ok(serde_json::Value::Object(h)) = serde_json::to_value(h) {
                for (k, x) in h {
                    obj.entry(k).or_insert(x);
                }
            }
        }
        v
    }

    /// Writes the summary to `path` (pretty JSON, keys sorted, a final newline).
    pub fn write(&self, path: &Path) -> std::io::Result<()> {
        write_json(path, &self.to_json())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn heart() -> HeartSummary {
        HeartSummary {
            aortic_systolic_mmhg: 120.0,
            aortic_diastolic_mmhg: 80.0,
            aortic_mean_mmhg: 95.0,
            cardiac_output_l_min: 5.0,
            stroke_volume_ml: 70.0,
            mitral_volume_ml: 70.0,
            ejection_fraction: 0.6,
            lv_pressure_min_mmhg: 5.0,
            lv_pressure_max_mmhg: 122.0,
            lv_volume_min_ml: 50.0,
            lv_volume_max_ml: 120.0,
            heart_rate_bpm: 72.0,
            dt_s: 1e-4,
            beats: 9,
            converged: false,
            periodicity_change: 0.25,
            max_newton_iterations: 4,
        }
    }

    fn summary() -> HeartDrivenSummary {
        HeartDrivenSummary {
            network: "arterial61".into(),
            segments: 61,
            nodes: 62,
            scheme: "lcg".into(),
            inlet: "heart".into(),
            points_total: 610,
            cycles_run: 3,
            period_s: 0.8333,
            sim_time_s: 2.5,
            wall_time_s: 1.25,
            real_time_factor: 2.0,
            converged: true,
            tolerance_mmhg: 0.5,
            steps: 1000,
            max_junction_iterations: 3,
            max_junction_mass_error: 1e-12,
            inlet_volume_ml: 69.0,
            max_interface_gap_pa: 1e-6,
            max_coupling_iterations: Some(5),
            beat_systolic_mmhg: vec![125.0, 126.0, 126.5],
            beat_diastolic_mmhg: vec![78.0, 78.5, 78.6],
            heart: Some(heart()),
        }
    }

    /// The merge rule of the file: the run's keys, then every key of the heart's summary the
    /// run has not (its values unchanged); `converged` is the run's. Without a heart summary
    /// the file holds the run's keys alone.
    #[test]
    fn the_file_is_the_runs_keys_then_the_hearts() {
        let s = summary();
        let v = s.to_json();
        let obj = v.as_object().unwrap();
        let run = serde_json::to_value(&s).unwrap();
        let run = run.as_object().unwrap();
        let h = serde_json::to_value(heart()).unwrap();
        let h = h.as_object().unwrap();
        for (k, x) in run {
            assert_eq!(&obj[k], x, "{k}");
        }
        for (k, x) in h.iter().filter(|(k, _)| !run.contains_key(*k)) {
            assert_eq!(&obj[k], x, "{k}");
        }
        assert_eq!(obj["converged"], serde_json::Value::Bool(true));
        assert_eq!(obj["stroke_volume_ml"], serde_json::json!(70.0));
        assert_eq!(obj.len(), run.len() + h.len() - 1);

        let alone = HeartDrivenSummary {
            heart: None,
            ..summary()
        };
        assert_eq!(alone.to_json().as_object().unwrap().len(), run.len());

        let path = std::env::temp_dir().join(format!(
            "hemocosim-heart-summary-{}.json",
            std::process::id()
        ));
        s.write(&path).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        std::fs::remove_file(&path).unwrap();
        let back: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(back, v);
        assert!(text.ends_with("}\n"));
    }
}
