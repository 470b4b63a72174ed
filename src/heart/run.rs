//! Heart + Windkessel run to periodic state: the `hemocosim heart` scenario, its validation, the
//! per-beat indices and the summary / waveforms it writes.

use super::params::{HeartParams, ParamError, Windkessel3};
use super::solver::{HeartSolver, HeartState, StepError};
use super::windkessel::WindkesselState;
use crate::units::{pa_to_mmhg, ML_M3, MMHG_PA};
use serde::{Deserialize, Serialize};

/// Numerical settings of a standalone heart run (TOML: `[run]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RunParams {
    /// Time steps per beat, ≥ 100; Δt = T / steps_per_beat. Default 1600 (Δt = 0.5 ms at
    /// 75 bpm; halving it changes pressures by < 0.01 %, see `tests/heart/model.rs`).
    pub steps_per_beat: u32,
    /// Maximum number of beats, ≥ 2. Default 60.
    pub max_beats: u32,
    /// Periodic state reached when systolic and diastolic aortic pressure, stroke volume and
    /// end-diastolic volume change by less than this fraction from one beat to the next, in
    /// (0, 0.1). Default 1e-5.
    pub tolerance: f64,
    /// Initial left-ventricular volume [m³], > 0. Default 120 mL.
    pub initial_volume: f64,
    /// Initial Windkessel capacitor pressure [Pa], ≥ 0. Default 80 mmHg.
    pub initial_pressure: f64,
}

impl Default for RunParams {
    fn default() -> Self {
        RunParams {
            steps_per_beat: 1600,
            max_beats: 60,
            tolerance: 1e-5,
            initial_volume: 120.0 * ML_M3,
            initial_pressure: 80.0 * MMHG_PA,
        }
    }
}

/// A standalone heart scenario: `[heart]`, `[windkessel]`, `[run]`. Every table and key is
/// optional (defaults are the documented literature values).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HeartScenario {
    /// The heart.
    pub heart: HeartParams,
    /// Its load.
    pub windkessel: Windkessel3,
    /// Numerical settings.
    pub run: RunParams,
}

impl HeartScenario {
    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), ParamError> {
        self.heart.validate()?;
        self.windkessel.validate()?;
        let r = &self.run;
        let bad = |field: &str, value: f64, constraint| ParamError {
            field: field.into(),
            value,
            constraint,
        };
        if r.steps_per_beat < 100 {
            return Err(bad("run.steps_per_beat", r.steps_per_beat as f64, ">= 100"));
        }
        if r.max_beats < 2 {
            return Err(bad("run.max_beats", r.max_beats as f64, ">= 2"));
        }
        if !(r.tolerance > 0.0 && r.tolerance < 0.1) {
            return Err(bad("run.tolerance", r.tolerance, "in (0, 0.1)"));
        }
        if !(r.initial_volume.is_finite() && r.initial_volume > 0.0) {
            return Err(bad(
                "run.initial_volume",
                r.initial_volume,
                "finite and > 0",
            ));
        }
        if !(r.initial_pressure.is_finite() && r.initial_pressure >= 0.0) {
            return Err(bad(
                "run.initial_pressure",
                r.initial_pressure,
                "finite and >= 0",
            ));
        }
        Ok(())
    }
}

/// Why a run failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RunError {
    /// Invalid input.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// A time step failed.
    #[error(transparent)]
    Step(#[from] StepError),
}

/// One sample of the waveforms (SI).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Sample {
    /// Time since the start of the beat [s].
    pub time_s: f64,
    /// LV pressure [Pa].
    pub lv_pressure_pa: f64,
    /// Aortic-root pressure [Pa].
    pub aortic_pressure_pa: f64,
    /// LV volume [m³].
    pub lv_volume_m3: f64,
    /// Aortic-valve flow [m³/s].
    pub aortic_flow_m3_s: f64,
    /// Mitral flow [m³/s].
    pub mitral_flow_m3_s: f64,
    /// Elastance [Pa/m³].
    pub elastance_pa_m3: f64,
}

/// Indices of one beat (SI).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BeatIndices {
    /// Max aortic pressure [Pa].
    pub p_sys: f64,
    /// Min aortic pressure [Pa].
    pub p_dia: f64,
    /// Time-mean aortic pressure [Pa].
    pub p_mean: f64,
    /// Net aortic-valve volume of the beat ∫Q_av dt [m³] (the stroke volume).
    pub aortic_volume: f64,
    /// Net mitral volume of the beat ∫Q_mv dt [m³].
    pub mitral_volume: f64,
    /// Min / max LV pressure [Pa].
    pub p_lv: (f64, f64),
    /// Min / max LV volume [m³].
    pub v_lv: (f64, f64),
}

impl BeatIndices {
    /// From the samples of one beat; integrals by the rectangle rule on the new-level values,
    /// which is the sum the BDF2 volume balance conserves (and equals the trapezoidal rule on
    /// a periodic beat).
    pub fn from_samples(s: &[Sample], dt: f64) -> Self {
        let mut b = BeatIndices {
            p_sys: f64::MIN,
            p_dia: f64::MAX,
            p_mean: 0.0,
            aortic_volume: 0.0,
            mitral_volume: 0.0,
            p_lv: (f64::MAX, f64::MIN),
            v_lv: (f64::MAX, f64::MIN),
        };
        for x in s {
            b.p_sys = b.p_sys.max(x.aortic_pressure_pa);
            b.p_dia = b.p_dia.min(x.aortic_pressure_pa);
            b.p_mean += x.aortic_pressure_pa / s.len() as f64;
            b.aortic_volume += x.aortic_flow_m3_s * dt;
            b.mitral_volume += x.mitral_flow_m3_s * dt;
            b.p_lv = (
                b.p_lv.0.min(x.lv_pressure_pa),
                b.p_lv.1.max(x.lv_pressure_pa),
            );
            b.v_lv = (b.v_lv.0.min(x.lv_volume_m3), b.v_lv.1.max(x.lv_volume_m3));
        }
        b
    }

    /// Largest relative change of (P_sys, P_dia, SV, EDV) against `other`.
    pub fn change(&self, other: &BeatIndices) -> f64 {
        [
            (self.p_sys, other.p_sys),
            (self.p_dia, other.p_dia),
            (self.aortic_volume, other.aortic_volume),
            (self.v_lv.1, other.v_lv.1),
        ]
        .iter()
        .map(|(a, b)| (a - b).abs() / b.abs().max(1e-300))
        .fold(0.0, f64::max)
    }
}

/// `summary.json` of `hemocosim heart` (clinical units, named with them).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HeartSummary {
    /// Systolic aortic pressure [mmHg].
    pub aortic_systolic_mmhg: f64,
    /// Diastolic aortic pressure [mmHg].
    pub aortic_diastolic_mmhg: f64,
    /// Mean aortic pressure [mmHg].
    pub aortic_mean_mmhg: f64,
    /// Cardiac output [L/min] = stroke volume × heart rate.
    pub cardiac_output_l_min: f64,
    /// Stroke volume ∫Q_av over the last beat [mL].
    pub stroke_volume_ml: f64,
    /// ∫Q_mv over the last beat [mL] (equals the stroke volume at periodic state).
    pub mitral_volume_ml: f64,
    /// Ejection fraction (EDV − ESV)/EDV [-].
    pub ejection_fraction: f64,
    /// Min LV pressure [mmHg].
    pub lv_pressure_min_mmhg: f64,
    /// Max LV pressure [mmHg].
    pub lv_pressure_max_mmhg: f64,
    /// Min LV volume (end-systolic) [mL].
    pub lv_volume_min_ml: f64,
    /// Max LV volume (end-diastolic) [mL].
    pub lv_volume_max_ml: f64,
    /// Heart rate [1/min].
    pub heart_rate_bpm: f64,
    /// Time step [s].
    pub dt_s: f64,
    /// Beats simulated.
    pub beats: u32,
    /// Whether the periodicity tolerance was met.
    pub converged: bool,
    /// Relative change of the indices over the last beat.
    pub periodicity_change: f64,
    /// Most Newton iterations in one step.
    pub max_newton_iterations: u32,
}

/// How a run of beats ended, for [`HeartSummary::new`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunFacts {
    /// Cardiac period [s].
    pub period: f64,
    /// Time step [s].
    pub dt: f64,
    /// Beats simulated.
    pub beats: u32,
    /// Whether the periodicity tolerance was met.
    pub converged: bool,
    /// Relative change of the indices over the last beat.
    pub periodicity_change: f64,
    /// Most Newton iterations in one step.
    pub max_newton_iterations: u32,
}

impl HeartSummary {
    /// The summary of a run whose last beat has indices `b`.
    pub fn new(b: &BeatIndices, run: RunFacts) -> Self {
        let hr = 60.0 / run.period;
        HeartSummary {
            aortic_systolic_mmhg: pa_to_mmhg(b.p_sys),
            aortic_diastolic_mmhg: pa_to_mmhg(b.p_dia),
            aortic_mean_mmhg: pa_to_mmhg(b.p_mean),
            cardiac_output_l_min: b.aortic_volume * 1e3 * hr,
            stroke_volume_ml: b.aortic_volume / ML_M3,
            mitral_volume_ml: b.mitral_volume / ML_M3,
            ejection_fraction: (b.v_lv.1 - b.v_lv.0) / b.v_lv.1,
            lv_pressure_min_mmhg: pa_to_mmhg(b.p_lv.0),
            lv_pressure_max_mmhg: pa_to_mmhg(b.p_lv.1),
            lv_volume_min_ml: b.v_lv.0 / ML_M3,
            lv_volume_max_ml: b.v_lv.1 / ML_M3,
            heart_rate_bpm: hr,
            dt_s: run.dt,
            beats: run.beats,
            converged: run.converged,
            periodicity_change: run.periodicity_change,
            max_newton_iterations: run.max_newton_iterations,
        }
    }
}

/// The result of [`run_to_periodic`].
#[derive(Debug, Clone, PartialEq)]
pub struct HeartRun {
    /// The summary.
    pub summary: HeartSummary,
    /// Indices of the last beat (SI).
    pub last: BeatIndices,
    /// Waveforms of the last beat.
    pub waveforms: Vec<Sample>,
}

/// Runs the heart against its Windkessel beat after beat until the indices change by less than
/// `run.tolerance` (or `run.max_beats` beats).
pub fn run_to_periodic(sc: &HeartScenario) -> Result<HeartRun, RunError> {
    sc.validate()?;
    let solver = HeartSolver::new(sc.heart)?;
    let period = sc.heart.period;
    let n = sc.run.steps_per_beat as usize;
    let dt = period / n as f64;
    let wk = sc.windkessel;
    let mut heart = HeartState::at_rest(sc.run.initial_volume);
    let mut load_state = WindkesselState::new(sc.run.initial_pressure);
    let mut beat = Vec::with_capacity(n);
    let mut prev: Option<BeatIndices> = None;
    let mut change = f64::INFINITY;
    let mut max_iter = 0;
    let mut beats = 0;
    let mut last = None;
    while beats < sc.run.max_beats {
        beat.clear();
        for i in 0..n {
            let load = load_state.load(&wk, dt);
            let out = solver.step(&mut heart, dt, load)?;
            load_state.commit(&wk, dt, out.aortic_flow);
            max_iter = max_iter.max(out.iterations);
            beat.push(Sample {
                time_s: (i + 1) as f64 * dt,
                lv_pressure_pa: out.lv_pressure,
                aortic_pressure_pa: out.aortic_pressure,
                lv_volume_m3: heart.volume,
                aortic_flow_m3_s: out.aortic_flow,
                mitral_flow_m3_s: out.mitral_flow,
                elastance_pa_m3: out.elastance,
            });
        }
        beats += 1;
        let idx = BeatIndices::from_samples(&beat, dt);
        if let Some(p) = prev {
            change = idx.change(&p);
        }
        prev = Some(idx);
        last = Some(idx);
        if change < sc.run.tolerance {
            break;
        }
    }
    let b = last.expect("max_beats >= 2");
    let summary = HeartSummary::new(
        &b,
        RunFacts {
            period,
            dt,
            beats,
            converged: change < sc.run.tolerance,
            periodicity_change: change,
            max_newton_iterations: max_iter,
        },
    );
    Ok(HeartRun {
        summary,
        last: b,
        waveforms: beat,
    })
}
