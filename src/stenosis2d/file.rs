//! The `local2d` case file (TOML, file units): serde input structs with documented defaults,
//! converted at the edge into a validated [`LesionSpec`] (SI) by [`CaseFile::validate`].
//!
//! Every key is optional; a missing key takes the default written next to it. Units are in the
//! key names (`radius_mm`, `flow_ml_s`, …) and lengths are in vessel diameters (`upstream_d`);
//! the conversion checks what only the file has (names, the file's units, the CSV files it
//! refers to), then the spec checks the rest, and the error names the file's key.

use super::geometry::{GeometryError, LesionShape, SeverityKind, Vessel};
use super::mesh::{GradedSpec, MeshSpec, UniformSpec};
use super::rheology::Rheology;
use super::solver::NewtonParams;
use super::spec::{Flow, InletSpec, LesionSpec, SpecError};
use super::waveform::Waveform;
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
    /// What the severity of `irregular` grades: `envelope` (the seed's: the ripple under the
    /// cosine envelope of that severity; default) or `mla` (the envelope made shallower so
    /// that the minimal lumen equals the smooth lesion's of that severity).
    pub irregularity_reference: IrregularityReference,
    /// CSV of the `table` shape: columns z [mm], R [mm], z increasing (path relative to the
    /// case file). Replaces the vessel lengths and radius.
    pub profile_csv: Option<PathBuf>,
}

/// What an irregular lesion's severity grades.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum IrregularityReference {
    /// The cosine envelope of that severity, the ripple under it (the seed's).
    #[default]
    Envelope,
    /// The minimal lumen: the smooth lesion's of that severity.
    Mla,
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
            irregularity_reference: IrregularityReference::Envelope,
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

/// `[mesh]`: the graded layout by default (every key optional, see [`GradedSpec`]); `level`
/// selects the uniform reference layout instead (see [`UniformSpec::level`]).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MeshInput {
    /// Uniform reference layout at this level 0–6 (default: the graded layout).
    pub level: Option<u32>,
    /// Uniform layout: override of the axial cells per diameter of the refined zone.
    pub cells_per_d: Option<u32>,
    /// Override of the radial cells (either layout).
    pub radial_cells: Option<u32>,
    /// Graded: multiplies every cell count (default 1).
    pub refinement: Option<f64>,
    /// Graded: axial cells per diameter over the lesion (default 40).
    pub lesion_cells_per_d: Option<f64>,
    /// Graded: wall vertices per ripple wavelength, ≥ 8 (default 32).
    pub wall_points_per_ripple: Option<f64>,
    /// Graded: axial cells per diameter at least in the jet zone (default 3).
    pub jet_cells_per_d: Option<f64>,
    /// Graded: jet zone length past the lesion, in diameters (default 10).
    pub jet_d: Option<f64>,
    /// Graded: largest axial cell, in diameters (default 1).
    pub max_cell_d: Option<f64>,
    /// Graded: growth ratio of neighbouring axial cells (default 1.12).
    pub growth: Option<f64>,
    /// Wall clustering β of the radial map, in [0, 3] (either layout; default 1).
    pub wall_clustering: Option<f64>,
}

impl MeshInput {
    /// The mesh spec these keys describe; a key of the other layout is an error naming it.
    pub fn spec(&self) -> Result<MeshSpec, CaseError> {
        if let Some(level) = self.level {
            if level > 6 {
                return Err(field("mesh.level", "in 0..=6", level));
            }
            let graded_keys = [
                ("mesh.refinement", self.refinement.is_some()),
                ("mesh.lesion_cells_per_d", self.lesion_cells_per_d.is_some()),
                (
                    "mesh.wall_points_per_ripple",
                    self.wall_points_per_ripple.is_some(),
                ),
                ("mesh.jet_cells_per_d", self.jet_cells_per_d.is_some()),
                ("mesh.jet_d", self.jet_d.is_some()),
                ("mesh.max_cell_d", self.max_cell_d.is_some()),
                ("mesh.growth", self.growth.is_some()),
            ];
            if let Some((name, _)) = graded_keys.iter().find(|k| k.1) {
                return Err(field(
                    name,
                    "absent with mesh.level (graded layout only)",
                    "set",
                ));
            }
            let mut u = UniformSpec::level(level);
            if let Some(c) = self.cells_per_d {
                u.cells_per_d = c;
            }
            if let Some(c) = self.radial_cells {
                u.radial_cells = c;
            }
            if let Some(b) = self.wall_clustering {
                u.wall_clustering = b;
            }
            return Ok(MeshSpec::Uniform(u));
        }
        if self.cells_per_d.is_some() {
            return Err(field(
                "mesh.cells_per_d",
                "absent without mesh.level (uniform layout only; graded: lesion_cells_per_d)",
                "set",
            ));
        }
        let mut g = GradedSpec::default();
        let set = |v: &mut f64, o: Option<f64>| {
            if let Some(x) = o {
                *v = x;
            }
        };
        set(&mut g.refinement, self.refinement);
        set(&mut g.lesion_cells_per_d, self.lesion_cells_per_d);
        set(&mut g.wall_points_per_ripple, self.wall_points_per_ripple);
        set(&mut g.jet_cells_per_d, self.jet_cells_per_d);
        set(&mut g.jet_d, self.jet_d);
        set(&mut g.max_cell_d, self.max_cell_d);
        set(&mut g.growth, self.growth);
        set(&mut g.wall_clustering, self.wall_clustering);
        if let Some(c) = self.radial_cells {
            g.radial_cells = c;
        }
        Ok(MeshSpec::Graded(g))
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
    /// Pulsatile steps: Newton tolerance on the relative velocity update (default
    /// [`NewtonParams::default`]'s `step_tol`).
    pub step_tol: f64,
    /// Backflow stabilisation β at the outlet (default 1).
    pub backflow_beta: f64,
    /// Threads of the sparse LU and of the element assembly, ≥ 1 (default 1).
    pub threads: u32,
    /// Pulsatile steps factorise the Jacobian in single precision (default true; see
    /// [`NewtonParams::single_precision_steps`]).
    pub single_precision_steps: bool,
}

impl Default for SolverInput {
    fn default() -> Self {
        SolverInput {
            tol: 1e-9,
            max_iter: 25,
            step_tol: NewtonParams::default().step_tol,
            backflow_beta: 1.0,
            threads: 1,
            single_precision_steps: NewtonParams::default().single_precision_steps,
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
    /// The radius table of a `table` lesion.
    #[error("lesion geometry: {0}")]
    Geometry(#[from] GeometryError),
    /// Waveform CSV.
    #[error("waveform {path}: {what}")]
    Waveform {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        what: String,
    },
    /// The converted case breaks a constraint of the spec.
    #[error(transparent)]
    Spec(#[from] SpecError),
}

fn field(field: &str, constraint: &'static str, value: impl ToString) -> CaseError {
    CaseError::Field {
        field: field.into(),
        constraint,
        value: value.to_string(),
    }
}

/// A validated case file: the inputs and the case in SI (its runner is in [`super::case`]).
#[derive(Debug, Clone)]
pub struct Case {
    /// The inputs with every default filled in (echoed in summary.json).
    pub input: CaseFile,
    /// The case in SI.
    pub spec: LesionSpec,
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

    /// The resolved rheology: the named canonical model with the overrides applied (its
    /// parameter ranges are checked with the rest of the [`LesionSpec`]).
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
        Ok(r)
    }

    /// Validates every field and converts to SI. `base`: folder for relative CSV paths.
    pub fn validate(mut self, base: &Path) -> Result<Case, CaseError> {
        let vessel = self.vessel_si(base)?;
        let rheology = self.rheology()?;
        let density = self.blood.density.unwrap_or(1060.0);
        let f = &self.flow;
        let flow = match f.mode {
            FlowMode::Steady => {
                if !(f.flow_ml_s > 0.0 && f.flow_ml_s.is_finite()) {
                    return Err(field("flow.flow_ml_s", "positive", f.flow_ml_s));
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
                Flow::Waveform(read_waveform(&base.join(p))?)
            }
        };
        let inlet = match f.inlet_profile {
            ProfileName::Parabolic => InletSpec::Parabolic,
            ProfileName::Womersley => InletSpec::Womersley {
                harmonics: f.harmonics,
            },
        };
        let mesh = self.mesh.spec()?;
        let s = &self.solver;
        let spec = LesionSpec {
            vessel,
            rheology,
            density,
            flow,
            inlet,
            cycles: f.cycles,
            steps_per_cycle: f.steps_per_cycle,
            mesh,
            newton: NewtonParams {
                tol: s.tol,
                max_iter: s.max_iter,
                step_tol: s.step_tol,
                single_precision_steps: s.single_precision_steps,
                ..NewtonParams::default()
            },
            backflow_beta: s.backflow_beta,
            threads: s.threads,
            probe_d: self.output.probe_d,
            vtk: self.output.vtk,
        };
        spec.validate()?;
        // the echo in summary.json shows the values used
        self.blood.density = Some(density);
        self.blood.rheology = Some(rheology.name().to_string());
        Ok(Case { input: self, spec })
    }

    /// The vessel in SI: `[vessel]` lengths are in diameters, the `[lesion]` outline a shape or
    /// a radius table (mm, relative to `base`). Checks the file's own keys; the rest is
    /// [`Vessel::validate`]'s, with the spec.
    fn vessel_si(&self, base: &Path) -> Result<Vessel, CaseError> {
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
        if l.shape != ShapeName::Table {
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
        if l.shape != ShapeName::Irregular
            && l.irregularity_reference != IrregularityReference::Envelope
        {
            return Err(field(
                "lesion.irregularity_reference",
                "\"mla\" only with shape = \"irregular\"",
                "\"mla\"",
            ));
        }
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
        Ok(match l.irregularity_reference {
            IrregularityReference::Envelope => vessel,
            IrregularityReference::Mla => {
                vessel.validate()?;
                vessel.with_smooth_minimal_lumen()
            }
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

#[cfg(test)]
mod tests;
