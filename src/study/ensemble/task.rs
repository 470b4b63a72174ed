//! One task of an ensemble: one case of the one-way study pipeline at the task's input values
//! (the 1D network at rest and in hyperaemia, then the pulsatile 2D lesion on each state's
//! waveforms), saved as one file, `tasks/<id>.json`, written whole or not at all; and the local
//! pool that runs a plan's unfinished tasks on worker threads.
//!
//! How each input reaches the model ([`Input`] names):
//! - `severity`, `lesion_length_mm`: the proximal-LAD cosine stenosis of the 1D network (kept
//!   centred in the 15 mm vessel) and the 2D lesion.
//! - `reference_radius_mm`: the 2D vessel's R0; the 1D proximal LAD's inlet and outlet radii
//!   are scaled by R0 / [`crate::study::LAD_RADIUS_MM`].
//! - `hyperaemia_factor`, `microvascular_resistance_scale`: the coronary beds' resistances are
//!   multiplied by the scale, and divided by the factor in hyperaemia.
//! - `viscosity_scale`: the 1D blood viscosity and the 2D rheology's viscosities and yield stress
//!   ([`crate::stenosis2d::Rheology::scaled`]: the apparent viscosity at every shear rate).
//! - `systolic_pressure_mmhg`, `diastolic_pressure_mmhg`, `heart_rate_bpm`: the prescribed
//!   aortic pressure waveform ([`crate::network1d::boundary::SigmoidPressure`]): its levels, and its period
//!   60 / HR with the systolic timings scaled by √(T / 1 s).
//! - `probe_d`: the 2D probe of P_d.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::plan::{Plan, TaskSpec};
use super::spec::{EnsembleError, EnsembleFile, Input};
use crate::network1d::boundary::Inlet;
use crate::network1d::Network;
use crate::study::{
    inputs_hash, run_case_on, run_network1d_on, study_network, CardiacState, CaseInputs,
    Network1dInputs, StateResult, Study, StudyError, LAD_RADIUS_MM,
};
use crate::units::{MMHG_PA, MM_M};

/// The results' directory under the output directory.
pub const TASK_DIR: &str = "tasks";

/// What a task's result depends on: its values and every setting of the pipeline.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TaskInputs {
    /// [`crate::study::ensemble::plan::PLAN_VERSION`].
    pub version: u32,
    /// Every input's value.
    pub values: BTreeMap<Input, f64>,
    /// The ensemble file (severity kind, rheology, geometry, the study sections).
    pub file: EnsembleFile,
}

/// A task's outputs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TaskOutputs {
    /// FFR: hyperaemic mean P_d / mean P_a.
    pub ffr: f64,
    /// iFR at rest.
    pub ifr: f64,
    /// Mean hyperaemic ΔP = P_a − P_d [mmHg].
    pub dp_mean_mmhg: f64,
    /// Peak hyperaemic ΔP [mmHg].
    pub dp_peak_mmhg: f64,
    /// Mean resting ΔP [mmHg].
    pub dp_rest_mmhg: f64,
    /// Mean hyperaemic P_a [mmHg].
    pub pa_mean_mmhg: f64,
    /// Mean hyperaemic P_d [mmHg].
    pub pd_mean_mmhg: f64,
    /// Coronary flow reserve of the stenosed LAD: hyperaemic / resting mean 1D flow into the
    /// lesion vessel.
    pub cfr: f64,
    /// Resting mean LAD flow [mL/s].
    pub q_rest_ml_s: f64,
    /// Hyperaemic mean LAD flow [mL/s].
    pub q_hyperaemia_ml_s: f64,
}

/// The analysed runs of a finished task.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", tag = "mode")]
pub enum TaskDetails {
    /// One-way: the 2D runs on the 1D waveforms.
    OneWay {
        /// The resting 2D run.
        rest: Box<StateResult>,
        /// The hyperaemic 2D run.
        hyperaemia: Box<StateResult>,
    },
    /// Two-way: the co-simulation's summaries.
    Coupled {
        /// The resting run.
        rest: Box<crate::cosim::Summary>,
        /// The hyperaemic run.
        hyperaemia: Box<crate::cosim::Summary>,
    },
}

/// A task's saved result: finished (`outputs`) or failed (`error`, where and why).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TaskRecord {
    /// The task id.
    pub id: String,
    /// Hash of `inputs`.
    pub inputs_hash: String,
    /// The inputs.
    pub inputs: TaskInputs,
    /// The outputs of a finished task.
    pub outputs: Option<TaskOutputs>,
    /// The 2D runs of a finished task.
    pub details: Option<TaskDetails>,
    /// Why the task failed.
    pub error: Option<String>,
    /// Wall time of the pipeline [s].
    pub wall_s: f64,
}

impl Plan {
    /// The task's inputs as saved with its result.
    pub fn task_inputs(&self, t: &TaskSpec) -> TaskInputs {
        TaskInputs {
            version: super::plan::PLAN_VERSION,
            values: t.values.clone(),
            file: self.file.clone(),
        }
    }

    /// The one-case study of task `t`, validated (its severity, rheology, geometry, hyperaemia
    /// factor and 2D geometry).
    pub fn study(&self, t: &TaskSpec) -> Result<Study, EnsembleError> {
        let v = |i: Input| t.values[&i];
        let f = &self.file;
        let mut lesion2d = f.lesion2d.clone();
        lesion2d.radius_mm = v(Input::ReferenceRadiusMm);
        lesion2d.lesion_length_mm = v(Input::LesionLengthMm);
        lesion2d.probe_d = v(Input::ProbeD);
        let study = Study {
            severities: Some(vec![v(Input::Severity)]),
            severity_kind: Some(f.severity_kind),
            rheologies: vec![f.rheology.clone()],
            geometries: vec![f.geometry.clone()],
            hyperaemia_factor: v(Input::HyperaemiaFactor),
            network1d: f.network1d.clone(),
            lesion2d,
            coupled: f.coupled.clone(),
        };
        let sample = |cause: StudyError| EnsembleError::Sample {
            task: t.id.clone(),
            cause: Box::new(cause),
        };
        study.validate().map_err(sample)?;
        let (sys, dia) = (
            v(Input::SystolicPressureMmhg),
            v(Input::DiastolicPressureMmhg),
        );
        if sys < dia {
            return Err(sample(StudyError::Field {
                field: Input::SystolicPressureMmhg.name().into(),
                constraint: format!("≥ diastolic_pressure_mmhg ({dia})"),
                value: sys.to_string(),
            }));
        }
        Ok(study)
    }
}

/// The study network of task values `v` in `state` (see the module docs).
pub fn task_network(
    v: &BTreeMap<Input, f64>,
    file: &EnsembleFile,
    state: CardiacState,
) -> Result<(Network, Network1dInputs), StudyError> {
    let s = &file.network1d;
    let scale = v[&Input::MicrovascularResistanceScale];
    let divisor = match state {
        CardiacState::Rest => 1.0,
        CardiacState::Hyperaemia => v[&Input::HyperaemiaFactor],
    } / scale;
    let inp = Network1dInputs {
        version: super::plan::PLAN_VERSION,
        severity: v[&Input::Severity],
        severity_kind: file.severity_kind,
        state,
        resistance_divisor: divisor,
        settings: s.clone(),
    };
    let net = study_network(
        inp.severity,
        inp.severity_kind,
        divisor,
        s.dx_mm * MM_M,
        s.lesion_dx_mm * MM_M,
    );
    let mut spec = net.into_spec();
    spec.blood.viscosity *= v[&Input::ViscosityScale];
    let r_scale = v[&Input::ReferenceRadiusMm] / LAD_RADIUS_MM;
    let lad = spec
        .vessels
        .iter_mut()
        .find(|x| x.name == "lad_proximal")
        .expect("the study network has lad_proximal");
    lad.radius_in *= r_scale;
    lad.radius_out = lad.radius_out.map(|r| r * r_scale);
    let st = lad.stenosis.as_mut().expect("lad_proximal is stenosed");
    // the stenosis stays centred: `arterial61` puts it in the middle of the vessel
    st.length = v[&Input::LesionLengthMm] * MM_M;
    let Inlet::SigmoidPressure(p) = &mut spec.inlet else {
        unreachable!("the study network has a sigmoid pressure inlet")
    };
    let period = 60.0 / v[&Input::HeartRateBpm];
    let k = (period / p.period).sqrt();
    p.period = period;
    for t in [
        &mut p.t_on,
        &mut p.k_on,
        &mut p.t_off,
        &mut p.k_off,
        &mut p.notch_time,
        &mut p.notch_width,
    ] {
        *t *= k;
    }
    p.systolic = v[&Input::SystolicPressureMmhg] * MMHG_PA;
    p.diastolic = v[&Input::DiastolicPressureMmhg] * MMHG_PA;
    let net = Network::new(spec).map_err(|e| StudyError::Field {
        field: "task values".into(),
        constraint: "a valid 1D network".into(),
        value: e.to_string(),
    })?;
    Ok((net, inp))
}

/// Runs task `t` of `plan`: the record, finished or failed (never an `Err`: a failure is a
/// result to save and report).
pub fn run_task(plan: &Plan, t: &TaskSpec) -> TaskRecord {
    let t0 = Instant::now();
    let inputs = plan.task_inputs(t);
    let result = pipeline(plan, t);
    let (outputs, details, error) = match result {
        Ok((o, d)) => (Some(o), Some(d), None),
        Err(e) => (None, None, Some(e.to_string())),
    };
    TaskRecord {
        id: t.id.clone(),
        inputs_hash: inputs_hash(&inputs),
        inputs,
        outputs,
        details,
        error,
        wall_s: t0.elapsed().as_secs_f64(),
    }
}

fn pipeline(plan: &Plan, t: &TaskSpec) -> Result<(TaskOutputs, TaskDetails), EnsembleError> {
    let study = plan.study(t)?;
    let sample = |cause: StudyError| EnsembleError::Sample {
        task: t.id.clone(),
        cause: Box::new(cause),
    };
    if study.coupled.enabled {
        return pipeline_coupled(plan, t, &study).map_err(sample);
    }
    let run_1d = |state| {
        let (net, inp) = task_network(&t.values, &plan.file, state)?;
        run_network1d_on(&inp, net)
    };
    let rest_1d = run_1d(CardiacState::Rest).map_err(sample)?;
    let hyper_1d = run_1d(CardiacState::Hyperaemia).map_err(sample)?;
    // the one case of the task's study (its severity, kind, rheology and geometry)
    let case = study.cases().map_err(sample)?[0];
    let inp = CaseInputs {
        version: super::plan::PLAN_VERSION,
        case,
        hyperaemia_factor: study.hyperaemia_factor,
        network1d: study.network1d.clone(),
        lesion2d: study.lesion2d.clone(),
    };
    let mut spec = study.lesion_spec(&case).map_err(sample)?;
    spec.rheology = spec.rheology.scaled(t.values[&Input::ViscosityScale]);
    let rec = run_case_on(&study, &inp, spec, &rest_1d, &hyper_1d).map_err(sample)?;
    let outputs = TaskOutputs {
        ffr: rec.row.ffr,
        ifr: rec.row.ifr,
        dp_mean_mmhg: rec.row.dp_mean_mmhg,
        dp_peak_mmhg: rec.row.dp_peak_mmhg,
        dp_rest_mmhg: rec.rest.dp_mean_mmhg,
        pa_mean_mmhg: rec.row.pa_mean_mmhg,
        pd_mean_mmhg: rec.row.pd_mean_mmhg,
        cfr: hyper_1d.q_mean_ml_s / rest_1d.q_mean_ml_s,
        q_rest_ml_s: rest_1d.q_mean_ml_s,
        q_hyperaemia_ml_s: hyper_1d.q_mean_ml_s,
    };
    Ok((
        outputs,
        TaskDetails::OneWay {
            rest: Box::new(rec.rest),
            hyperaemia: Box::new(rec.hyperaemia),
        },
    ))
}

/// The task two-way: the co-simulation at rest and in hyperaemia on the task's network (the
/// resting network written as a network file, which the co-simulation divides in hyperaemia),
/// in process; the recordings go to a temporary directory removed afterwards, so a task still
/// leaves one file in the ensemble's directory.
fn pipeline_coupled(
    plan: &Plan,
    t: &TaskSpec,
    study: &Study,
) -> Result<(TaskOutputs, TaskDetails), StudyError> {
    let case = study.cases()?[0];
    let tmp = std::env::temp_dir().join(format!(
        "hemocosim-ensemble-{}-{}",
        std::process::id(),
        t.id
    ));
    let io = |e: std::io::Error| StudyError::Save {
        path: tmp.clone(),
        reason: e.to_string(),
    };
    std::fs::create_dir_all(&tmp).map_err(io)?;
    let result = (|| {
        let (net, _) = task_network(&t.values, &plan.file, CardiacState::Rest)?;
        let net_file = tmp.join("network.toml");
        let text = toml::to_string(&net.into_spec()).map_err(|e| StudyError::Save {
            path: net_file.clone(),
            reason: e.to_string(),
        })?;
        std::fs::write(&net_file, text).map_err(io)?;
        let run = |state: CardiacState| {
            let mut s = crate::study::coupled::scenario(study, &case, state);
            s.network.name = net_file.display().to_string();
            s.lesion.viscosity_scale = t.values[&Input::ViscosityScale];
            crate::study::coupled::run_scenario(&s, &case.id(), state, &tmp)
        };
        Ok::<_, StudyError>((run(CardiacState::Rest)?, run(CardiacState::Hyperaemia)?))
    })();
    let _ = std::fs::remove_dir_all(&tmp);
    let (rest, hyper) = result?;
    let ifr = rest.ifr.ok_or_else(|| StudyError::Coupled {
        case: t.id.clone(),
        state: "rest",
        cause: format!(
            "no iFR: {}",
            rest.ifr_error.as_deref().unwrap_or("no wave-free window")
        ),
    })?;
    let outputs = TaskOutputs {
        ffr: hyper.ffr,
        ifr,
        dp_mean_mmhg: crate::units::pa_to_mmhg(hyper.dp_mean_pa),
        dp_peak_mmhg: crate::units::pa_to_mmhg(hyper.dp_peak_pa),
        dp_rest_mmhg: crate::units::pa_to_mmhg(rest.dp_mean_pa),
        pa_mean_mmhg: hyper.p_a_mean_mmhg,
        pd_mean_mmhg: hyper.p_d_mean_mmhg,
        cfr: hyper.q_mean_ml_s / rest.q_mean_ml_s,
        q_rest_ml_s: rest.q_mean_ml_s,
        q_hyperaemia_ml_s: hyper.q_mean_ml_s,
    };
    Ok((
        outputs,
        TaskDetails::Coupled {
            rest: Box::new(rest),
            hyperaemia: Box::new(hyper),
        },
    ))
}

/// `dir/tasks/<id>.json`.
pub fn record_path(dir: &Path, id: &str) -> PathBuf {
    dir.join(TASK_DIR).join(format!("{id}.json"))
}

/// Saves a record: written to a temporary name and renamed, so a task killed mid-write leaves
/// no result (the task is then missing, not half done).
pub fn save_record(dir: &Path, rec: &TaskRecord) -> Result<(), EnsembleError> {
    let path = record_path(dir, &rec.id);
    let io = |p: &Path, e: std::io::Error| EnsembleError::Io {
        path: p.into(),
        reason: e.to_string(),
    };
    let text = serde_json::to_string_pretty(rec).expect("a task record serialises");
    let tmp = path.with_extension(format!("json.tmp{}", std::process::id()));
    std::fs::write(&tmp, text).map_err(|e| io(&tmp, e))?;
    std::fs::rename(&tmp, &path).map_err(|e| io(&path, e))
}

/// The saved record of task `t` when its inputs are the plan's (else it is to run again). The
/// inputs are compared as values: a record written before a setting with a neutral default
/// existed still belongs to the plan.
pub fn load_record(dir: &Path, plan: &Plan, t: &TaskSpec) -> Option<TaskRecord> {
    let text = std::fs::read_to_string(record_path(dir, &t.id)).ok()?;
    let rec: TaskRecord = serde_json::from_str(&text).ok()?;
    (rec.id == t.id && rec.inputs == plan.task_inputs(t)).then_some(rec)
}

/// Runs the tasks `todo` (indices into the plan) on `jobs` threads, saving each result at
/// once and passing it to `on_done` on the calling thread.
pub fn run_pool(
    dir: &Path,
    plan: &Plan,
    todo: &[usize],
    jobs: usize,
    mut on_done: impl FnMut(&TaskRecord),
) -> Result<(), EnsembleError> {
    use std::sync::atomic::{AtomicUsize, Ordering};
    let next = AtomicUsize::new(0);
    let (tx, rx) = std::sync::mpsc::channel::<Result<TaskRecord, EnsembleError>>();
    std::thread::scope(|scope| {
        for _ in 0..jobs.max(1).min(todo.len().max(1)) {
            let tx = tx.clone();
            let next = &next;
            scope.spawn(move || loop {
                let k = next.fetch_add(1, Ordering::Relaxed);
                let Some(&i) = todo.get(k) else { break };
                let rec = run_task(plan, &plan.tasks[i]);
                let saved = save_record(dir, &rec).map(|_| rec);
                if tx.send(saved).is_err() {
                    break;
                }
            });
        }
        drop(tx);
        let mut first_err = None;
        for r in rx {
            match r {
                Ok(rec) => on_done(&rec),
                Err(e) => {
                    // stop handing out tasks; the running ones finish and are saved
                    next.store(usize::MAX / 2, Ordering::Relaxed);
                    first_err.get_or_insert(e);
                }
            }
        }
        first_err.map_or(Ok(()), Err)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::network1d::boundary::Outlet;

    fn values(pairs: &[(Input, f64)]) -> BTreeMap<Input, f64> {
        let mut v: BTreeMap<Input, f64> = Input::ALL
            .iter()
            .map(|&i| (i, i.default_value().unwrap_or(0.5)))
            .collect();
        v.extend(pairs.iter().copied());
        v
    }

    fn file() -> EnsembleFile {
        toml::from_str("severity_kind = \"diameter\"").unwrap()
    }

    /// Every input reaches the 1D network as the module docs say (the edited fields against
    /// the unedited study network, exactly): blood viscosity, the proximal LAD's radii and
    /// stenosis, the inlet waveform's levels, period and √T-scaled timings, the coronary
    /// resistances at rest and in hyperaemia.
    #[test]
    fn inputs_reach_the_network() {
        let f = file();
        let (base, _) = task_network(&values(&[]), &f, CardiacState::Rest).unwrap();
        let base = base.into_spec();
        let v = values(&[
            (Input::LesionLengthMm, 12.0),
            (Input::ReferenceRadiusMm, 2.0),
            (Input::HyperaemiaFactor, 4.0),
            (Input::MicrovascularResistanceScale, 1.5),
            (Input::ViscosityScale, 1.3),
            (Input::SystolicPressureMmhg, 130.0),
            (Input::DiastolicPressureMmhg, 70.0),
            (Input::HeartRateBpm, 80.0),
        ]);
        for (state, divisor) in [(CardiacState::Rest, 1.0), (CardiacState::Hyperaemia, 4.0)] {
            let (net, inp) = task_network(&v, &f, state).unwrap();
            assert_eq!(inp.resistance_divisor, divisor / 1.5);
            let s = net.into_spec();
            assert_eq!(s.blood.viscosity, base.blood.viscosity * 1.3);
            let lad = |n: &crate::network1d::network::NetworkSpec| {
                n.vessels
                    .iter()
                    .find(|x| x.name == "lad_proximal")
                    .unwrap()
                    .clone()
            };
            let (a, b) = (lad(&s), lad(&base));
            let k = 2.0 / LAD_RADIUS_MM;
            assert!((a.radius_in - b.radius_in * k).abs() < 1e-15);
            assert_eq!(a.stenosis.unwrap().length, 12.0 * MM_M);
            assert_eq!(a.stenosis.unwrap().centre, b.stenosis.unwrap().centre);
            let (Inlet::SigmoidPressure(p), Inlet::SigmoidPressure(p0)) = (&s.inlet, &base.inlet)
            else {
                panic!("sigmoid inlets")
            };
            assert_eq!(p.period, 0.75);
            assert!((p.t_off - p0.t_off * 0.75f64.sqrt()).abs() < 1e-15);
            assert_eq!((p.systolic, p.diastolic), (130.0 * MMHG_PA, 70.0 * MMHG_PA));
            let r1 = |n: &crate::network1d::network::NetworkSpec| {
                let v = n.vessels.iter().find(|x| x.name == "lad_distal").unwrap();
                match v.outlet {
                    Some(Outlet::Windkessel3 { r1, .. }) => r1,
                    ref o => panic!("{o:?}"),
                }
            };
            let want = r1(&base) * 1.5 / divisor;
            assert!((r1(&s) - want).abs() < 1e-9 * want, "{state:?}");
        }
    }

    /// At the default inputs the network is the study's own, field for field.
    #[test]
    fn defaults_give_the_study_network() {
        let f = file();
        let (net, inp) = task_network(&values(&[]), &f, CardiacState::Hyperaemia).unwrap();
        let s = &f.network1d;
        let study = study_network(
            0.5,
            f.severity_kind,
            4.0,
            s.dx_mm * MM_M,
            s.lesion_dx_mm * MM_M,
        );
        assert_eq!(inp.resistance_divisor, 4.0);
        assert_eq!(net.into_spec(), study.into_spec());
    }
}
