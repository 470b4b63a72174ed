//! The study's 2D stage through the two-way co-simulation (`hemocosim study --coupled`).
//!
//! Each case runs twice, at rest (→ iFR) and in hyperaemia (→ FFR, ΔP), as a coupled run of
//! [`crate::cosim`] in this process (the in-process transport, the same code the two
//! participant processes of `hemocosim run` execute): the 2D lesion model replaces the stenosed
//! proximal LAD of `arterial61-coronary-wk` and exchanges flow and pressure drop with the 1D
//! network every coupling window, so the lesion's resistance acts back on the coronary flow —
//! which the one-way study (the seed's method) leaves out.
//!
//! What differs from the one-way study, by construction of the coupled run:
//! - P_a and P_d are the 1D pressures at the two ends of the 2D domain, 1 D before the lesion
//!   and 6 D past it (the co-simulation's domain), not the 2D section averages at the inlet and
//!   at [`Lesion2dSettings::probe_d`](super::Lesion2dSettings::probe_d); each run's
//!   `summary.json` also gives the indices at the clinical sensors (`sensors`: P_a at the
//!   left-main ostium, P_d 25 mm past the lesion);
//! - the 2D step is [`CoupledSettings::dt_s`] (default 2 ms, one coupling window) instead of a
//!   period / [`Lesion2dSettings::steps_per_cycle`](super::Lesion2dSettings::steps_per_cycle);
//! - FFR, iFR and ΔP come from the last coupled cycle of each run.
//!
//! Every run writes its `run.mcap` and `summary.json` to `DIR/coupled/<case>-<state>/`; the
//! case's record (`DIR/cases-coupled/<case>.json`, both summaries) is saved with a hash of its
//! inputs like the one-way cases, so an interrupted study resumes.

use std::path::Path;
use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::output::{Geometry, StudyCase};
use super::{
    field_err, inputs_hash, CardiacState, CaseSpec, Network1dSettings, Study, StudyError,
    SAVE_VERSION, STUDY_NETWORK,
};
use crate::cosim::scenario::{
    CouplingInput, LesionGeometry, RunInput, Scenario, ScenarioError, TransportKind,
};
use crate::cosim::{run_in_process, Net1dOptions, Summary};
use crate::msgs::RunId;
use crate::units::pa_to_mmhg;

/// `[coupled]`: the two-way co-simulation settings of `hemocosim study --coupled`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CoupledSettings {
    /// Run the 2D stage through the two-way co-simulation (default false; `--coupled` sets it).
    pub enabled: bool,
    /// The 2D time step [s], > 0, a whole divisor of `coupling.window_s` (default 2 ms).
    pub dt_s: f64,
    /// `[coupled.run]`: coupled and warm-up cycles per run (defaults 4 and 3, as `hemocosim
    /// run`).
    pub run: RunInput,
    /// `[coupled.coupling]`: scheme, acceleration, convergence and window (default explicit,
    /// 2 ms windows, as `hemocosim run`).
    pub coupling: CouplingInput,
}

impl Default for CoupledSettings {
    fn default() -> Self {
        Self {
            enabled: false,
            dt_s: 2e-3,
            run: RunInput::default(),
            coupling: CouplingInput::default(),
        }
    }
}

/// What a saved coupled case depends on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CoupledCaseInputs {
    /// [`SAVE_VERSION`].
    pub version: u32,
    /// The case.
    pub case: CaseSpec,
    /// Hyperaemia factor.
    pub hyperaemia_factor: f64,
    /// 1D settings (the network's grid spacing).
    pub network1d: Network1dSettings,
    /// 2D mesh layout and uniform level ([`super::Lesion2dSettings::layout`]).
    pub mesh: (crate::cosim::MeshLayout, u32),
    /// The co-simulation settings.
    pub coupled: CoupledSettings,
}

impl CoupledCaseInputs {
    /// The inputs of case `case` of `study`.
    pub fn new(study: &Study, case: CaseSpec) -> Self {
        Self {
            version: SAVE_VERSION,
            case,
            hyperaemia_factor: study.hyperaemia_factor,
            network1d: study.network1d.clone(),
            mesh: study.lesion2d.layout(true),
            coupled: study.coupled.clone(),
        }
    }
}

/// A finished coupled case: the `study.csv` row and both runs' summaries.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CoupledCaseRecord {
    /// Hash of `inputs`.
    pub inputs_hash: String,
    /// The inputs.
    pub inputs: CoupledCaseInputs,
    /// The `study.csv` row (ΔP and pressures of the hyperaemic run).
    pub row: StudyCase,
    /// The resting run's `summary.json`.
    pub rest: Summary,
    /// The hyperaemic run's `summary.json`.
    pub hyperaemia: Summary,
    /// Wall time [s] (both runs).
    pub wall_s: f64,
}

/// The coupled run of `case` in `state`: the default scenario on the study's network
/// ([`STUDY_NETWORK`], the one-way study's) with the study's severity, rheology, geometry, 1D
/// grid, 2D mesh level and co-simulation settings, in process.
pub fn scenario(study: &Study, case: &CaseSpec, state: CardiacState) -> Scenario {
    let c = &study.coupled;
    let mut s = Scenario::default();
    s.network.name = STUDY_NETWORK.into();
    s.network.dx_mm = study.network1d.dx_mm;
    s.network.hyperaemia_factor = match state {
        CardiacState::Rest => None,
        CardiacState::Hyperaemia => Some(study.hyperaemia_factor),
    };
    s.lesion.severity = case.severity;
    s.lesion.severity_kind = Some(case.severity_kind);
    s.lesion.rheology = case.rheology.name().to_owned();
    s.lesion.geometry = match case.geometry {
        Geometry::Smooth => LesionGeometry::Smooth,
        Geometry::Irregular => LesionGeometry::Irregular,
    };
    s.lesion.irregularity_reference = study.lesion2d.irregularity_reference;
    let (mesh, level) = study.lesion2d.layout(true);
    s.lesion.mesh = Some(mesh);
    s.lesion.mesh_level = (mesh == crate::cosim::MeshLayout::Uniform).then_some(level);
    s.lesion.dt_s = c.dt_s;
    // the study runs its cases on parallel jobs: one assembly thread each
    s.lesion.threads = Some(1);
    s.run = c.run.clone();
    s.coupling = c.coupling.clone();
    s.transport.kind = TransportKind::InProcess;
    s
}

/// Checks the `[coupled]` settings and what the co-simulation cannot take from the study.
pub fn validate(study: &Study) -> Result<(), StudyError> {
    let c = &study.coupled;
    if !c.enabled {
        return Ok(());
    }
    // The co-simulation's irregular lesion has the default ripple; refuse others rather than
    // run another lesion than the file asks for.
    let d = super::Lesion2dSettings::default();
    if study.lesion2d.irregularity_amplitude != d.irregularity_amplitude {
        return Err(field_err(
            "lesion2d.irregularity_amplitude",
            "the co-simulation's 0.05 with coupled.enabled",
            study.lesion2d.irregularity_amplitude,
        ));
    }
    if study.lesion2d.irregularity_ripples != d.irregularity_ripples {
        return Err(field_err(
            "lesion2d.irregularity_ripples",
            "the co-simulation's 6 with coupled.enabled",
            study.lesion2d.irregularity_ripples,
        ));
    }
    if study.hyperaemia_factor <= 1.0 {
        return Err(field_err(
            "hyperaemia_factor",
            "> 1 with coupled.enabled",
            study.hyperaemia_factor,
        ));
    }
    // The scenario's own checks name its fields; name them as a study file has them.
    let first = study.cases()?[0];
    for state in [CardiacState::Rest, CardiacState::Hyperaemia] {
        scenario(study, &first, state)
            .validate()
            .map_err(|e| match e {
                ScenarioError::Field {
                    field,
                    constraint,
                    value,
                } => StudyError::Field {
                    field: study_field(field),
                    constraint,
                    value,
                },
                other => StudyError::Coupled {
                    case: "settings".into(),
                    state: state.name(),
                    cause: other.to_string(),
                },
            })?;
    }
    Ok(())
}

/// The study-file name of a scenario field that [`scenario`] fills.
fn study_field(scenario_field: &str) -> String {
    let (section, key) = scenario_field
        .split_once('.')
        .unwrap_or(("", scenario_field));
    match (section, key) {
        ("network", "dx_mm") => "network1d.dx_mm".into(),
        ("network", "hyperaemia_factor") => "hyperaemia_factor".into(),
        ("lesion", "dt_s") => "coupled.dt_s".into(),
        ("lesion", "mesh_level") => "lesion2d.mesh_level".into(),
        ("lesion", k) => format!("lesion2d.{k}"),
        ("run" | "coupling", _) => format!("coupled.{scenario_field}"),
        _ => scenario_field.into(),
    }
}

/// Runs scenario `s` of case `id` in `state` in this process, its recording written to
/// `dir/<id>-<state>/`.
pub fn run_scenario(
    s: &Scenario,
    id: &str,
    state: CardiacState,
    dir: &Path,
) -> Result<Summary, StudyError> {
    let err = |cause: String| StudyError::Coupled {
        case: id.to_owned(),
        state: state.name(),
        cause,
    };
    s.validate().map_err(|e| err(e.to_string()))?;
    let out = dir.join(format!("{id}-{}", state.name()));
    let run_id = RunId::new(&format!("study-{}", state.name())).map_err(|e| err(e.to_string()))?;
    let (summary, _) =
        run_in_process(s, run_id, &Net1dOptions::new(&out)).map_err(|e| err(e.to_string()))?;
    Ok(summary)
}

/// Runs case `inp` at rest and in hyperaemia through the co-simulation, writing each run's
/// recording to `dir/coupled/<case>-<state>/`.
pub fn run_case(
    study: &Study,
    inp: &CoupledCaseInputs,
    dir: &Path,
) -> Result<CoupledCaseRecord, StudyError> {
    let t0 = Instant::now();
    let c = &inp.case;
    let id = c.id();
    let run = |state| run_scenario(&scenario(study, c, state), &id, state, &dir.join("coupled"));
    let rest = run(CardiacState::Rest)?;
    let hyperaemia = run(CardiacState::Hyperaemia)?;
    let ifr = rest.ifr.ok_or_else(|| StudyError::Coupled {
        case: id.clone(),
        state: "rest",
        cause: format!(
            "no iFR: {}",
            rest.ifr_error.as_deref().unwrap_or("no wave-free window")
        ),
    })?;
    let wall_s = t0.elapsed().as_secs_f64();
    let h = &hyperaemia;
    let row = StudyCase {
        severity: c.severity,
        severity_kind: c.severity_kind,
        rheology: c.rheology,
        geometry: c.geometry,
        ffr: h.ffr,
        ifr,
        dp_mean_mmhg: pa_to_mmhg(h.dp_mean_pa),
        dp_peak_mmhg: pa_to_mmhg(h.dp_peak_pa),
        pa_mean_mmhg: h.p_a_mean_mmhg,
        pd_mean_mmhg: h.p_d_mean_mmhg,
        lumen: crate::stenosis2d::MinimalLumen::of(&crate::cosim::setup::lesion_vessel(
            &scenario(study, c, CardiacState::Hyperaemia),
            h.lesion_radius_m,
            h.lesion_length_m,
        ))
        .into(),
        wall_s,
    };
    Ok(CoupledCaseRecord {
        inputs_hash: inputs_hash(inp),
        inputs: inp.clone(),
        row,
        rest,
        hyperaemia,
        wall_s,
    })
}
