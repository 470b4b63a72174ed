//! What `hemocosim patient` finds for a tree: per lesion its grading and its indices
//! ([`LesionOutcome`]), and the whole run ([`PatientSummary`], `summary.json`).

use serde::{Deserialize, Serialize};

/// One lesion: where it is, how severe, and what the two-way co-simulation gave.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LesionOutcome {
    /// Label, `L1`, `L2`, … in the order of the branches and along each.
    pub id: String,
    /// The branch it lies on.
    pub branch: u32,
    /// Its 1D vessel (`branch_<id>`).
    pub vessel: String,
    /// Proximal end, from the branch's start [mm].
    pub start_mm: f64,
    /// Distal end [mm].
    pub end_mm: f64,
    /// Position of the minimal lumen [mm].
    pub mld_position_mm: f64,
    /// Minimal lumen diameter [mm].
    pub mld_mm: f64,
    /// Reference diameter at the minimal lumen [mm].
    pub reference_diameter_mm: f64,
    /// Diameter stenosis (fraction).
    pub ds: f64,
    /// Area stenosis (fraction).
    pub area_stenosis: f64,
    /// Length [mm].
    pub length_mm: f64,
    /// The stretch of the vessel the 2D model replaced [mm from the branch's start].
    pub span_mm: [f64; 2],
    /// Where P_d was read: this far past the span along the main path [mm] (the scenario's
    /// `[sensors] p_d_distance_mm`, or less where the tree ends sooner).
    #[serde(default)]
    pub p_d_distance_mm: f64,
    /// FFR: hyperaemic mean P_d / mean P_a at the clinical sensors (None: not run or failed).
    pub ffr: Option<f64>,
    /// iFR at rest.
    pub ifr: Option<f64>,
    /// Resting mean P_d / P_a.
    pub pd_pa_rest: Option<f64>,
    /// Mean resting pressure drop across the 2D lesion [mmHg].
    pub dp_rest_mmhg: Option<f64>,
    /// Mean hyperaemic pressure drop across the 2D lesion [mmHg].
    pub dp_hyperaemia_mmhg: Option<f64>,
    /// Mean hyperaemic P_a [mmHg].
    pub pa_hyperaemia_mmhg: Option<f64>,
    /// Mean hyperaemic P_d [mmHg].
    pub pd_hyperaemia_mmhg: Option<f64>,
    /// Why the lesion's runs failed.
    pub error: Option<String>,
}

/// The settings a patient run used (shown in the report).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PatientSettings {
    /// Hyperaemia: the microvascular resistances divided by this.
    pub hyperaemia_factor: f64,
    /// The 2D blood model.
    pub rheology: String,
    /// The 2D mesh layout (`graded` or `uniform`) and its level.
    pub mesh: String,
    /// Coupled cycles after the warm-up cycles, per run.
    pub cycles: u32,
    /// Warm-up cycles per run.
    pub warmup_cycles: u32,
    /// Where P_d is read: this far past the lesion [mm].
    pub p_d_distance_mm: f64,
}

/// `summary.json` of `hemocosim patient`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PatientSummary {
    /// The tree file.
    pub input: String,
    /// Its kind: `vtp`, `csv`.
    pub format: String,
    /// Branches of the tree.
    pub branches: usize,
    /// The lesions.
    pub lesions: Vec<LesionOutcome>,
    /// The settings.
    pub settings: PatientSettings,
    /// The FFR cut-off (0.80).
    pub ffr_cutoff: f64,
    /// The iFR cut-off (0.89).
    pub ifr_cutoff: f64,
    /// Wall time of the run [s].
    pub wall_s: f64,
}
