//! The scenario of a coupled run: one TOML file read by the supervisor and both participants.
//!
//! `[network]`, `[lesion]`, `[coupling]`, `[run]` and `[inlet]` live here; `[transport]` (with
//! its zenoh TLS / QUIC keys) in [`transport`], `[sensors]` (the clinical P_a and P_d) in
//! [`sensors`].

mod sensors;
mod transport;

pub use sensors::SensorsInput;

pub use transport::{SecureLink, TransportInput, TransportKind, ZenohTlsInput};

use crate::coupling::{AcceleratorKind, Convergence, CouplingScheme};
use crate::network1d::SchemeKind;
use crate::severity::SeverityKind;
pub use crate::stenosis2d::IrregularityReference;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Why a scenario was refused. Each variant names the field and the broken constraint.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The file could not be read.
    #[error("cannot read the scenario {path}: {source}")]
    Io {
        /// The file.
        path: std::path::PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// TOML syntax, an unknown key or a value of the wrong type.
    #[error("scenario: {0}")]
    Toml(String),
    /// A field is out of range.
    #[error("scenario field {field} must be {constraint}, got {value}")]
    Field {
        /// `section.key`.
        field: &'static str,
        /// The constraint.
        constraint: String,
        /// The value given.
        value: String,
    },
    /// A heart parameter of `[inlet]` is out of range.
    #[error("scenario: {0}")]
    Inlet(#[source] crate::heart::ParamError),
}

fn bad(field: &'static str, constraint: impl Into<String>, value: impl ToString) -> ScenarioError {
    ScenarioError::Field {
        field,
        constraint: constraint.into(),
        value: value.to_string(),
    }
}

/// `[network]`: the 1D side.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NetworkInput {
    /// Built-in network name (`arterial61`, …) or path of a network file (default
    /// `arterial61-coronary-wk`: arterial61 with Reymond 2009 Windkessels on the three coronary
    /// beds, so that coronary flow and its hyperaemic change are physiological).
    pub name: String,
    /// The vessel whose cosine stenosis the 2D model replaces (default `lad_proximal`).
    pub vessel: String,
    /// 1D scheme (default `box`, the implicit box scheme at its 2 ms step, at most the coupling
    /// window; `lcg`, the seed's explicit scheme; `muscl`). The box scheme needs a tree: a
    /// network with merging vessels needs `lcg` or `muscl`.
    pub scheme: SchemeKind,
    /// Target grid spacing [mm], > 0 (default 2).
    pub dx_mm: f64,
    /// Courant number of the 1D time step, in (0, 1] (default 0.9). The 1D Δt is CFL-limited
    /// and the 1D side subcycles: it takes as many steps as it needs to land on each window end.
    pub cfl: f64,
    /// Hyperaemia: the factor (> 1) by which the coronary microvascular resistances are divided
    /// (every Windkessel and coronary outlet's resistances: in the built-in
    /// `arterial61-coronary-*` networks, exactly the three coronary beds); maximal hyperaemia
    /// lowers them about 3–5× (the study's default is 4). Absent (the default): rest.
    pub hyperaemia_factor: Option<f64>,
}

impl Default for NetworkInput {
    fn default() -> Self {
        Self {
            name: "arterial61-coronary-wk".into(),
            vessel: "lad_proximal".into(),
            scheme: SchemeKind::Box,
            dx_mm: 2.0,
            cfl: 0.9,
            hyperaemia_factor: None,
        }
    }
}

/// Mesh layout of the 2D side.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MeshLayout {
    /// The uniform layout at `mesh_level` (coarse and fast at level 0).
    Uniform,
    /// The graded, grid-converged default resolution of `local2d` (default;
    /// docs/grid-convergence.md).
    #[default]
    Graded,
}

/// Lesion outline.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LesionGeometry {
    /// Cosine narrowing (default).
    #[default]
    Smooth,
    /// Cosine envelope with a periodic ripple (ε = 0.05 R0, N = 6).
    Irregular,
}

/// `[lesion]`: the 2D side. The vessel radius and lesion length come from the 1D vessel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LesionInput {
    /// Severity in (0, 1) (default 0.7).
    pub severity: f64,
    /// `area` or `diameter`; required whenever `severity` is given (default `area` with the
    /// default severity).
    pub severity_kind: Option<SeverityKind>,
    /// `newtonian`, `power-law`, `carreau-yasuda` or `casson` (default `carreau-yasuda`).
    pub rheology: String,
    /// The rheology's apparent viscosity multiplied by this at every shear rate, in
    /// [0.25, 4] (default 1; [`crate::stenosis2d::Rheology::scaled`]).
    pub viscosity_scale: f64,
    /// `smooth` or `irregular` (default `smooth`).
    pub geometry: LesionGeometry,
    /// For a coupled vessel with a radius table (a patient tree's branch): the stretch
    /// [from, to] in mm from the vessel's inlet that the 2D model replaces, its wall the
    /// table's (a 2D `table` lesion; `severity` and `geometry` are then not given: the table is
    /// the lesion). Not given for a vessel with a cosine stenosis.
    pub span_mm: Option<[f64; 2]>,
    /// What the severity of an `irregular` lesion grades: `envelope` (the seed's cosine
    /// envelope, default) or `mla` (the envelope made shallower so that the minimal lumen is
    /// the smooth lesion's).
    pub irregularity_reference: IrregularityReference,
    /// `graded` (the grid-converged default resolution of `local2d`; then `mesh_level`,
    /// `cells_per_d` and `radial_cells` are not given) or `uniform`. Default: `uniform` if one
    /// of those three keys is given, else `graded` ([`LesionInput::layout`]).
    pub mesh: Option<MeshLayout>,
    /// Mesh level 0–6 of the uniform layout (default 0).
    pub mesh_level: Option<u32>,
    /// Override of the axial cells per diameter (≥ 1).
    pub cells_per_d: Option<u32>,
    /// Override of the radial cells (≥ 2).
    pub radial_cells: Option<u32>,
    /// Straight inlet length of the 2D domain before the lesion, in diameters, ≥ 0 (default 1).
    pub upstream_d: f64,
    /// Straight length after the lesion for pressure recovery, in diameters, ≥ 0 (default 6).
    pub downstream_d: f64,
    /// The 2D time step [s], > 0; the coupling window must be a whole multiple of it
    /// (default 2 ms, = the default window).
    pub dt_s: f64,
    /// Newton tolerance of the 2D solves, in (0, 1e-2) (default 1e-9).
    pub newton_tol: f64,
    /// Newton tolerance of the 2D time steps on the relative velocity update, in (0, 1e-2)
    /// (default 1e-4, as `local2d`). 1e-3 cut the resting `arterial69` run from 432 to 111
    /// factorisations and 112 to 45 s, moving FFR by 4.5e-7, iFR by 6e-8, the mean ΔP by
    /// 5.6e-5 and the peak ΔP by 4.2e-4 relative and the longest reattachment from 6.48 to
    /// 6.58 D (docs/cosim.md).
    pub step_tol: f64,
    /// Threads of the 2D side's element assembly, ≥ 1 (default: the host's cores, at most 4).
    /// The results do not depend on it; the 1D side waits while the 2D side solves.
    pub threads: Option<u32>,
    /// Start each 2D step's Newton iteration from the best of the linear and quadratic
    /// extrapolations and the state one cardiac cycle before (`local2d`'s adaptive predictor,
    /// [`crate::stenosis2d::predictor`]; it keeps one 2D state per step of the cycle); false:
    /// the linear extrapolation alone. Default true.
    pub predictor: bool,
}

impl LesionInput {
    /// The 2D mesh layout: `mesh` as given; not given, `uniform` if `mesh_level`,
    /// `cells_per_d` or `radial_cells` is, else `graded`.
    pub fn layout(&self) -> MeshLayout {
        let uniform_key =
            self.mesh_level.is_some() || self.cells_per_d.is_some() || self.radial_cells.is_some();
        self.mesh.unwrap_or(if uniform_key {
            MeshLayout::Uniform
        } else {
            MeshLayout::Graded
        })
    }
}

impl Default for LesionInput {
    fn default() -> Self {
        Self {
            severity: 0.7,
            severity_kind: None,
            rheology: "carreau-yasuda".into(),
            viscosity_scale: 1.0,
            geometry: LesionGeometry::Smooth,
            span_mm: None,
            irregularity_reference: IrregularityReference::Envelope,
            mesh: None,
            mesh_level: None,
            cells_per_d: None,
            radial_cells: None,
            upstream_d: 1.0,
            downstream_d: 6.0,
            dt_s: 2e-3,
            newton_tol: 1e-9,
            step_tol: 1e-4,
            threads: None,
            predictor: true,
        }
    }
}

/// Coupling scheme name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum SchemeName {
    /// Serial explicit (default).
    #[default]
    Explicit,
    /// Implicit with checkpoint / restore and acceleration.
    Implicit,
}

impl SchemeName {
    /// The name as on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            SchemeName::Explicit => "explicit",
            SchemeName::Implicit => "implicit",
        }
    }
}

/// `[coupling]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CouplingInput {
    /// `explicit` (default) or `implicit`.
    pub scheme: SchemeName,
    /// Acceleration of implicit coupling (default Aitken with ω₀ = 1: the interface map of
    /// the linearised ΔP(Q) exchange is nearly nilpotent — a full first step is the right one —
    /// and Aitken damps what the 2D model's nonlinearity adds).
    pub accelerator: AcceleratorKind,
    /// Convergence of implicit coupling on the relative residuals of the pressure drop [Pa]
    /// and the flow [mL/s], each against a floor of 1e-3 in those units so that diastolic
    /// flows near zero are judged absolutely (default rel_tol 1e-5, at most 30 iterations).
    pub convergence: Convergence,
    /// Coupling window Δt [s], > 0; a cardiac period must be a whole number of windows
    /// (default 2 ms).
    pub window_s: f64,
    /// One-way coupling: the 1D side keeps its Young–Tsai lesion and ignores the answers.
    pub one_way: bool,
}

impl Default for CouplingInput {
    fn default() -> Self {
        Self {
            scheme: SchemeName::Explicit,
            accelerator: AcceleratorKind::Aitken {
                omega0: 1.0,
                omega_max: 2.0,
            },
            convergence: Convergence {
                rel_tol: 1e-5,
                abs_floor: 1e-3,
                max_iterations: 30,
            },
            window_s: 2e-3,
            one_way: false,
        }
    }
}

impl CouplingInput {
    /// The coupling scheme of the library.
    pub fn to_scheme(&self) -> CouplingScheme {
        match self.scheme {
            SchemeName::Explicit => CouplingScheme::Explicit,
            SchemeName::Implicit => CouplingScheme::Implicit {
                accelerator: self.accelerator,
                convergence: self.convergence.clone(),
            },
        }
    }
}

/// `[run]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RunInput {
    /// Coupled cardiac cycles at most, ≥ 1 (default 4); FFR and iFR come from the last one.
    pub cycles: u32,
    /// Uncoupled 1D cycles (Young–Tsai lesion) before coupling starts, ≥ 0 (default 3).
    pub warmup_cycles: u32,
    /// Periodicity stop [mmHg], ≥ 0 (default 1e-3; 0: always run `cycles`): the run ends after
    /// its second or a later coupled cycle once that cycle repeats the one before — P_a, P_d
    /// and the 2D pressure drop at every window end within this tolerance.
    pub periodic_tol_mmhg: f64,
}

impl Default for RunInput {
    fn default() -> Self {
        Self {
            cycles: 4,
            warmup_cycles: 3,
            periodic_tol_mmhg: 1e-3,
        }
    }
}

/// What drives the 1D network's inlet.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum InletKind {
    /// The network's own inlet condition (`arterial61`: the sigmoid aortic pressure; default).
    #[default]
    Network,
    /// The lumped heart (time-varying elastance ventricle, aortic valve, atrial filling),
    /// coupled to the 1D inlet every 1D step ([`HeartInlet`](crate::heart::HeartInlet)); the
    /// cardiac period is then the heart's.
    Heart,
}

impl InletKind {
    /// The name in files and on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            InletKind::Network => "network",
            InletKind::Heart => "heart",
        }
    }
}

/// `[inlet]`: the 1D network's inlet. `[inlet.heart]` and `[inlet.coupling]` are the `[heart]`
/// and `[inlet]` tables of a `hemocosim net1d --heart` file, used when `kind = "heart"`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InletInput {
    /// `network` (default) or `heart`.
    pub kind: InletKind,
    /// The heart's parameters (units in [`HeartParams`](crate::heart::HeartParams)).
    pub heart: crate::heart::HeartParams,
    /// The heart–1D inlet coupling (iterations, tolerance [Pa], initial LV volume [m³]).
    pub coupling: crate::heart::CouplingParams,
    /// With `kind = "heart"`: the heart is a participant of its own on the bus
    /// (`hemocosim heart --couple RUN_ID`, or a user's heart model speaking the heart protocol,
    /// `docs/heart-protocol.md`) instead of a part of the 1D process. Default false.
    pub process: bool,
}

/// A coupled run. `Default` is the default scenario: `arterial61` with the 2D lesion in
/// the proximal LAD, 70 % by area, Carreau–Yasuda blood, explicit coupling over iceoryx2.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Scenario {
    /// `[network]`.
    pub network: NetworkInput,
    /// `[lesion]`.
    pub lesion: LesionInput,
    /// `[coupling]`.
    pub coupling: CouplingInput,
    /// `[run]`.
    pub run: RunInput,
    /// `[inlet]`.
    pub inlet: InletInput,
    /// `[transport]`.
    pub transport: TransportInput,
    /// `[sensors]`.
    pub sensors: SensorsInput,
}

impl Scenario {
    /// Parses TOML text (not yet validated).
    pub fn parse(text: &str) -> Result<Self, ScenarioError> {
        toml::from_str(text).map_err(|e| ScenarioError::Toml(e.message().to_string()))
    }

    /// Reads, parses and validates a scenario file.
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Io {
            path: path.into(),
            source,
        })?;
        let s = Self::parse(&text)?;
        s.validate()?;
        Ok(s)
    }

    /// The scenario as TOML (what the supervisor hands to its participants and the MCAP
    /// metadata stores).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a scenario always serialises")
    }

    /// The severity kind, `area` when the default severity is used.
    pub fn severity_kind(&self) -> SeverityKind {
        self.lesion.severity_kind.unwrap_or(SeverityKind::Area)
    }

    /// Number of 2D steps per coupling window.
    pub fn substeps_2d(&self) -> u32 {
        (self.coupling.window_s / self.lesion.dt_s).round() as u32
    }

    /// Checks every field; the error names the field and the broken constraint.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        let n = &self.network;
        if n.name.trim().is_empty() {
            return Err(bad("network.name", "a built-in name or a file", "\"\""));
        }
        if let Some(f) = n.hyperaemia_factor {
            if !(f.is_finite() && f > 1.0) {
                return Err(bad("network.hyperaemia_factor", "> 1", f));
            }
        }
        if !(n.dx_mm.is_finite() && n.dx_mm > 0.0) {
            return Err(bad("network.dx_mm", "> 0", n.dx_mm));
        }
        if !(n.cfl > 0.0 && n.cfl <= 1.0) {
            return Err(bad("network.cfl", "in (0, 1]", n.cfl));
        }
        if self.inlet.process && self.inlet.kind != InletKind::Heart {
            return Err(bad(
                "inlet.process",
                "false unless inlet.kind = \"heart\"",
                true,
            ));
        }
        if self.inlet.kind == InletKind::Heart {
            // The heart's errors name the field as in a heart file; say where it is here.
            self.inlet.heart.validate().map_err(|mut e| {
                e.field = format!("inlet.{}", e.field);
                ScenarioError::Inlet(e)
            })?;
            self.inlet.coupling.validate().map_err(|mut e| {
                e.field = e.field.replacen("inlet.", "inlet.coupling.", 1);
                ScenarioError::Inlet(e)
            })?;
        }
        self.sensors.validate()?;
        let l = &self.lesion;
        if !(l.severity > 0.0 && l.severity < 1.0) {
            return Err(bad("lesion.severity", "in (0, 1) exclusive", l.severity));
        }
        if l.irregularity_reference == IrregularityReference::Mla
            && l.geometry != LesionGeometry::Irregular
        {
            return Err(bad(
                "lesion.irregularity_reference",
                "\"mla\" only with geometry = \"irregular\"",
                "\"mla\"",
            ));
        }
        if l.severity_kind.is_none() && l.severity != LesionInput::default().severity {
            return Err(bad(
                "lesion.severity_kind",
                "given with lesion.severity: \"area\" or \"diameter\"",
                format!("nothing (severity = {})", l.severity),
            ));
        }
        if crate::stenosis2d::Rheology::by_name(&l.rheology).is_none() {
            return Err(bad(
                "lesion.rheology",
                "one of newtonian, power-law, carreau-yasuda, casson",
                &l.rheology,
            ));
        }
        if let Some([a, b]) = l.span_mm {
            if !(a >= 0.0 && b > a && b.is_finite()) {
                return Err(bad(
                    "lesion.span_mm",
                    "[from, to] with 0 ≤ from < to",
                    format!("[{a}, {b}]"),
                ));
            }
            let d = LesionInput::default();
            if l.severity != d.severity || l.severity_kind.is_some() {
                return Err(bad(
                    "lesion.severity",
                    "not given with lesion.span_mm (the radius table is the lesion)",
                    l.severity,
                ));
            }
            if l.geometry != LesionGeometry::Smooth {
                return Err(bad(
                    "lesion.geometry",
                    "smooth with lesion.span_mm (the radius table is the lesion's wall)",
                    "irregular",
                ));
            }
        }
        if !(l.viscosity_scale >= 0.25 && l.viscosity_scale <= 4.0) {
            return Err(bad(
                "lesion.viscosity_scale",
                "in [0.25, 4]",
                l.viscosity_scale,
            ));
        }
        if let Some(level) = l.mesh_level.filter(|&v| v > 6) {
            return Err(bad("lesion.mesh_level", "in 0..=6", level));
        }
        if l.threads == Some(0) {
            return Err(bad("lesion.threads", "≥ 1", 0));
        }
        if l.cells_per_d == Some(0) {
            return Err(bad("lesion.cells_per_d", "≥ 1", 0));
        }
        if let Some(r) = l.radial_cells.filter(|r| *r < 2) {
            return Err(bad("lesion.radial_cells", "≥ 2", r));
        }
        if l.layout() == MeshLayout::Graded {
            let uniform_only = [
                ("lesion.mesh_level", l.mesh_level),
                ("lesion.cells_per_d", l.cells_per_d),
                ("lesion.radial_cells", l.radial_cells),
            ];
            if let Some((field, Some(v))) = uniform_only.iter().find(|(_, v)| v.is_some()) {
                return Err(bad(
                    field,
                    "absent with lesion.mesh = \"graded\" (a key of the uniform layout)",
                    v,
                ));
            }
        }
        for (field, v) in [
            ("lesion.upstream_d", l.upstream_d),
            ("lesion.downstream_d", l.downstream_d),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(field, "≥ 0", v));
            }
        }
        if !(l.newton_tol > 0.0 && l.newton_tol < 1e-2) {
            return Err(bad("lesion.newton_tol", "in (0, 1e-2)", l.newton_tol));
        }
        if !(l.step_tol > 0.0 && l.step_tol < 1e-2) {
            return Err(bad("lesion.step_tol", "in (0, 1e-2)", l.step_tol));
        }
        let c = &self.coupling;
        if !(c.window_s.is_finite() && c.window_s > 0.0 && c.window_s <= 0.1) {
            return Err(bad("coupling.window_s", "in (0, 0.1] s", c.window_s));
        }
        if !(l.dt_s.is_finite() && l.dt_s > 0.0 && l.dt_s <= c.window_s * (1.0 + 1e-9)) {
            return Err(bad(
                "lesion.dt_s",
                format!("in (0, coupling.window_s = {}] s", c.window_s),
                l.dt_s,
            ));
        }
        let ratio = c.window_s / l.dt_s;
        if (ratio - ratio.round()).abs() > 1e-6 * ratio {
            return Err(bad(
                "lesion.dt_s",
                format!("a whole fraction of coupling.window_s = {} s", c.window_s),
                l.dt_s,
            ));
        }
        c.accelerator
            .validate()
            .map_err(|e| bad("coupling.accelerator", e, format!("{:?}", c.accelerator)))?;
        let cv = &c.convergence;
        if !(cv.rel_tol.is_finite() && cv.rel_tol > 0.0) {
            return Err(bad("coupling.convergence.rel_tol", "> 0", cv.rel_tol));
        }
        if !(cv.abs_floor.is_finite() && cv.abs_floor >= 0.0) {
            return Err(bad("coupling.convergence.abs_floor", "≥ 0", cv.abs_floor));
        }
        if cv.max_iterations < 1 {
            return Err(bad("coupling.convergence.max_iterations", "≥ 1", 0));
        }
        if self.run.cycles < 1 {
            return Err(bad("run.cycles", "≥ 1", 0));
        }
        if self.run.warmup_cycles > 1000 {
            return Err(bad("run.warmup_cycles", "≤ 1000", self.run.warmup_cycles));
        }
        let tol = self.run.periodic_tol_mmhg;
        if !(tol.is_finite() && tol >= 0.0) {
            return Err(bad("run.periodic_tol_mmhg", "≥ 0", tol));
        }
        self.transport.validate()
    }
}

#[cfg(test)]
mod tests;
