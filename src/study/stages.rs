//! The study's stages: the 1D network run per severity and state, the Young–Tsai estimate, and the pulsatile 2D run per case and state (redone at twice the steps on divergence).

use std::time::Instant;

use super::output::{SeverityKind, StudyCase};
use crate::clinical::{ffr, ifr, pressure_drop, Record};
use crate::network1d::builtin;
use crate::network1d::edit::set_stenosis_severity;
use crate::network1d::lumped::{PressureDrop as _, YoungTsai};
use crate::network1d::tube::Blood;
use crate::network1d::{Network, Simulation, SolverOptions};
use crate::network1d::{Probe, Quantity, RunConfig, Site};
use crate::stenosis2d::{
    self, Flow, LesionSpec, PeriodicRun, SolveError, SpecError, TimeSample, Waveform,
};
use crate::units::{mmhg_to_pa, pa_to_mmhg, ML_M3, MMHG_PA, MM_M};

use super::*;

pub(super) fn pct_label(s: f64) -> String {
    format!("{} %", (s * 100.0 * 1e6).round() / 1e6)
}

/// The network of the study, one-way and two-way: `arterial61-coronary-wk` (`arterial61` with
/// Reymond's coronary Windkessels), named once so that the two modes stay on one network when
/// the co-simulation's default moves to `arterial69`.
pub const STUDY_NETWORK: &str = "arterial61-coronary-wk";

/// [`STUDY_NETWORK`] with its stenosis at `severity` of kind `kind`, resistances divided by
/// `divisor` (1 at rest); grid spacing `dx` [m] in every vessel but `lad_proximal`, which gets
/// `lesion_dx` [m] (points = ⌈L/Δx⌉ + 1, at least 3).
pub fn study_network(
    severity: f64,
    kind: SeverityKind,
    divisor: f64,
    dx: f64,
    lesion_dx: f64,
) -> Network {
    let net = builtin::by_name(STUDY_NETWORK).expect("the study's network is built in");
    let mut spec = set_stenosis_severity(net, severity, kind)
        .expect("the study's severities are validated")
        .into_spec();
    crate::network1d::vessel::dilate(&mut spec.vessels, divisor);
    for v in spec.vessels.iter_mut() {
        let h = if v.name == "lad_proximal" {
            lesion_dx
        } else {
            dx
        };
        v.points = Some(((v.length / h).ceil() as usize + 1).max(3));
    }
    Network::new(spec).expect("the study's network with scaled coronary resistances is valid")
}

/// One 1D run to periodic convergence; the lesion waveforms of the last cycle.
pub fn run_network1d(inp: &Network1dInputs) -> Result<Network1dRecord, StudyError> {
    let s = &inp.settings;
    let net = study_network(
        inp.severity,
        inp.severity_kind,
        inp.resistance_divisor,
        s.dx_mm * MM_M,
        s.lesion_dx_mm * MM_M,
    );
    run_network1d_on(inp, net)
}

/// [`run_network1d`] on `net`, the study's network as `inp` describes it with further edits
/// (an ensemble sample's: its lesion length, lumen, beds, blood and inflow); `net` must have the
/// proximal LAD `lad_proximal`.
pub fn run_network1d_on(
    inp: &Network1dInputs,
    net: Network,
) -> Result<Network1dRecord, StudyError> {
    let t0 = Instant::now();
    let id = inp.id();
    let s = &inp.settings;
    let opts = SolverOptions {
        scheme: s.scheme,
        ..SolverOptions::default()
    };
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
pub(super) struct Cycle {
    t: Vec<f64>,
    p_a: Vec<f64>,
    p_d: Vec<f64>,
    q: Vec<f64>,
}

impl Cycle {
    /// P_a is the inlet pressure, P_d the probe's.
    fn from_samples(samples: &[TimeSample]) -> Cycle {
        Cycle {
            t: samples.iter().map(|s| s.t).collect(),
            p_a: samples.iter().map(|s| s.p_in).collect(),
            p_d: samples.iter().map(|s| s.p_probe).collect(),
            q: samples.iter().map(|s| s.q).collect(),
        }
    }
}

/// Times the 2D step count per cycle may be doubled when a run diverges (100 → 200 → 400 with
/// the default settings).
pub const MAX_STEP_DOUBLINGS: u32 = 2;

/// One state's 2D run. A run whose Newton iteration diverges is redone from its start with
/// twice the steps per cycle, at most [`MAX_STEP_DOUBLINGS`] times (the jet of a 70 % lesion at
/// peak hyperaemic inflow, throat Reynolds number ≈ 2000, outruns a level-0 step of T/100); the
/// steps used are saved with the result. Other failures are returned at once.
pub(super) fn run_state(
    study: &Study,
    case: &LesionSpec,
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

pub(super) fn run_state_steps(
    study: &Study,
    case: &LesionSpec,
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
    let model = case
        .model(&case.mesh)
        .map_err(|e| case_err(SpecError::Mesh(e)))?;
    let n = steps_per_cycle as usize;
    let dt = w.period / n as f64;
    let mut sim =
        stenosis2d::Simulation::new(model, dt, case.newton, faer::Par::Seq).map_err(solve_err)?;
    // Start at the waveform sample whose flow is closest to the mean (and positive), from the
    // steady solution there: no jump in flow at the first step, no steady solve of backflow.
    let q_bar = w.q[1..].iter().sum::<f64>() / (w.q.len() - 1) as f64;
    let t_start = (0..w.t.len() - 1)
        .filter(|&i| w.q[i] > 0.0)
        .min_by(|&a, &b| (w.q[a] - q_bar).abs().total_cmp(&(w.q[b] - q_bar).abs()))
        .map_or(0.0, |i| w.t[i]);
    // The reattachment is read at the step of the cycle with the largest inflow.
    let k_peak = (1..=n)
        .max_by(|a, b| {
            let q = |k: usize| w.at(t_start + k as f64 * dt).0;
            q(*a).total_cmp(&q(*b))
        })
        .unwrap_or(n);
    let run = sim
        .run_periodic(
            w,
            &PeriodicRun {
                t_start,
                cycles: l.cycles,
                steps_per_cycle,
                separation_step: Some(k_peak as u32),
                periodic_tol: (l.periodic_tol_mmhg > 0.0).then(|| mmhg_to_pa(l.periodic_tol_mmhg)),
                adaptive_predictor: true,
            },
        )
        .map_err(solve_err)?;
    let reattachment = run.separation.and_then(|s| s.1);
    // P_a − P_d over the last two cycles (lesion2d.cycles ≥ 2 is validated)
    let dp = run
        .periodicity(|s| s.p_in - s.p_probe)
        .ok_or_else(|| field_err("lesion2d.cycles", "≥ 2", l.cycles))?;
    let cur = Cycle::from_samples(&run.last_cycle);
    let index_err = |cause| StudyError::Index {
        case: id.to_owned(),
        state: state.name(),
        cause,
    };
    let rec = Record::new(&cur.t, &cur.p_a, &cur.p_d, w.period).map_err(index_err)?;
    let f = ffr(&rec).map_err(index_err)?;
    let peak = (0..=n)
        .map(|k| cur.p_a[k] - cur.p_d[k])
        .fold(f64::MIN, f64::max);
    let q_mean = cur.q[1..].iter().sum::<f64>() / n as f64;
    let d = 2.0 * l.radius_mm * MM_M;
    let zc = case.vessel.lesion_centre();
    let result = StateResult {
        pa_mean_mmhg: pa_to_mmhg(f.p_a_mean_pa),
        pd_mean_mmhg: pa_to_mmhg(f.p_d_mean_pa),
        dp_mean_mmhg: pa_to_mmhg(f.p_a_mean_pa - f.p_d_mean_pa),
        dp_peak_mmhg: pa_to_mmhg(peak),
        q_mean_ml_s: q_mean / ML_M3,
        cycle_change_dp_mmhg: pa_to_mmhg(dp.max_change),
        cycle_change_dp_mean_rel: dp.mean_change_rel,
        cycle_closure_mmhg: Some(pa_to_mmhg(run.closure_pa)),
        reattachment_z_over_d: reattachment.map(|z| (z - zc) / d),
        young_tsai_dp_mmhg: pa_to_mmhg(young_tsai_dp(
            l,
            case.vessel.severity,
            case.vessel.severity_kind,
            q_mean,
            case.rheology.mu_reference(),
        )),
        newton_iterations: run.iterations,
        factorizations: run.factorizations,
        dofs: sim.model().dofs(),
        solver_times_s: {
            let solver = sim.solver();
            SolverTimes {
                assembly: solver.time_assembly,
                factor: solver.time_symbolic + solver.time_factor,
                solve: solver.time_solve,
            }
        },
        steps_per_cycle,
        cycles: run.cycles,
        steady_start_fraction: run.steady_reached,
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
    run_case_on(study, inp, study.lesion_spec(&inp.case)?, rest_1d, hyper_1d)
}

/// [`run_case`] on `case`, the study's 2D set-up of `inp` with further edits (an ensemble
/// sample's blood viscosity); its flow is replaced by the 1D waveforms.
pub fn run_case_on(
    study: &Study,
    inp: &CaseInputs,
    mut case: LesionSpec,
    rest_1d: &Network1dRecord,
    hyper_1d: &Network1dRecord,
) -> Result<CaseRecord, StudyError> {
    let t0 = Instant::now();
    let c = &inp.case;
    let id = c.id();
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
        lumen: crate::stenosis2d::MinimalLumen::of(&case.vessel).into(),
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
