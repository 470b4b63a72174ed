//! The study's settings (`STUDY.toml`, validated once) and the cases they span.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::output::{Geometry, Rheology, SeverityKind, StudyOutputError};
use crate::clinical::ClinicalError;
use crate::network1d::{SchemeKind, StepError};
use crate::stenosis2d::{
    self, IrregularityReference, LesionShape, LesionSpec, MeshSpec, SolveError, SpecError, Vessel,
};
use crate::units::MM_M;

use super::*;

/// Bumped whenever the runner changes what a saved job means, so old saves are redone.
pub(super) const SAVE_VERSION: u32 = 3;

/// Radius of the `arterial61` proximal LAD at its stenosis centre [mm] (Ø 3.8 → 3.066 mm over
/// 15 mm, centre at 7.5 mm).
pub const LAD_RADIUS_MM: f64 = 0.25 * (3.8 + 3.066);
/// Length of the `arterial61` proximal-LAD stenosis [mm].
pub const LAD_LESION_LENGTH_MM: f64 = 10.0;

/// Default `lesion2d.periodic_tol_mmhg`: 1e-3 mmHg in P_a and P_d moves FFR and iFR by
/// ≈ 1e-5 at P_a ≈ 90 mmHg.
pub const PERIODIC_TOL_MMHG: f64 = 1e-3;

/// The 1D stage's settings (`[network1d]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Network1dSettings {
    /// Target grid spacing Δx of every vessel but the stenosed one [mm], > 0 (default 2: the
    /// lesion's mean inflow within 2.2 % of a 1 mm grid, see docs/study.md).
    pub dx_mm: f64,
    /// Target grid spacing Δx of the stenosed proximal LAD [mm], > 0 (default 0.5: the cosine
    /// lesion needs a fine grid; at 2 mm the mean flow entering the 70 % lesion differs from the
    /// one leaving it by more than its value; 0.5 mm is within 1 % of 0.25 mm, see docs/study.md).
    pub lesion_dx_mm: f64,
    /// Most cardiac cycles, ≥ 2 (default 12).
    pub max_cycles: usize,
    /// Periodic when the largest mid-vessel pressure change between two cycles is below this
    /// [mmHg], > 0 (default 0.05). Not reaching it within `max_cycles` is an error.
    pub tolerance_mmhg: f64,
    /// Samples per cycle of the waveforms handed to the 2D model, ≥ 20 (default 200).
    pub samples_per_cycle: usize,
    /// The 1D scheme (default `box`, the implicit box scheme at its 2 ms step; `lcg` the
    /// seed's explicit scheme, `muscl`).
    pub scheme: SchemeKind,
}

impl Default for Network1dSettings {
    fn default() -> Self {
        Network1dSettings {
            dx_mm: 2.0,
            lesion_dx_mm: 0.5,
            max_cycles: 12,
            tolerance_mmhg: 0.05,
            samples_per_cycle: 200,
            scheme: SchemeKind::Box,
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
    /// What an irregular lesion's severity grades: `envelope` (the seed's cosine envelope,
    /// default) or `mla` (its minimal lumen equals the smooth lesion's).
    pub irregularity_reference: IrregularityReference,
    /// `graded` (the grid-converged resolution of `local2d`, docs/grid-convergence.md; then no
    /// `mesh_level`) or `uniform` (at `mesh_level`). Not given: `uniform` if `mesh_level` is
    /// given, else `graded` one-way and `uniform` level 0 for `--coupled` (see
    /// [`Lesion2dSettings::layout`]).
    pub mesh: Option<crate::cosim::MeshLayout>,
    /// Mesh level 0–6 of the uniform layout (not given: 0).
    pub mesh_level: Option<u32>,
    /// BDF2 steps per cardiac cycle, ≥ 8 (default 100).
    pub steps_per_cycle: u32,
    /// Most cardiac cycles per run, ≥ 2 (default 3); the last is analysed and its change from
    /// the one before is saved.
    pub cycles: u32,
    /// A run stops after its second or a later cycle when that cycle closes: the 2D state at
    /// its end equals the state it started from within this in every pressure unknown [mmHg],
    /// ≥ 0 (0: always `cycles` cycles). The next cycle would repeat it.
    pub periodic_tol_mmhg: f64,
}

impl Lesion2dSettings {
    /// The mesh layout and uniform level the 2D runs use, one-way or `coupled`: as given; not
    /// given, the uniform layout at `mesh_level` if that is given, else the graded layout
    /// one-way and the uniform level 0 coupled (the co-simulation's default: the graded mesh
    /// is not yet fast enough there, docs/grid-convergence.md).
    pub fn layout(&self, coupled: bool) -> (crate::cosim::MeshLayout, u32) {
        use crate::cosim::MeshLayout::{Graded, Uniform};
        let level = self.mesh_level.unwrap_or(0);
        match (self.mesh, self.mesh_level) {
            (Some(m), _) => (m, level),
            (None, Some(_)) => (Uniform, level),
            (None, None) if coupled => (Uniform, 0),
            (None, None) => (Graded, 0),
        }
    }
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
            irregularity_reference: IrregularityReference::Envelope,
            mesh: None,
            mesh_level: None,
            steps_per_cycle: 100,
            cycles: 3,
            periodic_tol_mmhg: PERIODIC_TOL_MMHG,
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
        cause: SpecError,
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

pub(super) fn field_err(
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
pub(super) fn severity_id(s: f64, kind: SeverityKind) -> String {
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
        if let Some(level) = l.mesh_level {
            if level > 6 {
                return Err(field_err("lesion2d.mesh_level", "in 0..=6", level));
            }
            if l.mesh == Some(crate::cosim::MeshLayout::Graded) {
                return Err(field_err(
                    "lesion2d.mesh_level",
                    "not given with lesion2d.mesh = \"graded\"",
                    level,
                ));
            }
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
        if !(l.periodic_tol_mmhg >= 0.0 && l.periodic_tol_mmhg.is_finite()) {
            return Err(field_err(
                "lesion2d.periodic_tol_mmhg",
                "a finite number ≥ 0",
                l.periodic_tol_mmhg,
            ));
        }
        // Every case's 2D set-up must be valid too (geometry of the most severe irregular lesion).
        for c in self.cases()? {
            self.lesion_spec(&c)?;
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
    pub(super) fn lesion_spec(&self, c: &CaseSpec) -> Result<LesionSpec, StudyError> {
        let l = &self.lesion2d;
        let radius = l.radius_mm * MM_M;
        let d = 2.0 * radius;
        let spec = LesionSpec {
            vessel: Vessel {
                radius,
                outlet_radius: radius,
                upstream: l.upstream_d * d,
                // (Ls / D)·D, not always Ls bit for bit: the study's figures are defined with it
                lesion_length: l.lesion_length_mm / (2.0 * l.radius_mm) * d,
                downstream: l.downstream_d * d,
                severity: c.severity,
                severity_kind: c.severity_kind,
                shape: match c.geometry {
                    Geometry::Smooth => LesionShape::Cosine,
                    Geometry::Irregular => LesionShape::Irregular {
                        amplitude: l.irregularity_amplitude,
                        ripples: l.irregularity_ripples,
                    },
                },
            },
            rheology: match c.rheology {
                Rheology::Newtonian => stenosis2d::Rheology::newtonian(),
                Rheology::PowerLaw => stenosis2d::Rheology::power_law(),
                Rheology::CarreauYasuda => stenosis2d::Rheology::carreau_yasuda(),
                Rheology::Casson => stenosis2d::Rheology::casson(),
            },
            density: BLOOD_DENSITY,
            cycles: l.cycles,
            steps_per_cycle: l.steps_per_cycle,
            mesh: match l.layout(false) {
                (crate::cosim::MeshLayout::Uniform, level) => MeshSpec::level(level),
                (crate::cosim::MeshLayout::Graded, _) => MeshSpec::default(),
            },
            probe_d: l.probe_d,
            vtk: false,
            ..LesionSpec::default()
        };
        let mut spec = spec;
        if l.irregularity_reference == IrregularityReference::Mla {
            spec.vessel = spec.vessel.with_smooth_minimal_lumen();
        }
        spec.validate().map_err(|cause| StudyError::Case2d {
            case: c.id(),
            cause,
        })?;
        Ok(spec)
    }
}

/// Blood density of both models [kg/m³] (`arterial61`'s).
pub(super) const BLOOD_DENSITY: f64 = 1060.0;

pub(super) fn parse_names<T: std::str::FromStr<Err = output::UnknownName> + PartialEq>(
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
            .map_err(|e: output::UnknownName| StudyError::Field {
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
