//! The ensemble file (`ENSEMBLE.toml` of `hemocosim ensemble`): the model inputs an ensemble may
//! vary ([`Input`], each bound to the study pipeline by a documented name), their
//! distributions or a cohort table, the design, and the study's `[network1d]` and
//! `[lesion2d]` sections for every sample. Validated once; every error names its field.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::distribution::Distribution;
use crate::study::output::{Geometry, Rheology, SeverityKind};
use crate::study::{Lesion2dSettings, Network1dSettings, StudyError, LAD_LESION_LENGTH_MM};

/// A model input an ensemble can vary, by its name in the ensemble file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Input {
    /// `severity`: the lesion's severity as a fraction of the ensemble's `severity_kind`, in
    /// the 1D proximal-LAD stenosis and the 2D lesion.
    Severity,
    /// `lesion_length_mm`: the lesion length [mm], 1D stenosis and 2D lesion alike; the 1D
    /// stenosis is centred in the 15 mm proximal LAD, so at most 15.
    LesionLengthMm,
    /// `reference_radius_mm`: the healthy proximal-LAD radius at the lesion centre [mm]: the 2D
    /// vessel's R0, and the 1D proximal LAD scaled to it (inlet and outlet radii alike).
    ReferenceRadiusMm,
    /// `hyperaemia_factor`: the divisor of the coronary microvascular resistances in
    /// hyperaemia (the hyperaemic response).
    HyperaemiaFactor,
    /// `microvascular_resistance_scale`: multiplies every coronary bed's resistances (R1, R2),
    /// at rest and in hyperaemia.
    MicrovascularResistanceScale,
    /// `viscosity_scale`: multiplies the blood's viscosity: the 1D μ and the 2D apparent
    /// viscosity at every shear rate.
    ViscosityScale,
    /// `systolic_pressure_mmhg`: the systolic aortic pressure of the prescribed inlet
    /// waveform [mmHg]; not below the diastolic.
    SystolicPressureMmhg,
    /// `diastolic_pressure_mmhg`: its diastolic pressure [mmHg].
    DiastolicPressureMmhg,
    /// `heart_rate_bpm`: the heart rate [1/min]: the inlet waveform's period is 60/HR and its
    /// systolic timings scale with √(period / 1 s) (Bazett's rule for the QT interval).
    HeartRateBpm,
    /// `probe_d`: where P_d is taken, in diameters past the lesion centre (the 2D probe).
    ProbeD,
}

/// The study network's heart rate [1/min] (its inlet waveform's period, 1 s); the
/// `heart_rate_bpm` default.
pub const BASE_HEART_RATE_BPM: f64 = 60.0;

impl Input {
    /// Every input, in the order of the documentation and of `samples.csv`.
    pub const ALL: [Input; 10] = [
        Input::Severity,
        Input::LesionLengthMm,
        Input::ReferenceRadiusMm,
        Input::HyperaemiaFactor,
        Input::MicrovascularResistanceScale,
        Input::ViscosityScale,
        Input::SystolicPressureMmhg,
        Input::DiastolicPressureMmhg,
        Input::HeartRateBpm,
        Input::ProbeD,
    ];

    /// The name in ensemble files, cohort tables and `samples.csv`.
    pub fn name(self) -> &'static str {
        match self {
            Input::Severity => "severity",
            Input::LesionLengthMm => "lesion_length_mm",
            Input::ReferenceRadiusMm => "reference_radius_mm",
            Input::HyperaemiaFactor => "hyperaemia_factor",
            Input::MicrovascularResistanceScale => "microvascular_resistance_scale",
            Input::ViscosityScale => "viscosity_scale",
            Input::SystolicPressureMmhg => "systolic_pressure_mmhg",
            Input::DiastolicPressureMmhg => "diastolic_pressure_mmhg",
            Input::HeartRateBpm => "heart_rate_bpm",
            Input::ProbeD => "probe_d",
        }
    }

    /// The input named `name`.
    pub fn by_name(name: &str) -> Option<Input> {
        Input::ALL.into_iter().find(|i| i.name() == name)
    }

    /// The range a value must lie in, (lower, upper, lower bound included). `probe_d` must
    /// also lie inside each sample's 2D vessel, checked per sample.
    pub fn range(self) -> (f64, f64, bool) {
        match self {
            Input::Severity => (0.0, 0.95, false),
            Input::LesionLengthMm => (0.0, 15.0, false),
            Input::ReferenceRadiusMm => (0.5, 3.0, true),
            Input::HyperaemiaFactor => (1.0, 10.0, true),
            Input::MicrovascularResistanceScale => (0.1, 10.0, true),
            Input::ViscosityScale => (0.25, 4.0, true),
            Input::SystolicPressureMmhg => (60.0, 250.0, true),
            Input::DiastolicPressureMmhg => (30.0, 150.0, true),
            Input::HeartRateBpm => (40.0, 180.0, true),
            Input::ProbeD => (0.0, 40.0, false),
        }
    }

    /// The range in words, e.g. `in (0, 0.95]`.
    pub fn range_text(self) -> String {
        let (lo, hi, closed) = self.range();
        format!("in {}{lo}, {hi}]", if closed { "[" } else { "(" })
    }

    /// Whether `v` lies in [`Input::range`].
    pub fn admits(self, v: f64) -> bool {
        let (lo, hi, closed) = self.range();
        v.is_finite() && v <= hi && if closed { v >= lo } else { v > lo }
    }

    /// The value when the ensemble neither varies nor fixes it (None: it must be given).
    pub fn default_value(self) -> Option<f64> {
        let l = Lesion2dSettings::default();
        match self {
            Input::Severity => None,
            Input::LesionLengthMm => Some(LAD_LESION_LENGTH_MM),
            Input::ReferenceRadiusMm => Some(l.radius_mm),
            Input::HyperaemiaFactor => Some(4.0),
            Input::MicrovascularResistanceScale | Input::ViscosityScale => Some(1.0),
            Input::SystolicPressureMmhg => Some(120.0),
            Input::DiastolicPressureMmhg => Some(80.0),
            Input::HeartRateBpm => Some(BASE_HEART_RATE_BPM),
            Input::ProbeD => Some(l.probe_d),
        }
    }
}

/// How the unit design is drawn (`[sampling] method`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Scrambled Sobol points (`samples` of them; a power of two keeps their balance).
    Sobol,
    /// A Latin hypercube of `samples` points.
    Lhs,
    /// The Saltelli design for Sobol indices: `samples` base rows, `samples` (k + 2) runs.
    Saltelli,
}

/// `[sampling]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sampling {
    /// The design.
    pub method: Method,
    /// Points (Sobol, Latin hypercube) or base rows (Saltelli), ≥ 2.
    pub samples: usize,
    /// The seed of the scrambling or the permutation (default 0).
    #[serde(default)]
    pub seed: u64,
    /// Bootstrap resamples of the Sobol indices' intervals, ≥ 10 (default 1000).
    #[serde(default = "default_bootstrap")]
    pub bootstrap: usize,
    /// Confidence level of the intervals, in (0, 1) (default 0.95).
    #[serde(default = "default_confidence")]
    pub confidence: f64,
}

fn default_bootstrap() -> usize {
    1000
}

fn default_confidence() -> f64 {
    0.95
}

/// `[cohort]`: an explicit table of virtual patients instead of distributions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CohortFile {
    /// The CSV file, relative to the ensemble file: a header of input names (and optionally
    /// `id`, the patient's label), then one row per patient.
    pub file: PathBuf,
}

/// An ensemble file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnsembleFile {
    /// What `severity` measures: `area` or `diameter` (required).
    pub severity_kind: SeverityKind,
    /// The blood model of every sample (default `newtonian`).
    #[serde(default = "default_rheology")]
    pub rheology: String,
    /// The lesion surface of every sample: `smooth` (default) or `irregular`.
    #[serde(default = "default_geometry")]
    pub geometry: String,
    /// `[sampling]` (with `[parameters]`; not with `[cohort]`).
    #[serde(default)]
    pub sampling: Option<Sampling>,
    /// `[parameters.<input>]`: the varied inputs and their distributions.
    #[serde(default)]
    pub parameters: BTreeMap<String, Distribution>,
    /// `[fixed]`: inputs held at a value other than their default.
    #[serde(default)]
    pub fixed: BTreeMap<String, f64>,
    /// `[cohort]`.
    #[serde(default)]
    pub cohort: Option<CohortFile>,
    /// The study's `[network1d]` for every sample.
    #[serde(default)]
    pub network1d: Network1dSettings,
    /// The study's `[coupled]`: with `enabled = true` each sample runs two-way through the
    /// co-simulation (`probe_d` is then not an input: P_d is the co-simulation's).
    #[serde(default)]
    pub coupled: crate::study::CoupledSettings,
    /// The study's `[lesion2d]` for every sample (its `radius_mm`, `lesion_length_mm` and
    /// `probe_d` are the inputs' defaults and are overridden per sample).
    #[serde(default)]
    pub lesion2d: Lesion2dSettings,
}

fn default_rheology() -> String {
    Rheology::Newtonian.name().to_owned()
}

fn default_geometry() -> String {
    Geometry::Smooth.name().to_owned()
}

/// Why an ensemble cannot be planned, run or collected.
#[derive(Debug, thiserror::Error)]
pub enum EnsembleError {
    /// TOML syntax, a wrong type or an unknown key.
    #[error("ensemble file: {0}")]
    Toml(String),
    /// A file could not be read or written.
    #[error("{path}: {reason}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        reason: String,
    },
    /// A field breaks its constraint.
    #[error("{field} must be {constraint}, got {value}")]
    Field {
        /// The field, as written in the file.
        field: String,
        /// The constraint.
        constraint: String,
        /// The value given.
        value: String,
    },
    /// A cohort table cell or column is wrong.
    #[error("{file}, line {line}: {reason}")]
    Cohort {
        /// The cohort file.
        file: PathBuf,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        reason: String,
    },
    /// A sample's study set-up is invalid (e.g. its probe outside its vessel).
    #[error("task {task}: {cause}")]
    Sample {
        /// The task id.
        task: String,
        /// The study's error.
        cause: Box<StudyError>,
    },
    /// An output directory holds another ensemble's plan.
    #[error("{dir} holds another ensemble's plan ({reason}); use a new --out directory")]
    OtherPlan {
        /// The directory.
        dir: PathBuf,
        /// What differs.
        reason: String,
    },
    /// Tasks did not finish.
    #[error("{0}")]
    Unfinished(String),
    /// The scheduler refused or failed.
    #[error("slurm: {0}")]
    Scheduler(String),
    /// A figure could not be drawn.
    #[error(transparent)]
    Output(#[from] crate::study::output::StudyOutputError),
}

pub(super) fn field(
    field: impl Into<String>,
    constraint: impl Into<String>,
    value: impl std::fmt::Display,
) -> EnsembleError {
    EnsembleError::Field {
        field: field.into(),
        constraint: constraint.into(),
        value: value.to_string(),
    }
}

/// An ensemble file read and checked: the varied inputs in [`Input::ALL`] order with their
/// distributions, the value of every other input, and the cohort table's path resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct Ensemble {
    /// The file as read.
    pub file: EnsembleFile,
    /// The varied inputs and their distributions ([`Input::ALL`] order).
    pub varied: Vec<(Input, Distribution)>,
    /// Every input's value when it is not varied (None: given by every cohort row).
    pub base: BTreeMap<Input, Option<f64>>,
    /// The cohort table, resolved against the ensemble file's directory.
    pub cohort: Option<PathBuf>,
    /// The rheology.
    pub rheology: Rheology,
    /// The lesion surface.
    pub geometry: Geometry,
}

impl Ensemble {
    /// Parses and checks ensemble TOML `text`; `dir` is the file's directory (for the cohort).
    pub fn parse(text: &str, dir: &Path) -> Result<Ensemble, EnsembleError> {
        let file: EnsembleFile =
            toml::from_str(text).map_err(|e| EnsembleError::Toml(e.to_string().trim().into()))?;
        Ensemble::check(file, dir)
    }

    /// Reads, parses and checks an ensemble file.
    pub fn load(path: &Path) -> Result<Ensemble, EnsembleError> {
        let text = std::fs::read_to_string(path).map_err(|e| EnsembleError::Io {
            path: path.into(),
            reason: e.to_string(),
        })?;
        Ensemble::parse(&text, path.parent().unwrap_or(Path::new(".")))
    }

    fn check(file: EnsembleFile, dir: &Path) -> Result<Ensemble, EnsembleError> {
        let names = || {
            Input::ALL
                .iter()
                .map(|i| i.name())
                .collect::<Vec<_>>()
                .join(", ")
        };
        let input = |section: &str, name: &str| {
            Input::by_name(name).ok_or_else(|| {
                field(
                    format!("{section}.{name}"),
                    format!("a model input ({})", names()),
                    format!("`{name}`"),
                )
            })
        };
        let rheology: Rheology = file.rheology.parse().map_err(|e| {
            field(
                "rheology",
                "newtonian, power-law, carreau-yasuda or casson",
                e,
            )
        })?;
        let geometry: Geometry = file
            .geometry
            .parse()
            .map_err(|e| field("geometry", "smooth or irregular", e))?;
        let mut varied = Vec::new();
        for (name, d) in &file.parameters {
            let i = input("parameters", name)?;
            let prefix = format!("parameters.{name}");
            d.validate(&prefix).map_err(|e| EnsembleError::Field {
                field: e.field,
                constraint: e.constraint,
                value: e.value,
            })?;
            let (lo, hi) = d.support();
            if !(i.admits(lo) && i.admits(hi)) {
                return Err(field(
                    prefix,
                    format!(
                        "a distribution whose values all lie {} (truncate it with min and max)",
                        i.range_text()
                    ),
                    format!("values from {lo} to {hi}"),
                ));
            }
            varied.push((i, d.clone()));
        }
        varied.sort_by_key(|(i, _)| *i);
        let mut base: BTreeMap<Input, Option<f64>> =
            Input::ALL.iter().map(|&i| (i, i.default_value())).collect();
        for (name, &v) in &file.fixed {
            let i = input("fixed", name)?;
            if file.parameters.contains_key(name) {
                return Err(field(
                    format!("fixed.{name}"),
                    "not also in [parameters]",
                    v,
                ));
            }
            if !i.admits(v) {
                return Err(field(format!("fixed.{name}"), i.range_text(), v));
            }
            base.insert(i, Some(v));
        }
        for (i, _) in &varied {
            base.insert(*i, None);
        }
        let cohort = file.cohort.as_ref().map(|c| dir.join(&c.file));
        match (&file.sampling, cohort.is_some(), varied.is_empty()) {
            (_, true, false) => {
                return Err(field(
                    "parameters",
                    "absent with [cohort] (a cohort gives every varied input per row)",
                    varied.len(),
                ))
            }
            (Some(_), true, _) => {
                return Err(field(
                    "sampling",
                    "absent with [cohort]",
                    "a [sampling] table",
                ))
            }
            (None, false, _) => {
                return Err(field(
                    "sampling",
                    "given: an ensemble samples [parameters] or reads a [cohort]",
                    "nothing",
                ))
            }
            (Some(_), false, true) => {
                return Err(field(
                    "parameters",
                    "at least one input with a distribution",
                    "none",
                ))
            }
            _ => {}
        }
        if let Some(s) = &file.sampling {
            if s.samples < 2 {
                return Err(field("sampling.samples", "≥ 2", s.samples));
            }
            if s.bootstrap < 10 {
                return Err(field("sampling.bootstrap", "≥ 10", s.bootstrap));
            }
            if !(s.confidence > 0.0 && s.confidence < 1.0) {
                return Err(field("sampling.confidence", "in (0, 1)", s.confidence));
            }
            let dims = match s.method {
                Method::Saltelli => 2 * varied.len(),
                Method::Sobol | Method::Lhs => varied.len(),
            };
            if s.method != Method::Lhs && dims > super::sampling::MAX_SOBOL_DIM {
                return Err(field(
                    "parameters",
                    format!(
                        "at most {} inputs with method = \"{}\"",
                        super::sampling::MAX_SOBOL_DIM
                            / if s.method == Method::Saltelli { 2 } else { 1 },
                        if s.method == Method::Saltelli {
                            "saltelli"
                        } else {
                            "sobol"
                        }
                    ),
                    varied.len(),
                ));
            }
        }
        if cohort.is_none()
            && base[&Input::Severity].is_none()
            && varied.iter().all(|(i, _)| *i != Input::Severity)
        {
            return Err(field(
                "severity",
                "given in [parameters], [fixed] or the cohort (it has no default)",
                "nothing",
            ));
        }
        if file.coupled.enabled && base[&Input::ProbeD] != Input::ProbeD.default_value() {
            return Err(field(
                "probe_d",
                "not varied or fixed with coupled.enabled (the two-way P_d is the \
                 co-simulation's, at the end of its 2D domain)",
                "an input",
            ));
        }
        check_sections(&file)?;
        Ok(Ensemble {
            varied,
            base,
            cohort,
            rheology,
            geometry,
            file,
        })
    }

    /// The names of the varied inputs, in design-column order.
    pub fn varied_names(&self) -> Vec<String> {
        self.varied
            .iter()
            .map(|(i, _)| i.name().to_owned())
            .collect()
    }
}

/// The study sections must make a valid study alone; the inputs they hold are the ensemble's.
fn check_sections(file: &EnsembleFile) -> Result<(), EnsembleError> {
    let d = Lesion2dSettings::default();
    let l = &file.lesion2d;
    for (key, v, default, input) in [
        (
            "radius_mm",
            l.radius_mm,
            d.radius_mm,
            Input::ReferenceRadiusMm,
        ),
        (
            "lesion_length_mm",
            l.lesion_length_mm,
            d.lesion_length_mm,
            Input::LesionLengthMm,
        ),
        ("probe_d", l.probe_d, d.probe_d, Input::ProbeD),
    ] {
        if v != default {
            return Err(field(
                format!("lesion2d.{key}"),
                format!(
                    "not set: it is the input `{}` ([fixed] or [parameters])",
                    input.name()
                ),
                v,
            ));
        }
    }
    let study = crate::study::Study {
        severities: Some(vec![0.5]),
        severity_kind: Some(file.severity_kind),
        rheologies: vec![file.rheology.clone()],
        geometries: vec![file.geometry.clone()],
        network1d: file.network1d.clone(),
        lesion2d: file.lesion2d.clone(),
        coupled: file.coupled.clone(),
        ..crate::study::Study::default()
    };
    study.validate().map_err(|e| match e {
        StudyError::Field {
            field,
            constraint,
            value,
        } => EnsembleError::Field {
            field,
            constraint,
            value,
        },
        other => EnsembleError::Field {
            field: "lesion2d".into(),
            constraint: "a valid 2D set-up".into(),
            value: other.to_string(),
        },
    })
}
