//! The `local2d` case file (TOML): serde input structs with documented defaults, validated once
//! into the model types, and the runner that solves a case and fills a [`Summary`].
//!
//! Every key is optional; a missing key takes the default written next to it. Units are in the
//! key names (`radius_mm`, `flow_ml_s`, …); everything is converted to SI here.

use super::assembly::Physics;
use super::geometry::{GeometryError, LesionShape, SeverityKind, Vessel};
use super::mesh::{Mesh, MeshError, MeshSpec};
use super::model::{InletProfile, LesionModel, LesionState};
use super::rheology::{Rheology, RheologyError};
use super::solver::{LesionSolver, NewtonParams, SolveError};
use super::summary::{Summary, TimeSample};
use super::waveform::Waveform;
use super::womersley::Womersley;
use crate::units::{ML_M3, MM_M};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// `[vessel]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VesselInput {
    /// R0 [mm] (default 1.5).
    pub radius_mm: f64,
    /// Outlet radius of a linearly tapered vessel [mm] (default: = radius_mm, no taper).
    pub outlet_radius_mm: Option<f64>,
    /// Straight length before the lesion, in diameters (default 5).
    pub upstream_d: f64,
    /// Lesion length Ls / D (default 2).
    pub lesion_length_d: f64,
    /// Straight length after the lesion, in diameters (default 15).
    pub downstream_d: f64,
}

impl Default for VesselInput {
    fn default() -> Self {
        VesselInput {
            radius_mm: 1.5,
            outlet_radius_mm: None,
            upstream_d: 5.0,
            lesion_length_d: 2.0,
            downstream_d: 15.0,
        }
    }
}

/// `[lesion]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LesionInput {
    /// Severity S in (0, 1). Omitted together with `severity_kind`: 0.5 by area.
    pub severity: Option<f64>,
    /// `area` or `diameter`: required whenever `severity` is given (40 % by area is 22.5 % by
    /// diameter, so a bare number is ambiguous); echoed in summary.json.
    pub severity_kind: Option<SeverityKind>,
    /// `cosine`, `irregular` or `table` (default `cosine`).
    pub shape: ShapeName,
    /// Ripple amplitude ε / R0 of `irregular` (default 0.05).
    pub irregularity_amplitude: f64,
    /// Ripples N over the lesion of `irregular` (default 6).
    pub irregularity_ripples: u32,
    /// CSV of the `table` shape: columns z [mm], R [mm], z increasing (path relative to the
    /// case file). Replaces the vessel lengths and radius.
    pub profile_csv: Option<PathBuf>,
}

/// Lesion shape names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ShapeName {
    /// Smooth cosine.
    Cosine,
    /// Cosine with ripples.
    Irregular,
    /// Tabulated R(z).
    Table,
}

impl Default for LesionInput {
    fn default() -> Self {
        LesionInput {
            severity: None,
            severity_kind: None,
            shape: ShapeName::Cosine,
            irregularity_amplitude: 0.05,
            irregularity_ripples: 6,
            profile_csv: None,
        }
    }
}

/// `[blood]`: the model name plus optional parameter overrides (SI). A parameter that the
/// chosen model does not have is an error.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BloodInput {
    /// `newtonian` | `power-law` | `carreau-yasuda` | `casson` (default `newtonian`).
    pub rheology: Option<String>,
    /// Density [kg/m³] (default 1060).
    pub density: Option<f64>,
    /// Newtonian μ [Pa·s].
    pub mu: Option<f64>,
    /// Power law k [Pa·sⁿ].
    pub k: Option<f64>,
    /// Power law / Carreau–Yasuda n.
    pub n: Option<f64>,
    /// Clip μ_min [Pa·s] (power law, Casson).
    pub mu_min: Option<f64>,
    /// Clip μ_max [Pa·s] (power law, Casson).
    pub mu_max: Option<f64>,
    /// Carreau–Yasuda μ0 [Pa·s].
    pub mu0: Option<f64>,
    /// Carreau–Yasuda μ∞ [Pa·s].
    pub mu_inf: Option<f64>,
    /// Carreau–Yasuda λ [s].
    pub lambda: Option<f64>,
    /// Carreau–Yasuda a.
    pub a: Option<f64>,
    /// Casson τy [Pa].
    pub tau_y: Option<f64>,
    /// Casson μp [Pa·s].
    pub mu_p: Option<f64>,
    /// Casson Papanastasiou m [s] (0 = clipped reference form).
    pub papanastasiou_m: Option<f64>,
}

/// `[flow]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FlowInput {
    /// `steady` or `waveform` (default `steady`).
    pub mode: FlowMode,
    /// Steady flow rate [ml/s] (default 2.0).
    pub flow_ml_s: f64,
    /// `parabolic` or `womersley` (default `parabolic`; `womersley` needs `waveform` and uses
    /// the high-shear viscosity of the rheology, μ∞ / μp / μ at 100 1/s for the power law).
    pub inlet_profile: ProfileName,
    /// Steady outlet pressure [Pa] (default 0).
    pub outlet_pressure_pa: f64,
    /// Waveform CSV: columns t [s], Q [m³/s], P_out [Pa], one period, t increasing from 0
    /// (path relative to the case file).
    pub waveform_csv: Option<PathBuf>,
    /// Cycles to run; the summary reports the last (default 2).
    pub cycles: u32,
    /// Time steps per cycle (default 200).
    pub steps_per_cycle: u32,
    /// Harmonics of the Womersley inlet (default 16).
    pub harmonics: u32,
}

/// Flow modes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FlowMode {
    /// Steady flow.
    Steady,
    /// Periodic waveform from CSV.
    Waveform,
}

/// Inlet profile names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ProfileName {
    /// Poiseuille.
    Parabolic,
    /// Womersley.
    Womersley,
}

impl Default for FlowInput {
    fn default() -> Self {
        FlowInput {
            mode: FlowMode::Steady,
            flow_ml_s: 2.0,
            inlet_profile: ProfileName::Parabolic,
            outlet_pressure_pa: 0.0,
            waveform_csv: None,
            cycles: 2,
            steps_per_cycle: 200,
            harmonics: 16,
        }
    }
}

/// `[mesh]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MeshInput {
    /// Resolution level 0–6 (default 2; see [`MeshSpec::level`]).
    pub level: u32,
    /// Override of the axial cells per diameter.
    pub cells_per_d: Option<u32>,
    /// Override of the radial cells.
    pub radial_cells: Option<u32>,
}

impl Default for MeshInput {
    fn default() -> Self {
        MeshInput {
            level: 2,
            cells_per_d: None,
            radial_cells: None,
        }
    }
}

/// `[solver]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SolverInput {
    /// Newton tolerance on the relative velocity update (default 1e-9).
    pub tol: f64,
    /// Newton iterations per solve (default 25).
    pub max_iter: u32,
    /// Backflow stabilisation β at the outlet (default 1).
    pub backflow_beta: f64,
    /// Threads of the sparse LU (default 1: on the shared 2-core machine the sequential
    /// factorisation measured faster than the 2-thread one).
    pub threads: u32,
}

impl Default for SolverInput {
    fn default() -> Self {
        SolverInput {
            tol: 1e-9,
            max_iter: 25,
            backflow_beta: 1.0,
            threads: 1,
        }
    }
}

/// `[output]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputInput {
    /// Distal probe: the section this many diameters past the lesion centre (default 10,
    /// past the recirculation of coronary lesions up to 75 % area at Re ≲ 400), clamped into
    /// the vessel; the probe pressure is area-averaged over that section.
    pub probe_d: f64,
    /// Write `solution.vtu` (default true).
    pub vtk: bool,
}

impl Default for OutputInput {
    fn default() -> Self {
        OutputInput {
            probe_d: 10.0,
            vtk: true,
        }
    }
}

/// The whole case file.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CaseFile {
    /// `[vessel]`.
    pub vessel: VesselInput,
    /// `[lesion]`.
    pub lesion: LesionInput,
    /// `[blood]`.
    pub blood: BloodInput,
    /// `[flow]`.
    pub flow: FlowInput,
    /// `[mesh]`.
    pub mesh: MeshInput,
    /// `[solver]`.
    pub solver: SolverInput,
    /// `[output]`.
    pub output: OutputInput,
}

/// The flow of a validated case.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum Flow {
    /// Steady: Q [m³/s], P_out [Pa].
    Steady {
        /// Flow [m³/s].
        q: f64,
        /// Outlet pressure [Pa].
        p_out: f64,
    },
    /// Periodic waveform.
    Waveform(Waveform),
}

/// A validated case, SI.
#[derive(Debug, Clone)]
pub struct Case {
    /// The inputs with every default filled in (echoed in summary.json).
    pub input: CaseFile,
    /// Geometry.
    pub vessel: Vessel,
    /// Blood model.
    pub rheology: Rheology,
    /// Density [kg/m³].
    pub density: f64,
    /// Flow.
    pub flow: Flow,
    /// Mesh resolution.
    pub mesh: MeshSpec,
    /// Newton controls.
    pub newton: NewtonParams,
}

/// Why a case file cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum CaseError {
    /// Reading a file failed.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// TOML syntax or an unknown key / value.
    #[error("case file: {0}")]
    Toml(String),
    /// A field is outside its range.
    #[error("{field} must be {constraint}, got {value}")]
    Field {
        /// The field (`section.key`).
        field: String,
        /// The constraint.
        constraint: &'static str,
        /// The value.
        value: String,
    },
    /// Geometry.
    #[error("lesion geometry: {0}")]
    Geometry(#[from] GeometryError),
    /// Rheology.
    #[error(transparent)]
    Rheology(#[from] RheologyError),
    /// Mesh.
    #[error(transparent)]
    Mesh(#[from] MeshError),
    /// Waveform CSV.
    #[error("waveform {path}: {what}")]
    Waveform {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        what: String,
    },
}

fn field(field: &str, constraint: &'static str, value: impl ToString) -> CaseError {
    CaseError::Field {
        field: field.into(),
        constraint,
        value: value.to_string(),
    }
}

impl CaseFile {
    /// Parses TOML text.
    pub fn parse(text: &str) -> Result<CaseFile, CaseError> {
        toml::from_str(text).map_err(|e| CaseError::Toml(e.message().to_string()))
    }

    /// Reads and validates a case file; relative CSV paths are resolved against its folder.
    pub fn load(path: &Path) -> Result<Case, CaseError> {
        let text = std::fs::read_to_string(path).map_err(|source| CaseError::Io {
            path: path.into(),
            source,
        })?;
        let base = path.parent().unwrap_or(Path::new("."));
        CaseFile::parse(&text)?.validate(base)
    }

    /// The resolved rheology: the named canonical model with the overrides applied.
    pub fn rheology(&self) -> Result<Rheology, CaseError> {
        let b = &self.blood;
        let name = b.rheology.as_deref().unwrap_or("newtonian");
        let mut r = Rheology::by_name(name).ok_or_else(|| {
            field(
                "blood.rheology",
                "one of newtonian, power-law, carreau-yasuda, casson",
                name,
            )
        })?;
        let mut used = Vec::new();
        let mut set = |slot: &mut f64, v: Option<f64>, key: &'static str| {
            if let Some(v) = v {
                *slot = v;
                used.push(key);
            }
        };
        match &mut r {
            Rheology::Newtonian { mu } => set(mu, b.mu, "mu"),
            Rheology::PowerLaw {
                k,
                n,
                mu_min,
                mu_max,
            } => {
                set(k, b.k, "k");
                set(n, b.n, "n");
                set(mu_min, b.mu_min, "mu_min");
                set(mu_max, b.mu_max, "mu_max");
            }
            Rheology::CarreauYasuda {
                mu0,
                mu_inf,
                lambda,
                n,
                a,
            } => {
                set(mu0, b.mu0, "mu0");
                set(mu_inf, b.mu_inf, "mu_inf");
                set(lambda, b.lambda, "lambda");
                set(n, b.n, "n");
                set(a, b.a, "a");
            }
            Rheology::Casson {
                tau_y,
                mu_p,
                mu_min,
                mu_max,
                papanastasiou_m,
            } => {
                set(tau_y, b.tau_y, "tau_y");
                set(mu_p, b.mu_p, "mu_p");
                set(mu_min, b.mu_min, "mu_min");
                set(mu_max, b.mu_max, "mu_max");
                set(papanastasiou_m, b.papanastasiou_m, "papanastasiou_m");
            }
        }
        let given = [
            ("mu", b.mu),
            ("k", b.k),
            ("n", b.n),
            ("mu_min", b.mu_min),
            ("mu_max", b.mu_max),
            ("mu0", b.mu0),
            ("mu_inf", b.mu_inf),
            ("lambda", b.lambda),
            ("a", b.a),
            ("tau_y", b.tau_y),
            ("mu_p", b.mu_p),
            ("papanastasiou_m", b.papanastasiou_m),
        ];
        if let Some((key, _)) = given.iter().find(|(k, v)| v.is_some() && !used.contains(k)) {
            return Err(CaseError::Field {
                field: format!("blood.{key}"),
                constraint: "a parameter of the chosen rheology",
                value: name.to_string(),
            });
        }
        r.validate()?;
        Ok(r)
    }

    /// Validates every field and converts to SI. `base`: folder for relative CSV paths.
    pub fn validate(mut self, base: &Path) -> Result<Case, CaseError> {
        let v = &self.vessel;
        let l = &self.lesion;
        let r0 = v.radius_mm * MM_M;
        let d = 2.0 * r0;
        let shape = match l.shape {
            ShapeName::Cosine => LesionShape::Cosine,
            ShapeName::Irregular => LesionShape::Irregular {
                amplitude: l.irregularity_amplitude,
                ripples: l.irregularity_ripples,
            },
            ShapeName::Table => {
                let p = l.profile_csv.as_ref().ok_or_else(|| {
                    field(
                        "lesion.profile_csv",
                        "given for shape = \"table\"",
                        "nothing",
                    )
                })?;
                let path = base.join(p);
                let text = std::fs::read_to_string(&path).map_err(|source| CaseError::Io {
                    path: path.clone(),
                    source,
                })?;
                let rows = Vessel::parse_table(&text)?;
                LesionShape::Table(
                    rows.into_iter()
                        .map(|(z, r)| (z * MM_M, r * MM_M))
                        .collect(),
                )
            }
        };
        if l.shape != ShapeName::Table && l.profile_csv.is_some() {
            return Err(field(
                "lesion.profile_csv",
                "only given with shape = \"table\"",
                "a path",
            ));
        }
        let (severity, severity_kind) = match (l.severity, l.severity_kind) {
            (Some(s), Some(k)) => (s, k),
            (None, k) => (0.5, k.unwrap_or(SeverityKind::Area)),
            (Some(s), None) => {
                return Err(field(
                    "lesion.severity_kind",
                    "given with lesion.severity: \"area\" or \"diameter\"",
                    format!("nothing (severity = {s})"),
                ))
            }
        };
        let vessel = Vessel {
            radius: r0,
            outlet_radius: v.outlet_radius_mm.unwrap_or(v.radius_mm) * MM_M,
            upstream: v.upstream_d * d,
            lesion_length: v.lesion_length_d * d,
            downstream: v.downstream_d * d,
            severity,
            severity_kind,
            shape,
        };
        if let LesionShape::Table(_) = vessel.shape {
        } else {
            for (name, val) in [
                ("vessel.upstream_d", v.upstream_d),
                ("vessel.downstream_d", v.downstream_d),
            ] {
                if !(val >= 0.0 && val.is_finite()) {
                    return Err(field(name, "≥ 0", val));
                }
            }
            for (name, val) in [
                ("vessel.radius_mm", v.radius_mm),
                ("vessel.lesion_length_d", v.lesion_length_d),
            ] {
                if !(val > 0.0 && val.is_finite()) {
                    return Err(field(name, "positive", val));
                }
            }
            if !(severity > 0.0 && severity < 1.0) {
                return Err(field("lesion.severity", "in (0, 1) exclusive", severity));
            }
        }
        vessel.validate()?;
        let rheology = self.rheology()?;
        let density = self.blood.density.unwrap_or(1060.0);
        if !(density > 0.0 && density.is_finite()) {
            return Err(field("blood.density", "positive", density));
        }
        self.blood.density = Some(density);
        self.blood.rheology = Some(rheology.name().to_string());
        let f = &self.flow;
        let flow = match f.mode {
            FlowMode::Steady => {
                if !(f.flow_ml_s > 0.0 && f.flow_ml_s.is_finite()) {
                    return Err(field("flow.flow_ml_s", "positive", f.flow_ml_s));
                }
                if f.inlet_profile == ProfileName::Womersley {
                    return Err(field(
                        "flow.inlet_profile",
                        "\"parabolic\" for steady flow (womersley needs mode = \"waveform\")",
                        "womersley",
                    ));
                }
                Flow::Steady {
                    q: f.flow_ml_s * ML_M3,
                    p_out: f.outlet_pressure_pa,
                }
            }
            FlowMode::Waveform => {
                let p = f.waveform_csv.as_ref().ok_or_else(|| {
                    field(
                        "flow.waveform_csv",
                        "given for mode = \"waveform\"",
                        "nothing",
                    )
                })?;
                let path = base.join(p);
                Flow::Waveform(read_waveform(&path)?)
            }
        };
        if f.cycles < 1 {
            return Err(field("flow.cycles", "≥ 1", f.cycles));
        }
        if f.steps_per_cycle < 8 {
            return Err(field("flow.steps_per_cycle", "≥ 8", f.steps_per_cycle));
        }
        if f.mode == FlowMode::Waveform
            && f.inlet_profile == ProfileName::Womersley
            && f.harmonics < 1
        {
            return Err(field("flow.harmonics", "≥ 1", f.harmonics));
        }
        let mut mesh = MeshSpec::level(self.mesh.level);
        if self.mesh.level > 6 {
            return Err(field("mesh.level", "in 0..=6", self.mesh.level));
        }
        if let Some(c) = self.mesh.cells_per_d {
            mesh.cells_per_d = c;
        }
        if let Some(c) = self.mesh.radial_cells {
            mesh.radial_cells = c;
        }
        mesh.validate()?;
        let s = &self.solver;
        if !(s.tol > 0.0 && s.tol < 1e-2) {
            return Err(field("solver.tol", "in (0, 1e-2)", s.tol));
        }
        if s.max_iter < 1 {
            return Err(field("solver.max_iter", "≥ 1", s.max_iter));
        }
        if !(s.backflow_beta >= 0.0 && s.backflow_beta <= 10.0) {
            return Err(field("solver.backflow_beta", "in [0, 10]", s.backflow_beta));
        }
        if s.threads < 1 {
            return Err(field("solver.threads", "≥ 1", s.threads));
        }
        if !self.output.probe_d.is_finite() {
            return Err(field("output.probe_d", "finite", self.output.probe_d));
        }
        let newton = NewtonParams {
            tol: s.tol,
            max_iter: s.max_iter,
            ..NewtonParams::default()
        };
        Ok(Case {
            input: self,
            vessel,
            rheology,
            density,
            flow,
            mesh,
            newton,
        })
    }
}

/// Reads a waveform CSV (t [s], Q [m³/s], P_out [Pa]; a header line is skipped).
pub fn read_waveform(path: &Path) -> Result<Waveform, CaseError> {
    let text = std::fs::read_to_string(path).map_err(|source| CaseError::Io {
        path: path.into(),
        source,
    })?;
    Waveform::parse_csv(&text).map_err(|e| CaseError::Waveform {
        path: path.into(),
        what: e.to_string(),
    })
}

/// Result of a case run.
#[derive(Debug, Clone)]
pub struct CaseResult {
    /// Summary.
    pub summary: Summary,
    /// The model (mesh etc.) for output.
    pub model: LesionModel,
    /// The final state.
    pub state: LesionState,
    /// Time series of the last cycle (pulsatile).
    pub series: Vec<TimeSample>,
}

impl Case {
    /// Builds the discrete model at resolution `spec`.
    pub fn model(&self, spec: &MeshSpec) -> Result<LesionModel, CaseError> {
        let mesh = Mesh::build(&self.vessel, spec)?;
        let phys = Physics {
            density: self.density,
            rheology: self.rheology,
            backflow_beta: self.input.solver.backflow_beta,
        };
        let r_in = self.vessel.wall_radius(0.0);
        let inlet = match (&self.flow, self.input.flow.inlet_profile) {
            (Flow::Waveform(w), ProfileName::Womersley) => {
                let m = 512;
                let q: Vec<f64> = (0..m)
                    .map(|k| w.at(w.period * k as f64 / m as f64).0)
                    .collect();
                InletProfile::Womersley(Box::new(Womersley::from_samples(
                    r_in,
                    self.density,
                    self.rheology.mu_reference(),
                    w.period,
                    &q,
                    self.input.flow.harmonics as usize,
                )))
            }
            _ => InletProfile::Parabolic,
        };
        let probe_z =
            self.vessel.lesion_centre() + self.input.output.probe_d * self.vessel.diameter();
        Ok(LesionModel::new(
            self.vessel.clone(),
            mesh,
            phys,
            inlet,
            probe_z,
        ))
    }

    /// Solves the case at its mesh resolution.
    pub fn run(&self) -> Result<CaseResult, RunError> {
        self.run_at(&self.mesh)
    }

    /// Solves the case at resolution `spec`.
    pub fn run_at(&self, spec: &MeshSpec) -> Result<CaseResult, RunError> {
        let t0 = std::time::Instant::now();
        let model = self.model(spec)?;
        let par = if self.input.solver.threads > 1 {
            faer::Par::rayon(self.input.solver.threads as usize)
        } else {
            faer::Par::Seq
        };
        let d = self.vessel.diameter();
        let zc = self.vessel.lesion_centre();
        let (q_mean, dt) = match &self.flow {
            Flow::Steady { q, .. } => (*q, 0.0),
            Flow::Waveform(w) => (
                w.q.iter().sum::<f64>() / w.q.len() as f64,
                w.period / self.input.flow.steps_per_cycle as f64,
            ),
        };
        let mut solver = LesionSolver::new(&model, dt, self.newton, par)?;
        let (q0, p0) = match &self.flow {
            Flow::Steady { q, p_out } => (*q, *p_out),
            Flow::Waveform(w) => w.at(0.0),
        };
        let (mut state, stats) = solver.solve_steady(&model, q0, p0, 0.0)?;
        let mut iterations = stats.iterations as u64;
        let mut factorizations = stats.factorizations as u64;
        let mut ddp_dq = solver.ddp_dq(&model);
        let mut series = Vec::new();
        let mut wss_max_cycle: f64 = 0.0;
        let mut peak_separation = (None, None);
        if let Flow::Waveform(w) = &self.flow {
            let n = self.input.flow.steps_per_cycle as u64;
            let total = n * self.input.flow.cycles as u64;
            // Separation and reattachment are reported at the last cycle's peak inflow.
            let k_peak = (total - n + 1..=total)
                .max_by(|a, b| w.at(*a as f64 * dt).0.total_cmp(&w.at(*b as f64 * dt).0));
            for k in 1..=total {
                let t = k as f64 * dt;
                let (q, p) = w.at(t);
                let rep = solver.step(&model, &mut state, q, p)?;
                if Some(k) == k_peak {
                    peak_separation = model.separation(&state.x);
                }
                iterations += rep.stats.iterations as u64;
                factorizations += rep.stats.factorizations as u64;
                ddp_dq = rep.ddp_dq;
                if k > total - n {
                    let o = rep.outputs;
                    wss_max_cycle = wss_max_cycle.max(o.wss_max);
                    series.push(TimeSample {
                        t,
                        q,
                        p_in: o.p_in,
                        p_out: o.p_out,
                        dp: o.dp,
                        p_probe: o.p_probe,
                        wss_max: o.wss_max,
                        iterations: rep.stats.iterations,
                    });
                }
            }
        }
        let out = model.outputs(&state.x);
        let (sep, reat) = if series.is_empty() {
            model.separation(&state.x)
        } else {
            peak_separation
        };
        let mean = |f: fn(&TimeSample) -> f64| {
            if series.is_empty() {
                None
            } else {
                Some(series.iter().map(f).sum::<f64>() / series.len() as f64)
            }
        };
        let kind_delta = self
            .vessel
            .severity_kind
            .radius_reduction(self.vessel.severity);
        let mu_ref = self.rheology.mu_reference();
        let r_in = self.vessel.wall_radius(0.0);
        let u_mean = q_mean / (std::f64::consts::PI * r_in * r_in);
        let summary = Summary {
            dp_pa: out.dp,
            cells: model.mesh.cells(),
            dofs: model.dofs(),
            wall_time_s: t0.elapsed().as_secs_f64(),
            reattachment_z_over_d: reat.map(|z| (z - zc) / d),
            separation_z_over_d: sep.map(|z| (z - zc) / d),
            wss_max_pa: if series.is_empty() {
                out.wss_max
            } else {
                wss_max_cycle
            },
            wss_throat_pa: out.wss_throat,
            p_in_pa: out.p_in,
            p_out_pa: out.p_out,
            p_probe_pa: out.p_probe,
            probe_z_over_d: (model.probe_z - zc) / d,
            u_axis_max_m_s: out.u_axis_max,
            u_max_m_s: out.u_max,
            ddp_dq_pa_s_m3: ddp_dq,
            reynolds: self.density * u_mean * 2.0 * r_in / mu_ref,
            newton_iterations: iterations,
            factorizations,
            severity_kind: self.vessel.severity_kind,
            severity_area: 1.0 - (1.0 - kind_delta).powi(2),
            severity_diameter: kind_delta,
            mesh_min_angle_deg: model.mesh.quality.min_angle_deg,
            dp_mean_pa: mean(|s| s.dp),
            dp_peak_pa: if series.is_empty() {
                None
            } else {
                Some(series.iter().map(|s| s.dp).fold(f64::MIN, f64::max))
            },
            p_in_mean_pa: mean(|s| s.p_in),
            p_out_mean_pa: mean(|s| s.p_out),
            p_probe_mean_pa: mean(|s| s.p_probe),
            inputs: self.input.clone(),
            rheology: self.rheology,
        };
        Ok(CaseResult {
            summary,
            model,
            state,
            series,
        })
    }
}

/// Why a run failed.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// Case set-up.
    #[error(transparent)]
    Case(#[from] CaseError),
    /// The solver.
    #[error(transparent)]
    Solve(#[from] SolveError),
}

impl From<MeshError> for RunError {
    fn from(e: MeshError) -> Self {
        RunError::Case(CaseError::Mesh(e))
    }
}
