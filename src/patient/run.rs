//! FFR and iFR per lesion of a patient's tree (`hemocosim patient`): the tree graded
//! ([`super::grading`]), built into the 1D network ([`super::network`]), and each lesion run
//! two-way through the co-simulation at rest and in hyperaemia, one lesion after another: the
//! 2D model replaces the lesion's stretch of its branch (the radius table over
//! [`LesionOutcome::span_mm`], `[lesion] span_mm` of the scenario) while the rest of the tree,
//! the other lesions included, stays 1D with its imaged lumen. P_a and P_d are the clinical
//! sensors' (the ostium, and `[sensors] p_d_distance_mm` past the lesion), else the ends of the
//! 2D domain.
//!
//! Beside them, the tree's mean pressure along every branch from the 1D network alone at rest
//! and in hyperaemia (the lesions as their 1D lumen): the pressure ratio P/P_a along the tree
//! (its picture) and each lesion vessel's pressure profile.

use std::path::{Path, PathBuf};

use super::centerline::Centerline;
use super::grading::{grade, GradingOptions, Lesion};
use super::network::{network, vessel_name};
use super::outcome::{LesionOutcome, PatientSettings};
use crate::cosim::scenario::{MeshLayout, Scenario, TransportKind};
use crate::cosim::{run_in_process, Net1dOptions, Summary};
use crate::msgs::RunId;
use crate::network1d::{Network, Probe, Quantity, RunConfig, SchemeKind, Simulation, Site};
use crate::network1d::{SolverOptions, StepStats};
use crate::units::{pa_to_mmhg, MMHG_PA, MM_M};

/// Margin of healthy lumen the 2D model takes on each side of a graded lesion [mm].
pub const SPAN_MARGIN_MM: f64 = 1.0;
/// The shortest 1D piece left on each side of a 2D span [mm].
pub const MIN_PIECE_MM: f64 = 0.5;

/// Why a patient run cannot go on.
#[derive(Debug, thiserror::Error)]
pub enum PatientError {
    /// The tree's 1D network is invalid.
    #[error("the tree as a 1D network: {0}")]
    Network(String),
    /// A file could not be written.
    #[error("{path}: {reason}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        reason: String,
    },
    /// The 1D network alone did not run.
    #[error("the 1D network alone ({state}): {reason}")]
    Network1d {
        /// Rest or hyperaemia.
        state: &'static str,
        /// The cause.
        reason: String,
    },
}

/// The mean pressure along one vessel at rest and in hyperaemia.
#[derive(Debug, Clone, PartialEq)]
pub struct VesselPressure {
    /// The branch.
    pub branch: u32,
    /// Grid positions from the vessel's inlet [m].
    pub x: Vec<f64>,
    /// Mean pressure at rest [mmHg].
    pub rest_mmhg: Vec<f64>,
    /// Mean pressure in hyperaemia [mmHg].
    pub hyperaemia_mmhg: Vec<f64>,
}

/// A patient run's results.
#[derive(Debug, Clone)]
pub struct PatientRun {
    /// Per lesion.
    pub lesions: Vec<LesionOutcome>,
    /// The mean pressure along every branch (1D alone).
    pub pressures: Vec<VesselPressure>,
    /// Mean aortic-root pressure in hyperaemia [mmHg] (the P_a of the ratio along the tree).
    pub p_aortic_hyperaemia_mmhg: f64,
    /// The settings used.
    pub settings: PatientSettings,
}

/// The stretch of its branch the 2D model replaces for `l` [mm]: the lesion and a margin, at
/// least [`MIN_PIECE_MM`] from each end of a branch `length_mm` long.
pub fn span_of(l: &Lesion, s0: f64, length_mm: f64) -> [f64; 2] {
    let a = (l.s_start - s0) / MM_M - SPAN_MARGIN_MM;
    let b = (l.s_end - s0) / MM_M + SPAN_MARGIN_MM;
    [a.max(MIN_PIECE_MM), b.min(length_mm - MIN_PIECE_MM)]
}

/// Runs the tree `c`: grading, the 1D pressures, then every lesion two-way with the scenario
/// `base` (its network, vessel, span and hyperaemia set here) and `hyperaemia_factor`; each
/// run's recording under `dir/runs/<lesion>-<state>/`. `on_lesion` hears each finished lesion.
pub fn run_patient(
    c: &Centerline,
    base: &Scenario,
    hyperaemia_factor: f64,
    dir: &Path,
    mut on_lesion: impl FnMut(&LesionOutcome),
) -> Result<PatientRun, PatientError> {
    let net = network("patient", c).map_err(|e| PatientError::Network(e.to_string()))?;
    let net_file = dir.join("network.toml");
    let text = toml::to_string(&net.clone().into_spec())
        .map_err(|e| PatientError::Network(e.to_string()))?;
    std::fs::write(&net_file, text).map_err(|e| PatientError::Io {
        path: net_file.clone(),
        reason: e.to_string(),
    })?;
    let (pressures, p_aortic) = tree_pressures(&net, c, hyperaemia_factor)?;
    let graded = grade(c, &GradingOptions::default());
    let mut lesions = Vec::with_capacity(graded.len());
    for (k, l) in graded.iter().enumerate() {
        let b = c
            .branches
            .iter()
            .find(|b| b.id == l.branch)
            .expect("graded on the tree");
        let s0 = b.samples[0].s;
        let mut o = outcome(k, l, s0, b.length() / MM_M);
        let mut s = base.clone();
        s.network.name = net_file.display().to_string();
        s.network.vessel = vessel_name(l.branch);
        s.lesion.span_mm = Some(o.span_mm);
        s.transport.kind = TransportKind::InProcess;
        // the wire cannot go past the tree's end: P_d where the main path ends, if sooner
        let room = room_past(c, l.branch, o.span_mm[1]) - MIN_PIECE_MM;
        s.sensors.p_d_distance_mm = s.sensors.p_d_distance_mm.min(room.max(0.0));
        o.p_d_distance_mm = s.sensors.p_d_distance_mm;
        let run = |state: &'static str, factor: Option<f64>| -> Result<Summary, String> {
            let mut s = s.clone();
            s.network.hyperaemia_factor = factor;
            s.validate().map_err(|e| e.to_string())?;
            let id = RunId::new(&format!("patient-{}-{state}", o.id)).map_err(|e| e.to_string())?;
            let out = dir.join("runs").join(format!("{}-{state}", o.id));
            run_in_process(&s, id, &Net1dOptions::new(out))
                .map(|r| r.0)
                .map_err(|e| format!("{state}: {e}"))
        };
        match run("rest", None).and_then(|r| Ok((r, run("hyperaemia", Some(hyperaemia_factor))?))) {
            Ok((rest, hyper)) => fill(&mut o, &rest, &hyper),
            Err(e) => o.error = Some(e),
        }
        on_lesion(&o);
        lesions.push(o);
    }
    let (mesh, level) = (base.lesion.layout(), base.lesion.mesh_level.unwrap_or(0));
    Ok(PatientRun {
        lesions,
        pressures,
        p_aortic_hyperaemia_mmhg: p_aortic,
        settings: PatientSettings {
            hyperaemia_factor,
            rheology: base.lesion.rheology.clone(),
            mesh: match mesh {
                MeshLayout::Graded => "graded".into(),
                MeshLayout::Uniform => format!("uniform, level {level}"),
            },
            cycles: base.run.cycles,
            warmup_cycles: base.run.warmup_cycles,
            p_d_distance_mm: base.sensors.p_d_distance_mm,
        },
    })
}

/// The length of the main path past `from_mm` on `branch` to the tree's end [mm]: the rest of
/// the branch, then at each division the widest child (as the P_d sensor walks).
pub fn room_past(c: &Centerline, branch: u32, from_mm: f64) -> f64 {
    let mut b = c.branch(branch).expect("a branch of the tree");
    let mut room = b.length() / MM_M - from_mm;
    while let Some(next) = c
        .children(b.id)
        .max_by(|x, y| x.samples[0].r.total_cmp(&y.samples[0].r))
    {
        room += next.length() / MM_M;
        b = next;
    }
    room
}

fn outcome(k: usize, l: &Lesion, s0: f64, length_mm: f64) -> LesionOutcome {
    let mm = |s: f64| (s - s0) / MM_M;
    LesionOutcome {
        id: format!("L{}", k + 1),
        branch: l.branch,
        vessel: vessel_name(l.branch),
        start_mm: mm(l.s_start),
        end_mm: mm(l.s_end),
        mld_position_mm: mm(l.s_mld),
        mld_mm: l.mld / MM_M,
        reference_diameter_mm: l.reference_diameter / MM_M,
        ds: l.ds,
        area_stenosis: l.area_stenosis,
        length_mm: l.length() / MM_M,
        span_mm: span_of(l, s0, length_mm),
        p_d_distance_mm: 0.0,
        ffr: None,
        ifr: None,
        pd_pa_rest: None,
        dp_rest_mmhg: None,
        dp_hyperaemia_mmhg: None,
        pa_hyperaemia_mmhg: None,
        pd_hyperaemia_mmhg: None,
        error: None,
    }
}

/// The indices at the clinical sensors when the run has them, else at the 2D domain's ends;
/// the pressure drops are the 2D lesion's own.
fn fill(o: &mut LesionOutcome, rest: &Summary, hyper: &Summary) {
    let (ffr, pa, pd) = match &hyper.sensors {
        Some(s) => (
            s.indices.ffr,
            s.indices.p_a_mean_mmhg,
            s.indices.p_d_mean_mmhg,
        ),
        None => (hyper.ffr, hyper.p_a_mean_mmhg, hyper.p_d_mean_mmhg),
    };
    let (ifr, pd_pa) = match &rest.sensors {
        Some(s) => (s.indices.ifr, s.indices.ffr),
        None => (rest.ifr, rest.ffr),
    };
    o.ffr = Some(ffr);
    o.ifr = ifr;
    o.pd_pa_rest = Some(pd_pa);
    o.dp_rest_mmhg = Some(pa_to_mmhg(rest.dp_mean_pa));
    o.dp_hyperaemia_mmhg = Some(pa_to_mmhg(hyper.dp_mean_pa));
    o.pa_hyperaemia_mmhg = Some(pa);
    o.pd_hyperaemia_mmhg = Some(pd);
    if ifr.is_none() {
        o.error = rest.ifr_error.clone().map(|e| format!("no iFR: {e}"));
    }
}

/// Samples per cycle of the 1D mean pressures.
const PRESSURE_SAMPLES: usize = 100;

/// The mean pressure along every branch vessel, at rest and in hyperaemia (the box scheme to a
/// periodic state, then one cycle sampled), and the hyperaemic mean aortic-root pressure.
fn tree_pressures(
    net: &Network,
    c: &Centerline,
    factor: f64,
) -> Result<(Vec<VesselPressure>, f64), PatientError> {
    let mut rest = Vec::new();
    let mut hyper = Vec::new();
    let mut p_ao = 0.0;
    for (state, f) in [("rest", 1.0), ("hyperaemia", factor)] {
        let err = |reason: String| PatientError::Network1d { state, reason };
        let mut spec = net.clone().into_spec();
        crate::network1d::vessel::dilate(&mut spec.vessels, f);
        let net = Network::new(spec).map_err(|e| err(e.to_string()))?;
        let root = net
            .vessel_id(&vessel_name(c.branches[0].id))
            .expect("the root branch");
        let opts = SolverOptions {
            scheme: SchemeKind::Box,
            ..SolverOptions::default()
        };
        let mut sim = Simulation::new(net, &opts).map_err(|e| err(e.to_string()))?;
        let cfg = RunConfig {
            max_cycles: 12,
            tolerance: Some(0.05 * MMHG_PA),
            samples_per_cycle: 20,
            probes: vec![Probe {
                vessel: root,
                site: Site::Inlet,
                quantity: Quantity::P,
            }],
        };
        let rep = sim.run(&cfg, |_, _| {}).map_err(|e| err(e.to_string()))?;
        if !rep.converged {
            return Err(err(format!("not periodic after {} cycles", rep.cycles_run)));
        }
        let ids: Vec<_> = c
            .branches
            .iter()
            .map(|b| {
                let id = sim
                    .network
                    .vessel_id(&vessel_name(b.id))
                    .expect("a vessel per branch");
                let spec = &sim.network.vessels[id.index()];
                (b.id, id, spec.points.unwrap_or(3), spec.length)
            })
            .collect();
        let mut sums: Vec<Vec<f64>> = ids.iter().map(|&(_, _, n, _)| vec![0.0; n]).collect();
        let (t0, period) = (sim.state.t, sim.period());
        let mut stats = StepStats::default();
        for k in 1..=PRESSURE_SAMPLES {
            sim.advance_to(t0 + period * k as f64 / PRESSURE_SAMPLES as f64, &mut stats)
                .map_err(|e| err(e.to_string()))?;
            for ((_, id, n, _), sum) in ids.iter().zip(sums.iter_mut()) {
                for (i, s) in sum.iter_mut().enumerate().take(*n) {
                    *s += sim.solver.pressure_at(&sim.state, *id, i);
                }
            }
        }
        let means: Vec<(u32, Vec<f64>, Vec<f64>)> = ids
            .iter()
            .zip(&sums)
            .map(|(&(b, _, n, len), sum)| {
                let x = (0..n).map(|i| len * i as f64 / (n - 1) as f64).collect();
                let p = sum
                    .iter()
                    .map(|s| pa_to_mmhg(s / PRESSURE_SAMPLES as f64))
                    .collect();
                (b, x, p)
            })
            .collect();
        if state == "hyperaemia" {
            p_ao = means[0].2[0];
            hyper = means;
        } else {
            rest = means;
        }
    }
    let pressures = rest
        .into_iter()
        .zip(hyper)
        .map(|((branch, x, r), (_, _, h))| VesselPressure {
            branch,
            x,
            rest_mmhg: r,
            hyperaemia_mmhg: h,
        })
        .collect();
    Ok((pressures, p_ao))
}
