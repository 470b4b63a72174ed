//! `summary.json` of a coupled run and its printed table.

use super::scenario::Scenario;
use super::setup::LesionSite;
use super::CosimError;
use crate::clinical::{self, Record};
use crate::msgs::Topic;
use crate::units::pa_to_mmhg;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// The physiological state of scenario `s`, as `summary.json` states it.
pub fn physiological_state(s: &Scenario) -> String {
    match s.network.hyperaemia_factor {
        None => "rest: the network's outlet conditions are those of the resting circulation, so \
                 `ffr` is the whole-cycle Pd/Pa at rest (an estimate of FFR that reads high \
                 against a hyperaemic measurement) and `ifr` is the resting wave-free ratio"
            .to_string(),
        Some(f) => format!(
            "hyperaemia: coronary microvascular resistances divided by {f}, so `ffr` is the \
             hyperaemic whole-cycle Pd/Pa (FFR); `ifr` is computed over the wave-free window of \
             this hyperaemic run, which is not the resting iFR (run without hyperaemia for it)"
        ),
    }
}

/// The heart's indices gathered over one beat (the 1D inlet's pressure, the valve's flow).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BeatRecord {
    /// Largest 1D inlet (aortic-root) pressure [Pa].
    pub p_sys: f64,
    /// Smallest 1D inlet pressure [Pa].
    pub p_dia: f64,
    /// Aortic-valve volume ∫Q_av dt [m³].
    pub stroke_volume: f64,
}

impl BeatRecord {
    /// No beat yet: extremes that any pressure replaces, no volume.
    pub const EMPTY: BeatRecord = BeatRecord {
        p_sys: f64::MIN,
        p_dia: f64::MAX,
        stroke_volume: 0.0,
    };
}

/// FFR, iFR and the pressures of one pair of P_a and P_d series over the last coupled cycle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Indices {
    /// Whole-cycle mean P_d / mean P_a.
    pub ffr: f64,
    /// Mean P_d / P_a over the wave-free window (`null`: see `ifr_error`).
    pub ifr: Option<f64>,
    /// Why `ifr` could not be computed.
    pub ifr_error: Option<String>,
    /// The wave-free window, from the cycle's start [s].
    pub wave_free_window_s: Option<[f64; 2]>,
    /// Mean and peak P_a − P_d [Pa].
    pub dp_mean_pa: f64,
    /// See `dp_mean_pa`.
    pub dp_peak_pa: f64,
    /// Mean P_a and P_d [mmHg].
    pub p_a_mean_mmhg: f64,
    /// See `p_a_mean_mmhg`.
    pub p_d_mean_mmhg: f64,
}

impl Indices {
    /// The indices of samples `p_a`, `p_d` at times `t` over one cardiac `period`; NaN and an
    /// `ifr_error` when the record is unusable.
    pub fn new(t: &[f64], p_a: &[f64], p_d: &[f64], period: f64) -> Self {
        let r = match Record::new(t, p_a, p_d, period) {
            Ok(r) => r,
            Err(e) => {
                return Self {
                    ffr: f64::NAN,
                    ifr: None,
                    ifr_error: Some(e.to_string()),
                    wave_free_window_s: None,
                    dp_mean_pa: f64::NAN,
                    dp_peak_pa: f64::NAN,
                    p_a_mean_mmhg: f64::NAN,
                    p_d_mean_mmhg: f64::NAN,
                }
            }
        };
        let (ffr, pa, pd) = clinical::ffr(&r).map_or((f64::NAN, f64::NAN, f64::NAN), |f| {
            (f.value, f.p_a_mean_pa, f.p_d_mean_pa)
        });
        let (dp_mean_pa, dp_peak_pa) =
            clinical::pressure_drop(&r).map_or((f64::NAN, f64::NAN), |d| (d.mean_pa, d.peak_pa));
        let (ifr, ifr_error, wave_free_window_s) = match clinical::ifr(&r) {
            Ok(v) => (
                Some(v.value),
                None,
                v.windows
                    .last()
                    .map(|w| [w.t_start_s - t[0], w.t_end_s - t[0]]),
            ),
            Err(e) => (None, Some(e.to_string()), None),
        };
        Self {
            ffr,
            ifr,
            ifr_error,
            wave_free_window_s,
            dp_mean_pa,
            dp_peak_pa,
            p_a_mean_mmhg: pa_to_mmhg(pa),
            p_d_mean_mmhg: pa_to_mmhg(pd),
        }
    }
}

/// [`Indices`] at the clinical sensors, and where they are.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SensorIndices {
    /// Where P_a is read: `<vessel> at <x> mm (ostium)`.
    pub p_a_site: String,
    /// Where P_d is read: `<vessel> at <x> mm (<d> mm past the lesion)`.
    pub p_d_site: String,
    /// The indices there.
    #[serde(flatten)]
    pub indices: Indices,
}

/// The results of a coupled run (`DIR/summary.json`). Pressures in Pa unless the key says mmHg.
///
/// FFR, iFR, ΔP and the mean P_a and P_d at the top level are those of the 1D pressures at the
/// two ends of the 2D domain (the lesion's own pressure drop); `sensors` holds the same
/// indices where a clinical measurement reads them in the 1D network (P_a at the ostium, a
/// guiding catheter; P_d a distance past the lesion, a pressure wire; `[sensors]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Whole-cycle mean P_d / mean P_a over the last coupled cycle (dimensionless).
    pub ffr: f64,
    /// Mean P_d / P_a over the wave-free window of the last cycle; `null` when the pressure has
    /// no dicrotic notch to find the window (`ifr_error` says why).
    pub ifr: Option<f64>,
    /// Why `ifr` could not be computed.
    pub ifr_error: Option<String>,
    /// Time-mean flow through the lesion over the last cycle [mL/s].
    #[serde(default)]
    pub q_mean_ml_s: f64,
    /// The wave-free window of the last cycle, from the cycle's start [s] (`null` with
    /// `ifr`).
    #[serde(default)]
    pub wave_free_window_s: Option<[f64; 2]>,
    /// Mean pressure drop P_a − P_d over the last cycle [Pa].
    pub dp_mean_pa: f64,
    /// Peak pressure drop over the last cycle [Pa].
    pub dp_peak_pa: f64,
    /// Mean of the 2D model's ΔP answers over the last cycle [Pa].
    pub dp_2d_mean_pa: f64,
    /// Mean proximal (P_a) and distal (P_d) pressure over the last cycle [mmHg].
    pub p_a_mean_mmhg: f64,
    /// See `p_a_mean_mmhg`.
    pub p_d_mean_mmhg: f64,
    /// The indices at the clinical sensors (`null` in summaries written before they existed).
    #[serde(default)]
    pub sensors: Option<SensorIndices>,
    /// Which physiological state the scenario is in.
    pub physiological_state: String,
    /// Interface-state / lesion-response pairs exchanged (the closing one included).
    pub exchanges: u64,
    /// Coupling windows.
    pub windows: u64,
    /// Largest and mean implicit iterations per window (1 for explicit).
    pub iterations_max: u32,
    /// See `iterations_max`.
    pub iterations_mean: f64,
    /// Median round trip of one exchange, as the 1D side measures it (2D solve included) [µs].
    pub rtt_median_us: f64,
    /// 99th percentile of the round trip [µs].
    pub rtt_p99_us: f64,
    /// Wall time of the 1D process's run, handshake to finalised recording [s].
    pub wall_time_s: f64,
    /// Wall time of the uncoupled 1D warm-up [s].
    pub warmup_wall_time_s: f64,
    /// Wall time of the coupled windows [s].
    pub coupled_wall_time_s: f64,
    /// Largest change of the interface pressures over the last warm-up cycle [Pa].
    pub warmup_change_pa: Option<f64>,
    /// Largest change of P_a, P_d and the 2D pressure drop at a window end from the coupled
    /// cycle before to the last one [mmHg] (None: one coupled cycle).
    #[serde(default)]
    pub cycle_change_mmhg: Option<f64>,
    /// `iceoryx2`, `zenoh` or `in-process`.
    pub transport: String,
    /// `explicit` or `implicit`.
    pub coupling: String,
    /// One-way coupling (the 1D side kept its Young–Tsai lesion).
    pub one_way: bool,
    /// The coupled network's name.
    pub network: String,
    /// Coupled cycles run (at most `[run] cycles`: the periodicity stop may end the run
    /// earlier) and warm-up cycles.
    pub cycles: u32,
    /// See `cycles`.
    pub warmup_cycles: u32,
    /// Coupling window [s] and 2D time step [s].
    pub window_s: f64,
    /// See `window_s`.
    pub dt_2d_s: f64,
    /// 1D time steps of the coupled part.
    pub steps_1d: u64,
    /// StepTiming messages received from the 2D side.
    pub partner_timings: u64,
    /// Radius [m] and length [m] of the replaced lesion, as the 2D domain uses them.
    pub lesion_radius_m: f64,
    /// See `lesion_radius_m`.
    pub lesion_length_m: f64,
    /// Messages per topic in `run.mcap`.
    pub mcap_counts: BTreeMap<String, u64>,
    /// What drove the 1D inlet: `network` or `heart`.
    #[serde(default = "network_inlet")]
    pub inlet: String,
    /// Heart-driven runs: largest aortic-root (1D inlet) pressure over the last coupled beat
    /// [mmHg].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub aortic_systolic_mmhg: Option<f64>,
    /// Heart-driven runs: smallest aortic-root pressure over the last coupled beat [mmHg].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub aortic_diastolic_mmhg: Option<f64>,
    /// Heart-driven runs: stroke volume × heart rate over the last coupled beat [L/min].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cardiac_output_l_min: Option<f64>,
    /// Heart-driven runs: aortic-valve volume ∫Q_av dt of the last coupled beat [mL].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stroke_volume_ml: Option<f64>,
}

fn network_inlet() -> String {
    "network".into()
}

/// What the 1D side gathered, for [`Summary::from_inputs`].
#[derive(Debug)]
pub(crate) struct Inputs<'a> {
    pub scenario: &'a Scenario,
    pub transport: &'static str,
    pub network: &'a str,
    pub period: f64,
    pub t: &'a [f64],
    pub p_a: &'a [f64],
    pub p_d: &'a [f64],
    pub sensors: SensorSeries<'a>,
    pub q: &'a [f64],
    pub dp_2d: &'a [f64],
    pub rtt_us: Vec<f64>,
    pub windows: u64,
    pub iterations_total: u64,
    pub iterations_max: u32,
    pub partner_timings: u64,
    pub steps_1d: u64,
    pub warmup_change_pa: Option<f64>,
    pub cycle_change_pa: Option<f64>,
    pub cycles: u32,
    pub warmup_wall_s: f64,
    pub coupled_wall_s: f64,
    pub wall_s: f64,
    pub site: &'a LesionSite,
    pub heart: Option<BeatRecord>,
}

/// P_a and P_d at the clinical sensors, and where they are.
#[derive(Debug)]
pub(crate) struct SensorSeries<'a> {
    pub p_a: &'a [f64],
    pub p_d: &'a [f64],
    pub p_a_site: String,
    pub p_d_site: String,
}

/// The `q`-quantile (0–1) of sorted data, nearest rank.
fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let k = ((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
    sorted[k - 1]
}

/// Per-topic counts as a name → count map.
pub(crate) fn counts_map(counts: &[u64; Topic::ALL.len()]) -> BTreeMap<String, u64> {
    Topic::ALL
        .iter()
        .zip(counts)
        .map(|(t, c)| (t.name().to_string(), *c))
        .collect()
}

impl Summary {
    pub(crate) fn from_inputs(i: Inputs<'_>) -> Self {
        let s = i.scenario;
        let mut rtt = i.rtt_us;
        rtt.sort_by(f64::total_cmp);
        let sensors = SensorIndices {
            indices: Indices::new(i.t, i.sensors.p_a, i.sensors.p_d, i.period),
            p_a_site: i.sensors.p_a_site,
            p_d_site: i.sensors.p_d_site,
        };
        let lesion = Indices::new(i.t, i.p_a, i.p_d, i.period);
        let dp_2d_mean = i.dp_2d.iter().sum::<f64>() / i.dp_2d.len().max(1) as f64;
        Summary {
            ffr: lesion.ffr,
            ifr: lesion.ifr,
            ifr_error: lesion.ifr_error,
            q_mean_ml_s: super::waveform::trapezoid_mean(i.t, i.q) / crate::units::ML_M3,
            wave_free_window_s: lesion.wave_free_window_s,
            dp_mean_pa: lesion.dp_mean_pa,
            dp_peak_pa: lesion.dp_peak_pa,
            dp_2d_mean_pa: dp_2d_mean,
            p_a_mean_mmhg: lesion.p_a_mean_mmhg,
            p_d_mean_mmhg: lesion.p_d_mean_mmhg,
            sensors: Some(sensors),
            physiological_state: physiological_state(s),
            exchanges: rtt.len() as u64,
            windows: i.windows,
            iterations_max: i.iterations_max,
            iterations_mean: i.iterations_total as f64 / i.windows.max(1) as f64,
            rtt_median_us: quantile(&rtt, 0.5),
            rtt_p99_us: quantile(&rtt, 0.99),
            wall_time_s: i.wall_s,
            warmup_wall_time_s: i.warmup_wall_s,
            coupled_wall_time_s: i.coupled_wall_s,
            warmup_change_pa: i.warmup_change_pa,
            cycle_change_mmhg: i.cycle_change_pa.map(pa_to_mmhg),
            transport: i.transport.to_string(),
            coupling: s.coupling.scheme.as_str().to_string(),
            one_way: s.coupling.one_way,
            network: i.network.to_string(),
            cycles: i.cycles,
            warmup_cycles: s.run.warmup_cycles,
            window_s: s.coupling.window_s,
            dt_2d_s: s.lesion.dt_s,
            steps_1d: i.steps_1d,
            partner_timings: i.partner_timings,
            lesion_radius_m: i.site.radius,
            lesion_length_m: i.site.length,
            mcap_counts: BTreeMap::new(),
            inlet: s.inlet.kind.as_str().to_string(),
            aortic_systolic_mmhg: i.heart.map(|h| pa_to_mmhg(h.p_sys)),
            aortic_diastolic_mmhg: i.heart.map(|h| pa_to_mmhg(h.p_dia)),
            cardiac_output_l_min: i.heart.map(|h| h.stroke_volume * 1e3 * 60.0 / i.period),
            stroke_volume_ml: i.heart.map(|h| h.stroke_volume / crate::units::ML_M3),
        }
    }

    /// Writes `path` as pretty JSON (NaN is written as `null`).
    pub fn write(&self, path: &Path) -> Result<(), CosimError> {
        let text = serde_json::to_string_pretty(self).expect("a summary always serialises");
        std::fs::write(path, text + "\n").map_err(|source| CosimError::Io {
            path: path.into(),
            source,
        })
    }

    /// Reads a `summary.json`.
    pub fn read(path: &Path) -> Result<Self, CosimError> {
        let text = std::fs::read_to_string(path).map_err(|source| CosimError::Io {
            path: path.into(),
            source,
        })?;
        serde_json::from_str(&text).map_err(|e| CosimError::Setup {
            field: "summary.json",
            detail: format!("{}: {e}", path.display()),
        })
    }

    /// The short table printed at the end of a run.
    pub fn table(&self) -> String {
        let ifr = self.ifr.map_or("n/a".to_string(), |v| format!("{v:.3}"));
        let ffr_label = if self.physiological_state.starts_with("hyperaemia") {
            "FFR (hyperaemia)"
        } else {
            "FFR (rest, Pd/Pa)"
        };
        format!(
            "{:<22} {}\n{:<22} {:.3}\n{:<22} {}\n{:<22} {:.2} mmHg ({:.1} Pa)\n{:<22} {:.1} / {:.1} mmHg\n\
             {:<22} {} ({} windows, {:.2} iterations per window)\n{:<22} {:.1} µs median, {:.1} µs p99\n\
             {:<22} {} / {}{}\n{:<22} {:.2} s\n",
            "network", self.network,
            ffr_label, self.ffr,
            "iFR", ifr,
            "mean ΔP", pa_to_mmhg(self.dp_mean_pa), self.dp_mean_pa,
            "mean Pa / Pd", self.p_a_mean_mmhg, self.p_d_mean_mmhg,
            "exchanges", self.exchanges, self.windows, self.iterations_mean,
            "round trip", self.rtt_median_us, self.rtt_p99_us,
            "transport / coupling", self.transport, self.coupling,
            if self.one_way { " (one-way)" } else { "" },
            "wall time", self.wall_time_s,
        ) + &format!(
            "{:<22} {}{}\n",
            "coupled cycles",
            self.cycles,
            self.cycle_change_mmhg.map_or(String::new(), |c| format!(
                " (last two differ by {c:.1e} mmHg)"
            )),
        ) + &match (
            self.aortic_systolic_mmhg,
            self.aortic_diastolic_mmhg,
            self.stroke_volume_ml,
            self.cardiac_output_l_min,
        ) {
            (Some(sys), Some(dia), Some(sv), Some(co)) => format!(
                "{:<22} {sys:.1} / {dia:.1} mmHg, stroke volume {sv:.1} mL, {co:.2} L/min\n",
                "heart (aortic root)"
            ),
            _ => String::new(),
        } + &self.sensors.as_ref().map_or(String::new(), |c| {
            let f = &c.indices;
            format!(
                "{:<22} FFR {:.3}, iFR {}, mean ΔP {:.2} mmHg, Pa / Pd {:.1} / {:.1} mmHg\n{:<22} Pa {}\n{:<22} Pd {}\n",
                "clinical sensors", f.ffr, f.ifr.map_or("n/a".to_string(), |v| format!("{v:.3}")),
                pa_to_mmhg(f.dp_mean_pa), f.p_a_mean_mmhg, f.p_d_mean_mmhg,
                "", c.p_a_site,
                "", c.p_d_site,
            )
        })
    }
}
