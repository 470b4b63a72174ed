//! The seed's study (issue #5): FFR, iFR and pressure drop of a stenosed proximal LAD over
//! severities × blood rheologies × smooth / irregular lesions, one-way 1D → 2D as in the seed.
//!
//! Stages of [`run_study`], for a validated [`Study`]:
//! 1. **1D stage**, one job per severity and state (rest, hyperaemia): the built-in `arterial61`
//!    network with that proximal-LAD stenosis ([`crate::network1d::builtin::arterial61`]) runs to
//!    periodic convergence; the lesion's inlet flow (`lad_proximal.inlet.q`) and outlet pressure
//!    (`lad_proximal.outlet.p`) over the last cycle become the 2D boundary waveforms (the seed's
//!    Fig. 5 and Table 1).
//! 2. **2D stage**, one job per case (severity × rheology × geometry): the pulsatile 2D lesion
//!    model runs on the rest waveforms (→ iFR, resting ΔP) and on the hyperaemic waveforms
//!    (→ FFR, hyperaemic ΔP), from a steady solution at the waveform sample nearest the mean
//!    flow (which cuts the start-up transient) for [`Lesion2dSettings::cycles`] cycles; the last
//!    cycle is analysed. A run that diverges is redone at twice the steps per cycle, at most
//!    [`MAX_STEP_DOUBLINGS`] times. With [`CoupledSettings::enabled`] (`--coupled`) this stage
//!    runs each case two-way through the co-simulation instead ([`coupled`]).
//! 3. **Outputs**: each finished job is saved at once (`network1d/<id>.json`, `cases/<id>.json`)
//!    with a hash of its inputs, so a rerun skips it when the inputs are unchanged and redoes it
//!    otherwise; at the end [`write_study_outputs`] writes `study.csv`, `table1.csv` and the
//!    figures.
//!
//! Jobs run on `jobs` scoped threads pulling from one queue (the 1D and 2D solvers are
//! single-threaded); events go to the caller's callback on the calling thread.
//!
//! ## Hyperaemia
//! The seed's outlets have zero reflection (R_t = 0) and so no resistance to lower. Here the
//! three coronary outlets (LAD, LCx, RCA) are the Windkessels of Reymond et al. 2009
//! ([`CoronaryOutlets::Windkessel`]) in both states; in hyperaemia their resistances R1 and R2
//! (the microvascular resistance) are divided by [`Study::hyperaemia_factor`] (default 4,
//! literature 3–5 at maximal hyperaemia), the compliance is unchanged. Every other outlet keeps
//! R_t = 0 as in the seed.
//!
//! ## Pressures
//! P_a is the area-averaged pressure of the 2D inlet section, P_d the area-averaged pressure of
//! the section [`Lesion2dSettings::probe_d`] diameters past the lesion centre (default 15 D, past
//! the recirculation: the reattachment at the last cycle's peak inflow is saved per case and
//! state, `reattachment_z_over_d`, and is at most ≈ 11 D, at the 70 % irregular lesion in
//! hyperaemia). The 2D vessel is straight
//! with the radius of the 1D proximal LAD at the lesion centre and the 1D lesion length.
//!
//! In `study.csv`, `dp_mean_mmhg`, `dp_peak_mmhg`, `pa_mean_mmhg` and `pd_mean_mmhg` are those of
//! the hyperaemic run (the state of FFR = pd/pa); the resting figures, the wave-free ΔP and the
//! detected wave-free windows are in `cases/<id>.json`.

pub mod coupled;
pub use coupled::{CoupledCaseInputs, CoupledCaseRecord, CoupledSettings};

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::study_output::{
    write_study_outputs, Geometry, Rheology, SeverityKind, StudyCase, StudyOutputError, Table1Row,
};
use super::{ffr, ifr, pressure_drop, ClinicalError, Record, WaveFreeWindow};
use crate::network1d::builtin::{arterial61, CoronaryOutlets};
use crate::network1d::lumped::{PressureDrop as _, YoungTsai};
use crate::network1d::tube::Blood;
use crate::network1d::{Network, Simulation, SolverOptions};
use crate::network1d::{Probe, Quantity, RunConfig, Site, StepError};
use crate::stenosis2d::case::{
    BloodInput, Case, CaseError, CaseFile, Flow, LesionInput, MeshInput, OutputInput, ShapeName,
    VesselInput, Waveform,
};
use crate::stenosis2d::solver::SolveError;
use crate::stenosis2d::LesionSolver;
use crate::units::{pa_to_mmhg, ML_M3, MMHG_PA, MM_M};

/// Bumped whenever the runner changes what a saved job means, so old saves are redone.
const SAVE_VERSION: u32 = 2;

/// Radius of the `arterial61` proximal LAD at its stenosis centre [mm] (Ø 3.8 → 3.066 mm over
/// 15 mm, centre at 7.5 mm).
pub const LAD_RADIUS_MM: f64 = 0.25 * (3.8 + 3.066);
/// Length of the `arterial61` proximal-LAD stenosis [mm].
pub const LAD_LESION_LENGTH_MM: f64 = 10.0;

/// The 1D stage's settings (`[network1d]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Network1dSettings {
    /// Target grid spacing Δx of every vessel but the stenosed one [mm], > 0 (default 2: the
    /// lesion's mean inflow within 2.2 % of a 1 mm grid, see the README).
    pub dx_mm: f64,
    /// Target grid spacing Δx of the stenosed proximal LAD [mm], > 0 (default 0.5: the cosine
    /// lesion needs a fine grid; at 2 mm the mean flow entering the 70 % lesion differs from the
    /// one leaving it by more than its value; 0.5 mm is within 1 % of 0.25 mm, see the README).
    pub lesion_dx_mm: f64,
    /// Most cardiac cycles, ≥ 2 (default 12).
    pub max_cycles: usize,
    /// Periodic when the largest mid-vessel pressure change between two cycles is below this
    /// [mmHg], > 0 (default 0.05). Not reaching it within `max_cycles` is an error.
    pub tolerance_mmhg: f64,
    /// Samples per cycle of the waveforms handed to the 2D model, ≥ 20 (default 200).
    pub samples_per_cycle: usize,
}

impl Default for Network1dSettings {
    fn default() -> Self {
        Network1dSettings {
            dx_mm: 2.0,
            lesion_dx_mm: 0.5,
            max_cycles: 12,
            tolerance_mmhg: 0.05,
            samples_per_cycle: 200,
        }
    }
}

/// The 2D stage's settings (`[lesion2d]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Lesion2dSettings {
    /// Vessel radius R0 [mm], > 0 (default [`LAD_RADIUS_MM`]).
    pub radius_mm: f64,
    /// Lesion length [mm], > 0 (default [`LAD_LESION_LENGTH_MM`], the 1D lesion's).
    pub lesion_length_mm: f64,
    /// Straight length before the lesion in diameters, ≥ 0 (default 5).
    pub upstream_d: f64,
    /// Straight length after the lesion in diameters, ≥ 0 (default 20).
    pub downstream_d: f64,
    /// Distal probe (P_d) position past the lesion centre in diameters, > 0 and inside the
    /// vessel (default 15: past the recirculation, whose reattachment at the peak hyperaemic
    /// inflow of the 70 % irregular lesion is ≈ 11 D).
    pub probe_d: f64,
    /// Ripple amplitude of irregular lesions ε / R0, in (0, 0.5) (default 0.05).
    pub irregularity_amplitude: f64,
    /// Ripples over an irregular lesion, ≥ 1 (default 6).
    pub irregularity_ripples: u32,
    /// Mesh level 0–6 (default 0: with 100 steps per cycle, the 70 % lesions' mean ΔP is within
    /// 5 % and FFR within 0.005 of level 1 with 200 steps, see the README).
    pub mesh_level: u32,
    /// BDF2 steps per cardiac cycle, ≥ 8 (default 100).
    pub steps_per_cycle: u32,
    /// Cardiac cycles per run, ≥ 2 (default 3); the last is analysed and its change from the
    /// one before is saved (≤ 4e-10 mmHg in ΔP in the default study).
    pub cycles: u32,
}

impl Default for Lesion2dSettings {
    fn default() -> Self {
        Lesion2dSettings {
            radius_mm: LAD_RADIUS_MM,
            lesion_length_mm: LAD_LESION_LENGTH_MM,
            upstream_d: 5.0,
            downstream_d: 20.0,
            probe_d: 15.0,
            irregularity_amplitude: 0.05,
            irregularity_ripples: 6,
            mesh_level: 0,
            steps_per_cycle: 100,
            cycles: 3,
        }
    }
}

/// A study (the TOML file of `hemocosim study`). The default is the seed's 24 cases.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Study {
    /// Severities as fractions in (0, 1), distinct (default 0.4, 0.5, 0.7). Given in a file, it
    /// needs `severity_kind`.
    pub severities: Option<Vec<f64>>,
    /// `area` or `diameter`, required with `severities` (default `area`).
    pub severity_kind: Option<SeverityKind>,
    /// Rheology names: `newtonian`, `power-law`, `carreau-yasuda`, `casson` (default all four).
    pub rheologies: Vec<String>,
    /// Lesion surfaces: `smooth`, `irregular` (default both).
    pub geometries: Vec<String>,
    /// Hyperaemia: the coronary microvascular resistances are divided by this, in [1, 10]
    /// (default 4; literature 3–5 at maximal hyperaemia).
    pub hyperaemia_factor: f64,
    /// `[network1d]`.
    pub network1d: Network1dSettings,
    /// `[lesion2d]`.
    pub lesion2d: Lesion2dSettings,
    /// `[coupled]`: run the 2D stage through the two-way co-simulation instead (`--coupled`).
    pub coupled: CoupledSettings,
}

impl Default for Study {
    fn default() -> Self {
        Study {
            severities: None,
            severity_kind: None,
            rheologies: Rheology::ALL.iter().map(|r| r.name().to_owned()).collect(),
            geometries: Geometry::ALL.iter().map(|g| g.name().to_owned()).collect(),
            hyperaemia_factor: 4.0,
            network1d: Network1dSettings::default(),
            lesion2d: Lesion2dSettings::default(),
            coupled: CoupledSettings::default(),
        }
    }
}

/// Default severities (area fractions).
pub const DEFAULT_SEVERITIES: [f64; 3] = [0.4, 0.5, 0.7];

/// Why a study cannot run or did not finish.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// TOML syntax, or an unknown key.
    #[error("study file: {0}")]
    Toml(String),
    /// Reading the study file failed.
    #[error("cannot read {path}: {cause}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The cause.
        cause: std::io::Error,
    },
    /// A field breaks its constraint.
    #[error("study field `{field}` must be {constraint}, got {value}")]
    Field {
        /// The field.
        field: String,
        /// The constraint.
        constraint: String,
        /// The value given.
        value: String,
    },
    /// The 2D case could not be set up.
    #[error("case {case}: {cause}")]
    Case2d {
        /// The case id.
        case: String,
        /// The cause.
        cause: CaseError,
    },
    /// A 1D run failed.
    #[error("1D run {run}: {cause}")]
    Step1d {
        /// The 1D run id.
        run: String,
        /// The cause.
        cause: StepError,
    },
    /// A 1D run did not become periodic.
    #[error("1D run {run}: not periodic after {cycles} cycles (last change {change_mmhg:.3} mmHg, tolerance {tolerance_mmhg} mmHg); raise network1d.max_cycles")]
    NotPeriodic {
        /// The 1D run id.
        run: String,
        /// Cycles run.
        cycles: usize,
        /// Last cycle-to-cycle change [mmHg].
        change_mmhg: f64,
        /// The tolerance [mmHg].
        tolerance_mmhg: f64,
    },
    /// A 2D solve failed.
    #[error("case {case} ({state}): {cause}")]
    Solve2d {
        /// The case id.
        case: String,
        /// `rest` or `hyperaemia`.
        state: &'static str,
        /// The cause.
        cause: SolveError,
    },
    /// An index could not be computed from a 2D record.
    #[error("case {case} ({state}): {cause}")]
    Index {
        /// The case id.
        case: String,
        /// `rest` or `hyperaemia`.
        state: &'static str,
        /// The cause.
        cause: ClinicalError,
    },
    /// Saving or reading a job file failed.
    #[error("{path}: {reason}")]
    Save {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        reason: String,
    },
    /// Writing the tables and figures failed.
    #[error(transparent)]
    Output(#[from] StudyOutputError),
    /// A worker thread panicked.
    #[error("a study worker panicked: {0}")]
    Panic(String),
    /// A coupled (two-way co-simulation) run of a case failed, or its settings are invalid.
    #[error("case {case} ({state}), coupled run: {cause}")]
    Coupled {
        /// The case id (`settings` for the `[coupled]` settings).
        case: String,
        /// `rest` or `hyperaemia`.
        state: &'static str,
        /// The cause.
        cause: String,
    },
}

fn field_err(
    field: &str,
    constraint: impl Into<String>,
    value: impl std::fmt::Debug,
) -> StudyError {
    StudyError::Field {
        field: field.to_owned(),
        constraint: constraint.into(),
        value: format!("{value:?}"),
    }
}

/// Cardiac state of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CardiacState {
    /// Coronary Windkessels as in Reymond 2009.
    Rest,
    /// Coronary resistances divided by the hyperaemia factor.
    Hyperaemia,
}

impl CardiacState {
    /// `rest` or `hyperaemia`.
    pub fn name(self) -> &'static str {
        match self {
            CardiacState::Rest => "rest",
            CardiacState::Hyperaemia => "hyperaemia",
        }
    }
}

/// One case of a study.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CaseSpec {
    /// Severity fraction.
    pub severity: f64,
    /// What it measures.
    pub severity_kind: SeverityKind,
    /// Rheology.
    pub rheology: Rheology,
    /// Lesion surface.
    pub geometry: Geometry,
}

impl CaseSpec {
    /// File-name id, e.g. `area40-casson-irregular`.
    pub fn id(&self) -> String {
        format!(
            "{}-{}-{}",
            severity_id(self.severity, self.severity_kind),
            self.rheology.name(),
            self.geometry.name()
        )
    }
}

/// `area40`, `diameter22.5`.
fn severity_id(s: f64, kind: SeverityKind) -> String {
    let pct = (s * 100.0 * 1e6).round() / 1e6;
    format!("{}{}", kind.name(), pct)
}

impl Study {
    /// Parses TOML text (unknown keys are errors); call [`Study::validate`] next.
    pub fn parse(text: &str) -> Result<Study, StudyError> {
        toml::from_str(text).map_err(|e| StudyError::Toml(e.to_string().trim().to_owned()))
    }

    /// Reads, parses and validates a study file.
    pub fn load(path: &Path) -> Result<Study, StudyError> {
        let text = std::fs::read_to_string(path).map_err(|cause| StudyError::Read {
            path: path.into(),
            cause,
        })?;
        let s = Study::parse(&text)?;
        s.validate()?;
        Ok(s)
    }

    /// Severities and their kind with defaults applied (the kind is required with severities).
    pub fn severities(&self) -> Result<(Vec<f64>, SeverityKind), StudyError> {
        match (&self.severities, self.severity_kind) {
            (Some(s), Some(k)) => Ok((s.clone(), k)),
            (None, k) => Ok((DEFAULT_SEVERITIES.to_vec(), k.unwrap_or(SeverityKind::Area))),
            (Some(_), None) => Err(field_err(
                "severity_kind",
                "given with `severities`: \"area\" or \"diameter\"",
                "nothing",
            )),
        }
    }

    /// Checks every field; the error names the field and its constraint.
    pub fn validate(&self) -> Result<(), StudyError> {
        let (sev, _) = self.severities()?;
        if sev.is_empty() {
            return Err(field_err("severities", "non-empty", sev));
        }
        for (i, s) in sev.iter().enumerate() {
            if !(*s > 0.0 && *s < 1.0) {
                return Err(field_err("severities", "fractions in (0, 1)", s));
            }
            if sev[..i].contains(s) {
                return Err(field_err("severities", "distinct", s));
            }
        }
        self.rheology_list()?;
        self.geometry_list()?;
        if !(self.hyperaemia_factor >= 1.0 && self.hyperaemia_factor <= 10.0) {
            return Err(field_err(
                "hyperaemia_factor",
                "in [1, 10]",
                self.hyperaemia_factor,
            ));
        }
        let n = &self.network1d;
        if !(n.dx_mm > 0.0 && n.dx_mm.is_finite()) {
            return Err(field_err("network1d.dx_mm", "> 0", n.dx_mm));
        }
        if !(n.lesion_dx_mm > 0.0 && n.lesion_dx_mm.is_finite()) {
            return Err(field_err("network1d.lesion_dx_mm", "> 0", n.lesion_dx_mm));
        }
        if n.max_cycles < 2 {
            return Err(field_err("network1d.max_cycles", "≥ 2", n.max_cycles));
        }
        if !(n.tolerance_mmhg > 0.0 && n.tolerance_mmhg.is_finite()) {
            return Err(field_err(
                "network1d.tolerance_mmhg",
                "> 0",
                n.tolerance_mmhg,
            ));
        }
        if n.samples_per_cycle < 20 {
            return Err(field_err(
                "network1d.samples_per_cycle",
                "≥ 20",
                n.samples_per_cycle,
            ));
        }
        let l = &self.lesion2d;
        for (name, v) in [
            ("lesion2d.radius_mm", l.radius_mm),
            ("lesion2d.lesion_length_mm", l.lesion_length_mm),
            ("lesion2d.probe_d", l.probe_d),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(field_err(name, "> 0", v));
            }
        }
        for (name, v) in [
            ("lesion2d.upstream_d", l.upstream_d),
            ("lesion2d.downstream_d", l.downstream_d),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(field_err(name, "≥ 0", v));
            }
        }
        let lesion_d = l.lesion_length_mm / (2.0 * l.radius_mm);
        if l.probe_d > 0.5 * lesion_d + l.downstream_d {
            return Err(field_err(
                "lesion2d.probe_d",
                "inside the vessel (≤ half the lesion length + downstream_d, in diameters)",
                l.probe_d,
            ));
        }
        if !(l.irregularity_amplitude > 0.0 && l.irregularity_amplitude < 0.5) {
            return Err(field_err(
                "lesion2d.irregularity_amplitude",
                "in (0, 0.5)",
                l.irregularity_amplitude,
            ));
        }
        if l.irregularity_ripples < 1 {
            return Err(field_err(
                "lesion2d.irregularity_ripples",
                "≥ 1",
                l.irregularity_ripples,
            ));
        }
        if l.mesh_level > 6 {
            return Err(field_err("lesion2d.mesh_level", "in 0..=6", l.mesh_level));
        }
        if l.steps_per_cycle < 8 {
            return Err(field_err(
                "lesion2d.steps_per_cycle",
                "≥ 8",
                l.steps_per_cycle,
            ));
        }
        if l.cycles < 2 {
            return Err(field_err("lesion2d.cycles", "≥ 2", l.cycles));
        }
        // Every case's 2D set-up must be valid too (geometry of the most severe irregular lesion).
        for c in self.cases()? {
            self.lesion_case(&c)?;
        }
        coupled::validate(self)
    }

    fn rheology_list(&self) -> Result<Vec<Rheology>, StudyError> {
        parse_names("rheologies", &self.rheologies)
    }

    fn geometry_list(&self) -> Result<Vec<Geometry>, StudyError> {
        parse_names("geometries", &self.geometries)
    }

    /// The cases: severities × rheologies × geometries, in that nesting order.
    pub fn cases(&self) -> Result<Vec<CaseSpec>, StudyError> {
        let (sev, kind) = self.severities()?;
        let rh = self.rheology_list()?;
        let ge = self.geometry_list()?;
        let mut out = Vec::with_capacity(sev.len() * rh.len() * ge.len());
        for &s in &sev {
            for &r in &rh {
                for &g in &ge {
                    out.push(CaseSpec {
                        severity: s,
                        severity_kind: kind,
                        rheology: r,
                        geometry: g,
                    });
                }
            }
        }
        Ok(out)
    }

    /// The validated 2D case of `c` (steady flow placeholder replaced by the waveforms later).
    fn lesion_case(&self, c: &CaseSpec) -> Result<Case, StudyError> {
        let l = &self.lesion2d;
        let file = CaseFile {
            vessel: VesselInput {
                radius_mm: l.radius_mm,
                outlet_radius_mm: None,
                upstream_d: l.upstream_d,
                lesion_length_d: l.lesion_length_mm / (2.0 * l.radius_mm),
                downstream_d: l.downstream_d,
            },
            lesion: LesionInput {
                severity: Some(c.severity),
                severity_kind: Some(c.severity_kind),
                shape: match c.geometry {
                    Geometry::Smooth => ShapeName::Cosine,
                    Geometry::Irregular => ShapeName::Irregular,
                },
                irregularity_amplitude: l.irregularity_amplitude,
                irregularity_ripples: l.irregularity_ripples,
                profile_csv: None,
            },
            blood: BloodInput {
                rheology: Some(c.rheology.name().to_owned()),
                density: Some(BLOOD_DENSITY),
                ..BloodInput::default()
            },
            flow: crate::stenosis2d::case::FlowInput {
                cycles: l.cycles,
                steps_per_cycle: l.steps_per_cycle,
                ..Default::default()
            },
            mesh: MeshInput {
                level: l.mesh_level,
                ..MeshInput::default()
            },
            solver: Default::default(),
            output: OutputInput {
                probe_d: l.probe_d,
                vtk: false,
            },
        };
        file.validate(Path::new("."))
            .map_err(|cause| StudyError::Case2d {
                case: c.id(),
                cause,
            })
    }
}

/// Blood density of both models [kg/m³] (`arterial61`'s).
const BLOOD_DENSITY: f64 = 1060.0;

fn parse_names<T: std::str::FromStr<Err = super::study_output::UnknownName> + PartialEq>(
    field: &'static str,
    names: &[String],
) -> Result<Vec<T>, StudyError> {
    if names.is_empty() {
        return Err(field_err(field, "non-empty", names));
    }
    let mut out: Vec<T> = Vec::with_capacity(names.len());
    for n in names {
        let v: T = n
            .parse()
            .map_err(|e: super::study_output::UnknownName| StudyError::Field {
                field: field.to_owned(),
                constraint: "names from the list".into(),
                value: e.to_string(),
            })?;
        if out.contains(&v) {
            return Err(field_err(field, "distinct", n));
        }
        out.push(v);
    }
    Ok(out)
}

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
    /// Largest |ΔP(t) − ΔP(t − T)| over the last cycle [mmHg] (periodicity check).
    pub cycle_change_dp_mmhg: f64,
    /// Relative change of mean ΔP between the last two cycles.
    pub cycle_change_dp_mean_rel: f64,
    /// Reattachment past the lesion centre / D at the last cycle's peak inflow (None: none).
    pub reattachment_z_over_d: Option<f64>,
    /// Lumped estimate of ΔP at the mean flow, the rheology's high-shear viscosity
    /// ([`young_tsai_dp`]: Young–Tsai lesion + Poiseuille straight vessel) [mmHg].
    pub young_tsai_dp_mmhg: f64,
    /// Newton iterations of the run.
    pub newton_iterations: u64,
    /// BDF2 steps per cycle the run used: `lesion2d.steps_per_cycle`, doubled for each rerun
    /// after a divergence (see [`MAX_STEP_DOUBLINGS`]).
    pub steps_per_cycle: u32,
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

fn read_saved<T: for<'de> Deserialize<'de>>(path: &Path) -> Option<T> {
    let text = std::fs::read_to_string(path).ok()?;
    serde_json::from_str(&text).ok()
}

fn save<T: Serialize>(path: &Path, value: &T) -> Result<(), StudyError> {
    let err = |reason: String| StudyError::Save {
        path: path.into(),
        reason,
    };
    let text = serde_json::to_string_pretty(value).map_err(|e| err(e.to_string()))?;
    // Write then rename, so an interrupted study never leaves a half-written save.
    let tmp = path.with_extension("json.tmp");
    std::fs::write(&tmp, text).map_err(|e| err(e.to_string()))?;
    std::fs::rename(&tmp, path).map_err(|e| err(e.to_string()))
}

/// A saved job: its inputs and their hash.
trait Saved<I> {
    fn saved_inputs(&self) -> (&str, &I);
}

impl Saved<Network1dInputs> for Network1dRecord {
    fn saved_inputs(&self) -> (&str, &Network1dInputs) {
        (&self.inputs_hash, &self.inputs)
    }
}

impl Saved<CaseInputs> for CaseRecord {
    fn saved_inputs(&self) -> (&str, &CaseInputs) {
        (&self.inputs_hash, &self.inputs)
    }
}

impl Saved<CoupledCaseInputs> for CoupledCaseRecord {
    fn saved_inputs(&self) -> (&str, &CoupledCaseInputs) {
        (&self.inputs_hash, &self.inputs)
    }
}

/// The saves `dir/<id>.json` of `inputs` whose inputs are unchanged (None: to run).
fn load_saved<I, R>(dir: &Path, inputs: &[I], id: impl Fn(&I) -> String) -> Vec<Option<R>>
where
    I: Serialize + PartialEq,
    R: Saved<I> + for<'de> Deserialize<'de>,
{
    inputs
        .iter()
        .map(|inp| {
            let saved: Option<R> = read_saved(&dir.join(format!("{}.json", id(inp))));
            saved.filter(|r| {
                let (hash, saved_inp) = r.saved_inputs();
                hash == inputs_hash(inp) && saved_inp == inp
            })
        })
        .collect()
}

/// Indices of the jobs still to run.
fn todo<R>(done: &[Option<R>]) -> Vec<usize> {
    (0..done.len()).filter(|&i| done[i].is_none()).collect()
}

/// Runs the jobs `todo` of `inputs` on `threads` workers; each result is saved at once to
/// `dir/<id>.json`, reported to `on_done` and put in `done`. Returns the ids run.
#[allow(clippy::too_many_arguments)]
fn run_saved<I: Sync, R: Send + Serialize>(
    todo: &[usize],
    inputs: &[I],
    threads: usize,
    dir: &Path,
    id: impl Fn(&I) -> String,
    work: impl Fn(&I) -> Result<R, StudyError> + Sync,
    mut on_done: impl FnMut(&str, &R),
    done: &mut [Option<R>],
) -> Result<Vec<String>, StudyError> {
    let mut ran = Vec::new();
    run_queue(
        todo,
        threads,
        |&i| work(&inputs[i]),
        |k, rec| {
            let i = todo[k];
            let id = id(&inputs[i]);
            save(&dir.join(format!("{id}.json")), &rec)?;
            on_done(&id, &rec);
            ran.push(id);
            done[i] = Some(rec);
            Ok(())
        },
    )?;
    Ok(ran)
}

/// Runs `jobs` closures on `threads` scoped workers pulling from a shared index; results come
/// back to `on_done` on the calling thread. Stops handing out jobs after the first error.
fn run_queue<J: Sync, R: Send>(
    jobs: &[J],
    threads: usize,
    work: impl Fn(&J) -> Result<R, StudyError> + Sync,
    mut on_done: impl FnMut(usize, R) -> Result<(), StudyError>,
) -> Result<(), StudyError> {
    if jobs.is_empty() {
        return Ok(());
    }
    let next = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    let (tx, rx) = mpsc::channel::<(usize, Result<R, StudyError>)>();
    std::thread::scope(|s| {
        let mut handles = Vec::new();
        for _ in 0..threads.clamp(1, jobs.len()) {
            let tx = tx.clone();
            let (next, stop, work) = (&next, &stop, &work);
            handles.push(s.spawn(move || loop {
                if stop.load(Ordering::Relaxed) {
                    break;
                }
                let i = next.fetch_add(1, Ordering::Relaxed);
                if i >= jobs.len() {
                    break;
                }
                let r = work(&jobs[i]);
                if r.is_err() {
                    stop.store(true, Ordering::Relaxed);
                }
                if tx.send((i, r)).is_err() {
                    break;
                }
            }));
        }
        drop(tx);
        let mut first_err = None;
        for (i, r) in rx {
            let r = r.and_then(|v| on_done(i, v));
            if let Err(e) = r {
                stop.store(true, Ordering::Relaxed);
                first_err.get_or_insert(e);
            }
        }
        for h in handles {
            if let Err(p) = h.join() {
                let msg = p
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| p.downcast_ref::<String>().cloned())
                    .unwrap_or_default();
                first_err.get_or_insert(StudyError::Panic(msg));
            }
        }
        first_err.map_or(Ok(()), Err)
    })
}

/// Runs a validated study into `dir` on `jobs` threads (see the module docs), resuming saved
/// jobs whose inputs are unchanged.
pub fn run_study(
    study: &Study,
    dir: &Path,
    jobs: usize,
    mut on_event: impl FnMut(&StudyEvent),
) -> Result<StudyReport, StudyError> {
    study.validate()?;
    let (severities, kind) = study.severities()?;
    let cases = study.cases()?;
    let dir_1d = dir.join("network1d");
    let dir_cases = dir.join(if study.coupled.enabled {
        "cases-coupled"
    } else {
        "cases"
    });
    for d in [&dir_1d, &dir_cases] {
        std::fs::create_dir_all(d).map_err(|e| StudyError::Save {
            path: d.clone(),
            reason: e.to_string(),
        })?;
    }

    // Plan: which jobs have a save with the same inputs.
    let inputs_1d: Vec<Network1dInputs> = severities
        .iter()
        .flat_map(|&s| {
            [CardiacState::Rest, CardiacState::Hyperaemia].map(|state| Network1dInputs {
                version: SAVE_VERSION,
                severity: s,
                severity_kind: kind,
                state,
                resistance_divisor: match state {
                    CardiacState::Rest => 1.0,
                    CardiacState::Hyperaemia => study.hyperaemia_factor,
                },
                settings: study.network1d.clone(),
            })
        })
        .collect();
    let mut done_1d: Vec<Option<Network1dRecord>> =
        load_saved(&dir_1d, &inputs_1d, Network1dInputs::id);
    let coupled = study.coupled.enabled;
    let inputs_2d: Vec<CaseInputs> = cases
        .iter()
        .map(|c| CaseInputs {
            version: SAVE_VERSION,
            case: *c,
            hyperaemia_factor: study.hyperaemia_factor,
            network1d: study.network1d.clone(),
            lesion2d: study.lesion2d.clone(),
        })
        .collect();
    let inputs_c: Vec<CoupledCaseInputs> = cases
        .iter()
        .map(|c| CoupledCaseInputs::new(study, *c))
        .collect();
    let (mut done_2d, mut done_c): (Vec<Option<CaseRecord>>, Vec<Option<CoupledCaseRecord>>) =
        if coupled {
            let d = load_saved(&dir_cases, &inputs_c, |i| i.case.id());
            (vec![None; cases.len()], d)
        } else {
            let d = load_saved(&dir_cases, &inputs_2d, |i| i.case.id());
            (d, vec![None; cases.len()])
        };
    let todo_1d = todo(&done_1d);
    let todo_2d = if coupled {
        todo(&done_c)
    } else {
        todo(&done_2d)
    };
    let cases_resumed: Vec<String> = (0..cases.len())
        .filter(|i| !todo_2d.contains(i))
        .map(|i| cases[i].id())
        .collect();
    on_event(&StudyEvent::Planned {
        network1d_runs: todo_1d.len(),
        network1d_resumed: inputs_1d.len() - todo_1d.len(),
        cases: todo_2d.len(),
        cases_resumed: cases_resumed.len(),
    });

    // 1D stage (only the runs missing; a resumed study whose cases are all done still needs
    // the 1D records for Table 1 and Fig. 5, which are saved too).
    let t1 = Instant::now();
    let network1d_ran = run_saved(
        &todo_1d,
        &inputs_1d,
        jobs,
        &dir_1d,
        Network1dInputs::id,
        run_network1d,
        |id, rec| {
            on_event(&StudyEvent::Network1dDone {
                id: id.to_owned(),
                wall_s: rec.wall_s,
            })
        },
        &mut done_1d,
    )?;
    let wall_1d_s = t1.elapsed().as_secs_f64();
    let records_1d: Vec<Network1dRecord> = done_1d
        .into_iter()
        .map(|r| r.expect("every 1D run done"))
        .collect();
    let by_key: HashMap<(u64, CardiacState), &Network1dRecord> = records_1d
        .iter()
        .map(|r| ((r.inputs.severity.to_bits(), r.inputs.state), r))
        .collect();

    // 2D stage.
    let t2 = Instant::now();
    let cases_ran = if coupled {
        run_saved(
            &todo_2d,
            &inputs_c,
            jobs,
            &dir_cases,
            |i| i.case.id(),
            |inp| coupled::run_case(study, inp, dir),
            |id, rec| {
                on_event(&StudyEvent::CaseDone {
                    id: id.to_owned(),
                    wall_s: rec.wall_s,
                })
            },
            &mut done_c,
        )?
    } else {
        run_saved(
            &todo_2d,
            &inputs_2d,
            jobs,
            &dir_cases,
            |i| i.case.id(),
            |inp| {
                let bits = inp.case.severity.to_bits();
                run_case(
                    study,
                    inp,
                    by_key[&(bits, CardiacState::Rest)],
                    by_key[&(bits, CardiacState::Hyperaemia)],
                )
            },
            |id, rec| {
                on_event(&StudyEvent::CaseDone {
                    id: id.to_owned(),
                    wall_s: rec.wall_s,
                })
            },
            &mut done_2d,
        )?
    };
    let wall_2d_s = t2.elapsed().as_secs_f64();
    let records: Vec<CaseRecord> = done_2d.into_iter().flatten().collect();
    let coupled_records: Vec<CoupledCaseRecord> = done_c.into_iter().flatten().collect();

    // Outputs.
    let t3 = Instant::now();
    let rows: Vec<StudyCase> = if coupled {
        coupled_records.iter().map(|r| r.row).collect()
    } else {
        records.iter().map(|r| r.row).collect()
    };
    debug_assert_eq!(rows.len(), cases.len());
    let table1: Vec<Table1Row> = records_1d
        .iter()
        .filter(|r| r.inputs.state == CardiacState::Rest)
        .map(|r| Table1Row {
            severity: r.inputs.severity,
            severity_kind: r.inputs.severity_kind,
            outlet_pressure_mmhg: r.p_out_mean_mmhg,
            inlet_flow_mean_ml_s: r.q_mean_ml_s,
        })
        .collect();
    let waveforms: Vec<(String, Vec<(f64, f64)>)> = records_1d
        .iter()
        .map(|r| {
            (
                format!(
                    "{} {}, {}",
                    pct_label(r.inputs.severity),
                    r.inputs.severity_kind.name(),
                    r.inputs.state.name()
                ),
                r.t_s
                    .iter()
                    .copied()
                    .zip(r.q_in_m3_s.iter().copied())
                    .collect(),
            )
        })
        .collect();
    let outputs = write_study_outputs(dir, &rows, &table1, &waveforms)?;
    Ok(StudyReport {
        cases: rows,
        records,
        coupled_records,
        table1,
        network1d: records_1d,
        network1d_ran,
        cases_ran,
        cases_resumed,
        wall_1d_s,
        wall_2d_s,
        wall_output_s: t3.elapsed().as_secs_f64(),
        outputs,
    })
}

fn pct_label(s: f64) -> String {
    format!("{} %", (s * 100.0 * 1e6).round() / 1e6)
}

/// `arterial61` with the stenosis and the coronary Windkessels, resistances divided by
/// `divisor` (1 at rest); grid spacing `dx` [m] in every vessel but `lad_proximal`, which gets
/// `lesion_dx` [m] (points = ⌈L/Δx⌉ + 1, at least 3).
pub fn study_network(
    severity: f64,
    kind: SeverityKind,
    divisor: f64,
    dx: f64,
    lesion_dx: f64,
) -> Network {
    let mut spec = arterial61(severity, kind, CoronaryOutlets::Windkessel).into_spec();
    crate::network1d::vessel::dilate(&mut spec.vessels, divisor);
    for v in spec.vessels.iter_mut() {
        let h = if v.name == "lad_proximal" {
            lesion_dx
        } else {
            dx
        };
        v.points = Some(((v.length / h).ceil() as usize + 1).max(3));
    }
    Network::new(spec).expect("arterial61 with scaled coronary resistances is valid")
}

/// One 1D run to periodic convergence; the lesion waveforms of the last cycle.
pub fn run_network1d(inp: &Network1dInputs) -> Result<Network1dRecord, StudyError> {
    let t0 = Instant::now();
    let id = inp.id();
    let s = &inp.settings;
    let net = study_network(
        inp.severity,
        inp.severity_kind,
        inp.resistance_divisor,
        s.dx_mm * MM_M,
        s.lesion_dx_mm * MM_M,
    );
    let opts = SolverOptions::default();
    let lad = net
        .vessel_id("lad_proximal")
        .expect("arterial61 has lad_proximal");
    let probe = |site, quantity| Probe {
        vessel: lad,
        site,
        quantity,
    };
    let cfg = RunConfig {
        max_cycles: s.max_cycles,
        tolerance: Some(s.tolerance_mmhg * MMHG_PA),
        samples_per_cycle: s.samples_per_cycle,
        probes: vec![
            probe(Site::Inlet, Quantity::Q),
            probe(Site::Outlet, Quantity::P),
            probe(Site::Inlet, Quantity::P),
            probe(Site::Outlet, Quantity::Q),
        ],
    };
    let mut sim = Simulation::new(net, &opts).map_err(|e| {
        field_err(
            "network1d",
            "valid 1D solver options",
            e.to_string().as_str(),
        )
    })?;
    let period = sim.period();
    let rep = sim
        .run(&cfg, |_, _| {})
        .map_err(|cause| StudyError::Step1d {
            run: id.clone(),
            cause,
        })?;
    let cycle_change_mmhg: Vec<f64> = rep.cycle_change.iter().map(|c| c / MMHG_PA).collect();
    if !rep.converged {
        return Err(StudyError::NotPeriodic {
            run: id,
            cycles: rep.cycles_run,
            change_mmhg: cycle_change_mmhg.last().copied().unwrap_or(f64::NAN),
            tolerance_mmhg: s.tolerance_mmhg,
        });
    }
    // Samples at T/s, 2T/s, …, T of the last cycle; t = 0 is the periodic copy of t = T.
    let n = rep.times.len();
    let t_start = rep.times[n - 1] - period;
    let mut t_s = Vec::with_capacity(n + 1);
    t_s.push(0.0);
    t_s.extend(rep.times.iter().map(|t| t - t_start));
    t_s[n] = period;
    let periodic = |v: &Vec<f64>| {
        let mut out = Vec::with_capacity(n + 1);
        out.push(v[n - 1]);
        out.extend_from_slice(v);
        out
    };
    let q = periodic(&rep.samples[0]);
    let p_out = periodic(&rep.samples[1]);
    let p_in = periodic(&rep.samples[2]);
    let q_out = periodic(&rep.samples[3]);
    // Means over the cycle's n samples (uniform spacing, periodic).
    let mean = |v: &[f64]| v[1..].iter().sum::<f64>() / n as f64;
    Ok(Network1dRecord {
        inputs_hash: inputs_hash(inp),
        inputs: inp.clone(),
        cycles_run: rep.cycles_run,
        cycle_change_mmhg,
        q_mean_ml_s: mean(&q) / ML_M3,
        q_out_mean_ml_s: mean(&q_out) / ML_M3,
        p_out_mean_mmhg: pa_to_mmhg(mean(&p_out)),
        dp_1d_mean_mmhg: pa_to_mmhg(mean(&p_in) - mean(&p_out)),
        t_s,
        q_in_m3_s: q,
        p_out_pa: p_out,
        p_in_pa: p_in,
        wall_s: t0.elapsed().as_secs_f64(),
    })
}

/// Lumped estimate of the 2D ΔP = P_a − P_d [Pa] at steady flow `q` [m³/s] with viscosity `mu`
/// [Pa·s]: the Young–Tsai law of the lesion (smooth throat of the given severity, the lesion
/// length) plus Poiseuille's 8μLQ/(πR0⁴) for the straight vessel between the P_a section (the
/// inlet) and the P_d section ([`Lesion2dSettings::probe_d`] past the lesion centre).
pub fn young_tsai_dp(
    lesion: &Lesion2dSettings,
    severity: f64,
    kind: SeverityKind,
    q: f64,
    mu: f64,
) -> f64 {
    let r0 = lesion.radius_mm * MM_M;
    let a0 = std::f64::consts::PI * r0 * r0;
    let delta = kind.radius_reduction(severity);
    let ls = lesion.lesion_length_mm * MM_M;
    let yt = YoungTsai {
        reference_area: a0,
        throat_area: a0 * (1.0 - delta) * (1.0 - delta),
        length: ls,
        kt: 1.52,
        ku: 1.2,
    };
    let blood = Blood {
        density: BLOOD_DENSITY,
        viscosity: mu,
    };
    let d = 2.0 * r0;
    let straight = lesion.upstream_d * d + (lesion.probe_d * d - 0.5 * ls).max(0.0);
    let poiseuille = 8.0 * mu * straight * q / (std::f64::consts::PI * r0.powi(4));
    yt.pressure_drop(q, 0.0, &blood).0 + poiseuille
}

/// The last cycle of a pulsatile run: times, P_a, P_d, Q (steps + 1 samples).
struct Cycle {
    t: Vec<f64>,
    p_a: Vec<f64>,
    p_d: Vec<f64>,
    q: Vec<f64>,
}

/// Times the 2D step count per cycle may be doubled when a run diverges (100 → 200 → 400 with
/// the default settings).
pub const MAX_STEP_DOUBLINGS: u32 = 2;

/// One state's 2D run. A run whose Newton iteration diverges is redone from its start with
/// twice the steps per cycle, at most [`MAX_STEP_DOUBLINGS`] times (the jet of a 70 % lesion at
/// peak hyperaemic inflow, throat Reynolds number ≈ 2000, outruns a level-0 step of T/100); the
/// steps used are saved with the result. Other failures are returned at once.
fn run_state(
    study: &Study,
    case: &Case,
    id: &str,
    state: CardiacState,
    w: &Waveform,
) -> Result<(Cycle, StateResult, f64), StudyError> {
    let mut steps = study.lesion2d.steps_per_cycle;
    let mut doublings = 0;
    loop {
        match run_state_steps(study, case, id, state, w, steps) {
            Err(StudyError::Solve2d {
                cause: cause @ SolveError::Diverged { .. },
                ..
            }) if doublings < MAX_STEP_DOUBLINGS => {
                tracing::warn!(
                    "case {id} ({}): {cause}; rerunning with {} steps per cycle",
                    state.name(),
                    2 * steps
                );
                steps *= 2;
                doublings += 1;
            }
            r => return r,
        }
    }
}

fn run_state_steps(
    study: &Study,
    case: &Case,
    id: &str,
    state: CardiacState,
    w: &Waveform,
    steps_per_cycle: u32,
) -> Result<(Cycle, StateResult, f64), StudyError> {
    let l = &study.lesion2d;
    let case_err = |cause| StudyError::Case2d {
        case: id.to_owned(),
        cause,
    };
    let solve_err = |cause| StudyError::Solve2d {
        case: id.to_owned(),
        state: state.name(),
        cause,
    };
    let model = case.model(&case.mesh).map_err(case_err)?;
    let n = steps_per_cycle as usize;
    let dt = w.period / n as f64;
    let mut solver =
        LesionSolver::new(&model, dt, case.newton, faer::Par::Seq).map_err(solve_err)?;
    // Start at the waveform sample whose flow is closest to the mean (and positive), from the
    // steady solution there: no jump in flow at the first step, no steady solve of backflow.
    let q_bar = w.q[1..].iter().sum::<f64>() / (w.q.len() - 1) as f64;
    let t_start = (0..w.t.len() - 1)
        .filter(|&i| w.q[i] > 0.0)
        .min_by(|&a, &b| (w.q[a] - q_bar).abs().total_cmp(&(w.q[b] - q_bar).abs()))
        .map_or(0.0, |i| w.t[i]);
    let (q0, p0) = w.at(t_start);
    let (mut st, stats) = solver
        .solve_steady(&model, q0, p0, t_start)
        .map_err(solve_err)?;
    let mut iterations = stats.iterations as u64;
    let out0 = model.outputs(&st.x);
    // Two cycle buffers, the current and the previous, sized once.
    let mut cur = Cycle {
        t: vec![0.0; n + 1],
        p_a: vec![0.0; n + 1],
        p_d: vec![0.0; n + 1],
        q: vec![0.0; n + 1],
    };
    let mut prev = Cycle {
        t: vec![0.0; n + 1],
        p_a: vec![0.0; n + 1],
        p_d: vec![0.0; n + 1],
        q: vec![0.0; n + 1],
    };
    (cur.t[n], cur.p_a[n], cur.p_d[n], cur.q[n]) = (t_start, out0.p_in, out0.p_probe, q0);
    let k_peak = (1..=n)
        .max_by(|a, b| {
            let q = |k: usize| w.at(t_start + k as f64 * dt).0;
            q(*a).total_cmp(&q(*b))
        })
        .unwrap_or(n);
    let mut reattachment = None;
    let cycles = l.cycles as usize;
    for cycle in 0..cycles {
        std::mem::swap(&mut cur, &mut prev);
        (cur.t[0], cur.p_a[0], cur.p_d[0], cur.q[0]) =
            (prev.t[n], prev.p_a[n], prev.p_d[n], prev.q[n]);
        for k in 1..=n {
            let t = t_start + (cycle * n + k) as f64 * dt;
            let (q, p) = w.at(t);
            let rep = solver.step(&model, &mut st, q, p).map_err(solve_err)?;
            iterations += rep.stats.iterations as u64;
            (cur.t[k], cur.p_a[k], cur.p_d[k], cur.q[k]) =
                (t, rep.outputs.p_in, rep.outputs.p_probe, q);
            if cycle + 1 == cycles && k == k_peak {
                reattachment = model.separation(&st.x).1;
            }
        }
    }
    let index_err = |cause| StudyError::Index {
        case: id.to_owned(),
        state: state.name(),
        cause,
    };
    let rec = Record::new(&cur.t, &cur.p_a, &cur.p_d, w.period).map_err(index_err)?;
    let f = ffr(&rec).map_err(index_err)?;
    let dp = |c: &Cycle, k: usize| c.p_a[k] - c.p_d[k];
    let cycle_change_dp = (0..=n)
        .map(|k| (dp(&cur, k) - dp(&prev, k)).abs())
        .fold(0.0, f64::max);
    let mean_dp = |c: &Cycle| (1..=n).map(|k| dp(c, k)).sum::<f64>() / n as f64;
    let (m_cur, m_prev) = (mean_dp(&cur), mean_dp(&prev));
    let peak = (0..=n).map(|k| dp(&cur, k)).fold(f64::MIN, f64::max);
    let q_mean = cur.q[1..].iter().sum::<f64>() / n as f64;
    let d = 2.0 * l.radius_mm * MM_M;
    let zc = case.vessel.lesion_centre();
    let result = StateResult {
        pa_mean_mmhg: pa_to_mmhg(f.p_a_mean_pa),
        pd_mean_mmhg: pa_to_mmhg(f.p_d_mean_pa),
        dp_mean_mmhg: pa_to_mmhg(f.p_a_mean_pa - f.p_d_mean_pa),
        dp_peak_mmhg: pa_to_mmhg(peak),
        q_mean_ml_s: q_mean / ML_M3,
        cycle_change_dp_mmhg: pa_to_mmhg(cycle_change_dp),
        cycle_change_dp_mean_rel: ((m_cur - m_prev) / m_cur).abs(),
        reattachment_z_over_d: reattachment.map(|z| (z - zc) / d),
        young_tsai_dp_mmhg: pa_to_mmhg(young_tsai_dp(
            l,
            case.vessel.severity,
            case.vessel.severity_kind,
            q_mean,
            case.rheology.mu_reference(),
        )),
        newton_iterations: iterations,
        steps_per_cycle,
    };
    Ok((cur, result, f.value))
}

/// One case: the rest and hyperaemic 2D runs on the 1D waveforms of its severity.
pub fn run_case(
    study: &Study,
    inp: &CaseInputs,
    rest_1d: &Network1dRecord,
    hyper_1d: &Network1dRecord,
) -> Result<CaseRecord, StudyError> {
    let t0 = Instant::now();
    let c = &inp.case;
    let id = c.id();
    let mut case = study.lesion_case(c)?;
    let w_rest = rest_1d.waveform();
    let w_hyper = hyper_1d.waveform();
    case.flow = Flow::Waveform(w_rest.clone());
    let (rest_cycle, rest, _) = run_state(study, &case, &id, CardiacState::Rest, &w_rest)?;
    case.flow = Flow::Waveform(w_hyper.clone());
    let (_, hyper, ffr_value) = run_state(study, &case, &id, CardiacState::Hyperaemia, &w_hyper)?;
    let index_err = |cause| StudyError::Index {
        case: id.clone(),
        state: "rest",
        cause,
    };
    let rec = Record::new(
        &rest_cycle.t,
        &rest_cycle.p_a,
        &rest_cycle.p_d,
        w_rest.period,
    )
    .map_err(index_err)?;
    let i = ifr(&rec).map_err(index_err)?;
    let pd = pressure_drop(&rec).map_err(index_err)?;
    let wall_s = t0.elapsed().as_secs_f64();
    let row = StudyCase {
        severity: c.severity,
        severity_kind: c.severity_kind,
        rheology: c.rheology,
        geometry: c.geometry,
        ffr: ffr_value,
        ifr: i.value,
        dp_mean_mmhg: hyper.dp_mean_mmhg,
        dp_peak_mmhg: hyper.dp_peak_mmhg,
        pa_mean_mmhg: hyper.pa_mean_mmhg,
        pd_mean_mmhg: hyper.pd_mean_mmhg,
        wall_s,
    };
    Ok(CaseRecord {
        inputs_hash: inputs_hash(inp),
        inputs: inp.clone(),
        row,
        rest,
        hyperaemia: hyper,
        ifr_per_beat: i.per_beat,
        wave_free_windows: i.windows.iter().map(WindowTimes::from).collect(),
        dp_wave_free_mmhg: pd.wave_free_mean_mmhg(),
        probe_z_over_d: study.lesion2d.probe_d,
        wall_s,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::network1d::boundary::Outlet;

    /// The default is the seed's 24 cases, 40/50/70 % by area.
    #[test]
    fn default_is_the_seeds_24_cases() {
        let s = Study::default();
        s.validate().unwrap();
        let cases = s.cases().unwrap();
        assert_eq!(cases.len(), 24);
        assert!(cases.iter().all(|c| c.severity_kind == SeverityKind::Area));
        assert_eq!(cases[0].id(), "area40-newtonian-smooth");
        let ids: std::collections::HashSet<String> = cases.iter().map(|c| c.id()).collect();
        assert_eq!(ids.len(), 24);
    }

    /// Bad input names the field and the constraint.
    #[test]
    fn bad_input_names_the_field() {
        let cases = [
            ("rheologies = [\"maxwell\"]", "rheologies"),
            ("severities = [0.4]", "severity_kind"),
            ("severities = [1.0]\nseverity_kind = \"area\"", "severities"),
            ("geometries = [\"rough\"]", "geometries"),
            ("hyperaemia_factor = 0.5", "hyperaemia_factor"),
            ("[network1d]\ndx_mm = 0", "network1d.dx_mm"),
            ("[lesion2d]\ncycles = 1", "lesion2d.cycles"),
            ("[lesion2d]\nprobe_d = 40", "lesion2d.probe_d"),
        ];
        for (text, field) in cases {
            let e = Study::parse(text).and_then(|s| s.validate()).unwrap_err();
            let msg = e.to_string();
            assert!(msg.contains(&format!("`{field}`")), "{text}: {msg}");
        }
        let e = Study::parse("severity = 0.4").unwrap_err().to_string();
        assert!(e.contains("severity"), "{e}");
    }

    /// The hash changes with any input and is stable (a fixed value for a fixed input).
    #[test]
    fn inputs_hash_is_stable_and_sensitive() {
        assert_eq!(inputs_hash(&"abc"), inputs_hash(&"abc"));
        // FNV-1a 64 of the 5 bytes `"abc"` (quotes included), computed independently.
        assert_eq!(inputs_hash(&"abc"), format!("{:016x}", fnv(b"\"abc\"")));
        let mut s = Study::default();
        let a = inputs_hash(&s);
        s.lesion2d.steps_per_cycle += 1;
        assert_ne!(a, inputs_hash(&s));
    }

    fn fnv(bytes: &[u8]) -> u64 {
        bytes.iter().fold(14695981039346656037u64, |h, &b| {
            (h ^ u64::from(b)).wrapping_mul(1099511628211)
        })
    }

    /// Hyperaemia divides exactly the coronary Windkessel resistances.
    #[test]
    fn hyperaemia_divides_the_coronary_resistances() {
        let rest = study_network(0.5, SeverityKind::Area, 1.0, 2e-3, 0.25e-3);
        let hyp = study_network(0.5, SeverityKind::Area, 4.0, 2e-3, 0.25e-3);
        let mut seen = 0;
        for (a, b) in rest.vessels.iter().zip(&hyp.vessels) {
            match (&a.outlet, &b.outlet) {
                (
                    Some(Outlet::Windkessel3 { r1, r2, c, .. }),
                    Some(Outlet::Windkessel3 {
                        r1: h1,
                        r2: h2,
                        c: hc,
                        ..
                    }),
                ) => {
                    assert_eq!(*h1, r1 / 4.0);
                    assert_eq!(*h2, r2 / 4.0);
                    assert_eq!(c, hc);
                    seen += 1;
                }
                (x, y) => assert_eq!(x, y),
            }
        }
        assert_eq!(seen, 3);
    }
}
