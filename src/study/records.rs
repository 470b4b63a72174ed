//! What each job saves: its inputs (hashed, so that a rerun knows what changed) and its results; the study's events and report.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use super::output::{SeverityKind, StudyCase, Table1Row};
use crate::clinical::WaveFreeWindow;
use crate::stenosis2d::Waveform;

use super::*;

/// What a saved 1D job depends on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Network1dInputs {
    /// [`SAVE_VERSION`].
    pub version: u32,
    /// Severity fraction.
    pub severity: f64,
    /// Its kind.
    pub severity_kind: SeverityKind,
    /// Rest or hyperaemia.
    pub state: CardiacState,
    /// Divisor of the coronary resistances (1 at rest).
    pub resistance_divisor: f64,
    /// The 1D settings.
    pub settings: Network1dSettings,
}

impl Network1dInputs {
    /// File-name id, e.g. `area40-rest`.
    pub fn id(&self) -> String {
        format!(
            "{}-{}",
            severity_id(self.severity, self.severity_kind),
            self.state.name()
        )
    }
}

/// A finished 1D run: the lesion waveforms over one converged cycle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Network1dRecord {
    /// Hash of `inputs` ([`inputs_hash`]).
    pub inputs_hash: String,
    /// The inputs.
    pub inputs: Network1dInputs,
    /// Cycles run.
    pub cycles_run: usize,
    /// Largest mid-vessel pressure change per cycle from the second [mmHg].
    pub cycle_change_mmhg: Vec<f64>,
    /// Time from the cycle start [s], `samples_per_cycle + 1` samples from 0 to the period.
    pub t_s: Vec<f64>,
    /// Lesion inlet flow (`lad_proximal.inlet.q`) [m³/s].
    pub q_in_m3_s: Vec<f64>,
    /// Lesion outlet pressure (`lad_proximal.outlet.p`) [Pa].
    pub p_out_pa: Vec<f64>,
    /// Lesion inlet pressure (`lad_proximal.inlet.p`) [Pa].
    pub p_in_pa: Vec<f64>,
    /// Mean inlet flow [mL/s].
    pub q_mean_ml_s: f64,
    /// Mean outlet flow [mL/s] (equals the inlet's in a periodic state: a check of the grid).
    pub q_out_mean_ml_s: f64,
    /// Mean outlet pressure [mmHg].
    pub p_out_mean_mmhg: f64,
    /// Mean 1D pressure drop across the lesion vessel [mmHg].
    pub dp_1d_mean_mmhg: f64,
    /// Wall time [s].
    pub wall_s: f64,
}

impl Network1dRecord {
    /// The 2D boundary waveform (t, Q, P_out).
    pub fn waveform(&self) -> Waveform {
        Waveform {
            t: self.t_s.clone(),
            q: self.q_in_m3_s.clone(),
            p_out: self.p_out_pa.clone(),
            period: self.t_s[self.t_s.len() - 1],
        }
    }
}

/// What a saved case depends on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CaseInputs {
    /// [`SAVE_VERSION`].
    pub version: u32,
    /// The case.
    pub case: CaseSpec,
    /// Hyperaemia factor.
    pub hyperaemia_factor: f64,
    /// 1D settings (the waveforms depend on them).
    pub network1d: Network1dSettings,
    /// 2D settings.
    pub lesion2d: Lesion2dSettings,
}

/// The analysed last cycle of one pulsatile 2D run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StateResult {
    /// Mean P_a [mmHg].
    pub pa_mean_mmhg: f64,
    /// Mean P_d [mmHg].
    pub pd_mean_mmhg: f64,
    /// Mean P_a − P_d [mmHg].
    pub dp_mean_mmhg: f64,
    /// Peak P_a − P_d [mmHg].
    pub dp_peak_mmhg: f64,
    /// Mean inlet flow [mL/s].
    pub q_mean_ml_s: f64,
    /// Largest |ΔP(t) − ΔP(t − T)| over the last cycle [mmHg]: the change from the cycle
    /// before, which is the start-up cycle when the run stopped after two.
    pub cycle_change_dp_mmhg: f64,
    /// Relative change of mean ΔP between the last two cycles.
    pub cycle_change_dp_mean_rel: f64,
    /// The periodicity check: how far the last cycle is from closing, the largest change of a
    /// 2D pressure unknown between its start and end states [mmHg] (None in records written
    /// before it was kept).
    #[serde(default)]
    pub cycle_closure_mmhg: Option<f64>,
    /// Reattachment past the lesion centre / D at the last cycle's peak inflow (None: none).
    pub reattachment_z_over_d: Option<f64>,
    /// Lumped estimate of ΔP at the mean flow, the rheology's high-shear viscosity
    /// ([`young_tsai_dp`]: Young–Tsai lesion + Poiseuille straight vessel) [mmHg].
    pub young_tsai_dp_mmhg: f64,
    /// Newton iterations of the run.
    pub newton_iterations: u64,
    /// Numeric LU factorisations of the run (0 in records written before it was kept).
    #[serde(default)]
    pub factorizations: u64,
    /// Unknowns of the 2D model.
    #[serde(default)]
    pub dofs: usize,
    /// The 2D solver's time in assembly, numeric LU and triangular solves [s].
    #[serde(default)]
    pub solver_times_s: SolverTimes,
    /// BDF2 steps per cycle the run used: `lesion2d.steps_per_cycle`, doubled for each rerun
    /// after a divergence (see [`MAX_STEP_DOUBLINGS`]).
    pub steps_per_cycle: u32,
    /// Cycles the run took (at most `lesion2d.cycles`; 0 in records written before it was kept).
    #[serde(default)]
    pub cycles: u32,
    /// The fraction of the starting flow at which the steady start converged: 1, or less
    /// where no steady flow was found there and the run started from the steady flow at that
    /// fraction (1 in records written before it was kept).
    #[serde(default = "one")]
    pub steady_start_fraction: f64,
}

/// Where a 2D run spent its time [s].
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct SolverTimes {
    /// Residual and Jacobian assembly.
    pub assembly: f64,
    /// Numeric LU factorisation (the symbolic one included).
    pub factor: f64,
    /// Triangular solves.
    pub solve: f64,
}

impl std::ops::AddAssign for SolverTimes {
    fn add_assign(&mut self, o: SolverTimes) {
        self.assembly += o.assembly;
        self.factor += o.factor;
        self.solve += o.solve;
    }
}

/// The landmarks of a detected wave-free window (record times of the analysed cycle) [s].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WindowTimes {
    /// Foot of the beat (P_a minimum).
    pub foot_s: f64,
    /// Systolic peak of P_a.
    pub peak_s: f64,
    /// Dicrotic notch.
    pub notch_s: f64,
    /// End-diastole.
    pub end_diastole_s: f64,
    /// Start of the wave-free window.
    pub start_s: f64,
    /// End of the wave-free window.
    pub end_s: f64,
}

impl From<&WaveFreeWindow> for WindowTimes {
    fn from(w: &WaveFreeWindow) -> Self {
        WindowTimes {
            foot_s: w.t_foot_s,
            peak_s: w.t_peak_s,
            notch_s: w.t_notch_s,
            end_diastole_s: w.t_end_diastole_s,
            start_s: w.t_start_s,
            end_s: w.t_end_s,
        }
    }
}

/// A finished case.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CaseRecord {
    /// Hash of `inputs`.
    pub inputs_hash: String,
    /// The inputs.
    pub inputs: CaseInputs,
    /// The `study.csv` row.
    pub row: StudyCase,
    /// Resting run.
    pub rest: StateResult,
    /// Hyperaemic run.
    pub hyperaemia: StateResult,
    /// iFR per beat analysed.
    pub ifr_per_beat: Vec<f64>,
    /// Detected wave-free windows of the resting P_a.
    pub wave_free_windows: Vec<WindowTimes>,
    /// Resting mean ΔP over the wave-free window [mmHg].
    pub dp_wave_free_mmhg: f64,
    /// Distal probe past the lesion centre / D.
    pub probe_z_over_d: f64,
    /// Wall time [s] (both runs).
    pub wall_s: f64,
}

fn one() -> f64 {
    1.0
}

/// FNV-1a 64 of the inputs' JSON, as 16 hex digits: stable across runs and builds.
pub fn inputs_hash<T: Serialize>(inputs: &T) -> String {
    let text = serde_json::to_string(inputs).expect("inputs serialise");
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// What [`run_study`] tells its caller as it goes (on the calling thread).
#[derive(Debug, Clone)]
pub enum StudyEvent {
    /// The plan: jobs to run and jobs resumed from saves.
    Planned {
        /// 1D runs to do.
        network1d_runs: usize,
        /// 1D runs resumed.
        network1d_resumed: usize,
        /// 2D cases to do.
        cases: usize,
        /// Cases resumed.
        cases_resumed: usize,
    },
    /// A 1D run finished.
    Network1dDone {
        /// Its id.
        id: String,
        /// Wall time [s].
        wall_s: f64,
    },
    /// A case finished.
    CaseDone {
        /// Its id.
        id: String,
        /// Wall time [s].
        wall_s: f64,
    },
}

/// Result of [`run_study`].
#[derive(Debug, Clone)]
pub struct StudyReport {
    /// The rows, in [`Study::cases`] order.
    pub cases: Vec<StudyCase>,
    /// The full case records of a one-way study, same order (empty for a coupled one).
    pub records: Vec<CaseRecord>,
    /// The full case records of a coupled study (`coupled.enabled`), same order (else empty).
    pub coupled_records: Vec<CoupledCaseRecord>,
    /// Table 1 rows (rest), per severity.
    pub table1: Vec<Table1Row>,
    /// The 1D runs, per severity rest then hyperaemia.
    pub network1d: Vec<Network1dRecord>,
    /// Ids of the 1D runs done now (not resumed).
    pub network1d_ran: Vec<String>,
    /// Ids of the cases done now (not resumed).
    pub cases_ran: Vec<String>,
    /// Ids of the cases resumed from saves.
    pub cases_resumed: Vec<String>,
    /// Wall time of the 1D stage [s].
    pub wall_1d_s: f64,
    /// Wall time of the 2D stage [s].
    pub wall_2d_s: f64,
    /// Wall time of writing outputs [s].
    pub wall_output_s: f64,
    /// Files written by [`write_study_outputs`].
    pub outputs: Vec<PathBuf>,
}
