//! The clinical run of `hemocosim run`: one patient's coupled co-simulation at rest and in
//! hyperaemia, read as a pressure-wire study is read.
//!
//! The pieces, in the order of a run:
//! 1. [`state_scenario`]: the scenario of each state — at rest the network's own outlet
//!    conditions (`network.hyperaemia_factor` cleared), in hyperaemia the coronary
//!    microvascular resistances divided by the scenario's factor ([`DEFAULT_HYPERAEMIA_FACTOR`]
//!    when it gives none);
//! 2. [`run_states`]: each state as one coupled run of [`crate::cosim`] into `DIR/<state>/`
//!    (`run.mcap`, `summary.json`, `waveform.csv`), through a caller-supplied runner (two
//!    processes over iceoryx2 or zenoh, or two threads); with both states, the two runs go at
//!    once with their own run ids, each 2D side assembling on half the cores;
//! 3. [`Checkup::new`]: FFR (hyperaemic whole-beat mean Pd / mean Pa), iFR (resting wave-free
//!    ratio), resting Pd/Pa, mean and peak ΔP of both states, CFR (hyperaemic over resting
//!    mean lesion flow), each index against its cut-off ([`FFR_CUTOFF`], [`IFR_CUTOFF`]) →
//!    `DIR/summary.json`;
//! 4. [`figure::waveforms`]: Pa, Pd and the lesion flow over the last beat of each state, the
//!    resting wave-free window shaded → `DIR/waveforms.png` (and `.svg`).

pub mod figure;

use crate::clinical::{FFR_CUTOFF, IFR_CUTOFF};
use crate::cosim::scenario::LesionGeometry;
use crate::cosim::{CosimError, Scenario, Summary, Waveform};
use crate::stenosis2d::MinimalLumen;
use crate::units::pa_to_mmhg;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The hyperaemia of a clinical run whose scenario gives no `network.hyperaemia_factor`: the
/// coronary microvascular resistances divided by 4 (the study's factor; maximal hyperaemia
/// lowers them 3–5 fold).
pub const DEFAULT_HYPERAEMIA_FACTOR: f64 = 4.0;

/// A physiological state of the clinical run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, clap::ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum State {
    /// The resting circulation: iFR and resting Pd/Pa.
    Rest,
    /// Hyperaemia: FFR.
    Hyperaemia,
}

impl State {
    /// Both states, rest first.
    pub const BOTH: [State; 2] = [State::Rest, State::Hyperaemia];

    /// `rest` or `hyperaemia` (the state's folder and run-id suffix).
    pub fn name(self) -> &'static str {
        match self {
            State::Rest => "rest",
            State::Hyperaemia => "hyperaemia",
        }
    }
}

/// The scenario of `state`: `s` at rest (no hyperaemia factor) or in hyperaemia (its factor,
/// [`DEFAULT_HYPERAEMIA_FACTOR`] when it has none).
pub fn state_scenario(s: &Scenario, state: State) -> Scenario {
    let mut out = s.clone();
    out.network.hyperaemia_factor = match state {
        State::Rest => None,
        State::Hyperaemia => Some(hyperaemia_factor(s)),
    };
    out
}

/// The hyperaemic state's factor: the scenario's, else [`DEFAULT_HYPERAEMIA_FACTOR`].
pub fn hyperaemia_factor(s: &Scenario) -> f64 {
    s.network
        .hyperaemia_factor
        .unwrap_or(DEFAULT_HYPERAEMIA_FACTOR)
}

/// Runs `states` of scenario `s` with `runner(state's scenario, state, folder)` into
/// `out/<state>/`; two states run at once (each scenario's `lesion.threads`, unless given,
/// half of `cores`, at most the co-simulation's default). Returns the summaries in the order of `states`; the first error wins,
/// after every run has ended (each finalises its own recording).
pub fn run_states<F, E>(
    s: &Scenario,
    states: &[State],
    out: &Path,
    cores: usize,
    runner: F,
) -> Result<Vec<Summary>, E>
where
    F: Fn(&Scenario, State, &Path) -> Result<Summary, E> + Sync,
    E: Send,
{
    let max = crate::cosim::setup::MAX_DEFAULT_ASSEMBLY_THREADS;
    let jobs: Vec<(Scenario, State, PathBuf)> = states
        .iter()
        .map(|&st| {
            let mut sc = state_scenario(s, st);
            if states.len() > 1 && sc.lesion.threads.is_none() {
                sc.lesion.threads = Some((cores / states.len()).clamp(1, max) as u32);
            }
            (sc, st, out.join(st.name()))
        })
        .collect();
    let results: Vec<Result<Summary, E>> = std::thread::scope(|scope| {
        let handles: Vec<_> = jobs
            .iter()
            .map(|(sc, st, dir)| {
                let runner = &runner;
                scope.spawn(move || runner(sc, *st, dir))
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("a state's run does not panic"))
            .collect()
    });
    results.into_iter().collect()
}

/// An index against its cut-off.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Graded {
    /// The index (dimensionless).
    pub value: f64,
    /// Its clinical cut-off: at or below it the lesion is functionally significant.
    pub cutoff: f64,
    /// `value ≤ cutoff`.
    pub significant: bool,
}

impl Graded {
    fn new(value: f64, cutoff: f64) -> Self {
        Self {
            value,
            cutoff,
            significant: value <= cutoff,
        }
    }

    /// "0.812 (> 0.80: not significant)".
    pub fn describe(&self) -> String {
        if self.significant {
            format!("{:.3} (≤ {:.2}: significant)", self.value, self.cutoff)
        } else {
            format!("{:.3} (> {:.2}: not significant)", self.value, self.cutoff)
        }
    }
}

/// One state's figures in the clinical summary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StateFigures {
    /// Whole-beat mean Pd / mean Pa.
    pub pd_pa: f64,
    /// Mean P_a and P_d [mmHg].
    pub p_a_mean_mmhg: f64,
    /// See `p_a_mean_mmhg`.
    pub p_d_mean_mmhg: f64,
    /// Mean and peak pressure drop P_a − P_d [mmHg].
    pub dp_mean_mmhg: f64,
    /// See `dp_mean_mmhg`.
    pub dp_peak_mmhg: f64,
    /// Mean flow through the lesion [mL/s].
    pub q_mean_ml_s: f64,
    /// The state's run: its folder's `summary.json`, relative to the run's folder.
    pub summary: String,
    /// Wall time of the state's run [s].
    pub wall_time_s: f64,
}

impl StateFigures {
    fn new(s: &Summary, state: State) -> Self {
        Self {
            pd_pa: s.ffr,
            p_a_mean_mmhg: s.p_a_mean_mmhg,
            p_d_mean_mmhg: s.p_d_mean_mmhg,
            dp_mean_mmhg: pa_to_mmhg(s.dp_mean_pa),
            dp_peak_mmhg: pa_to_mmhg(s.dp_peak_pa),
            q_mean_ml_s: s.q_mean_ml_s,
            summary: format!("{}/summary.json", state.name()),
            wall_time_s: s.wall_time_s,
        }
    }
}

/// The lesion of a clinical run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LesionFigures {
    /// The 1D vessel the 2D model replaces.
    pub vessel: String,
    /// Diameter stenosis 1 − D_min/D_ref of the lesion's outline (the clinical, QCA grading;
    /// for the irregular lesion: of its cosine envelope).
    pub diameter_stenosis: f64,
    /// Area stenosis 1 − A_min/A_ref of the outline.
    pub area_stenosis: f64,
    /// The narrowest lumen of the 2D domain's wall (the irregular ripple cuts below the
    /// envelope's throat beside it), at the runs' lesion radius and length (absent without a
    /// run).
    pub minimal_lumen: Option<MinimalLumen>,
    /// Blood model.
    pub rheology: String,
    /// Smooth or irregular.
    pub geometry: LesionGeometry,
}

/// `DIR/summary.json` of a clinical run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Checkup {
    /// FFR: the hyperaemic whole-beat Pd/Pa, against 0.80 (absent without the hyperaemic run).
    pub ffr: Option<Graded>,
    /// iFR: the resting wave-free ratio, against 0.89 (absent without the resting run, or
    /// when its pressure has no dicrotic notch: `ifr_error`).
    pub ifr: Option<Graded>,
    /// Why `ifr` is absent although the resting run is there.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ifr_error: Option<String>,
    /// Resting whole-beat Pd/Pa (absent without the resting run).
    pub resting_pd_pa: Option<f64>,
    /// Coronary flow reserve of the stenosed vessel: mean lesion flow in hyperaemia over that
    /// at rest (both runs needed).
    pub cfr: Option<f64>,
    /// The hyperaemia factor of the hyperaemic run.
    pub hyperaemia_factor: Option<f64>,
    /// The resting run.
    pub rest: Option<StateFigures>,
    /// The hyperaemic run.
    pub hyperaemia: Option<StateFigures>,
    /// The lesion: where, how severe (by diameter and by area), which blood and shape.
    pub lesion: LesionFigures,
    /// Wall time of the whole clinical run [s].
    pub wall_time_s: f64,
}

impl Checkup {
    /// The clinical summary of the runs `(state, summary)` of scenario `s`.
    pub fn new(s: &Scenario, runs: &[(State, &Summary)], wall_time_s: f64) -> Self {
        let find = |st| runs.iter().find(|(x, _)| *x == st).map(|(_, s)| *s);
        let rest = find(State::Rest);
        let hyp = find(State::Hyperaemia);
        let l = &s.lesion;
        Checkup {
            ffr: hyp.map(|h| Graded::new(h.ffr, FFR_CUTOFF)),
            ifr: rest.and_then(|r| r.ifr.map(|v| Graded::new(v, IFR_CUTOFF))),
            ifr_error: rest.and_then(|r| r.ifr_error.clone()),
            resting_pd_pa: rest.map(|r| r.ffr),
            cfr: match (rest, hyp) {
                (Some(r), Some(h)) if r.q_mean_ml_s > 0.0 => Some(h.q_mean_ml_s / r.q_mean_ml_s),
                _ => None,
            },
            hyperaemia_factor: hyp.map(|_| hyperaemia_factor(s)),
            rest: rest.map(|r| StateFigures::new(r, State::Rest)),
            hyperaemia: hyp.map(|h| StateFigures::new(h, State::Hyperaemia)),
            lesion: LesionFigures {
                vessel: s.network.vessel.clone(),
                diameter_stenosis: s.severity_kind().radius_reduction(l.severity),
                area_stenosis: s.severity_kind().area_reduction(l.severity),
                minimal_lumen: runs.first().map(|(_, run)| {
                    MinimalLumen::of(&crate::cosim::setup::lesion_vessel(
                        s,
                        run.lesion_radius_m,
                        run.lesion_length_m,
                    ))
                }),
                rheology: l.rheology.clone(),
                geometry: l.geometry,
            },
            wall_time_s,
        }
    }

    /// Writes `path` (pretty JSON).
    pub fn write(&self, path: &Path) -> Result<(), CosimError> {
        let text = serde_json::to_string_pretty(self).expect("a checkup always serialises");
        std::fs::write(path, text + "\n").map_err(|source| CosimError::Io {
            path: path.into(),
            source,
        })
    }

    /// The table printed at the end of the run.
    pub fn table(&self) -> String {
        let l = &self.lesion;
        let mut t = format!(
            "{:<27} {:.1} % DS ({:.1} % AS), {}, {}, in {}\n",
            "lesion",
            100.0 * l.diameter_stenosis,
            100.0 * l.area_stenosis,
            l.rheology,
            match l.geometry {
                LesionGeometry::Smooth => "smooth",
                LesionGeometry::Irregular => "irregular",
            },
            l.vessel
        );
        if let Some(m) = &l.minimal_lumen {
            t.push_str(&format!(
                "{:<27} MLD {:.2} mm, MLA {:.2} mm² ({:.1} % DS, {:.1} % AS)\n",
                "minimal lumen",
                m.mld_mm,
                m.mla_mm2,
                100.0 * m.diameter_stenosis,
                100.0 * m.area_stenosis
            ));
        }
        let mut row = |k: &str, v: String| t.push_str(&format!("{k:<27} {v}\n"));
        if let Some(f) = &self.ffr {
            row(
                &format!(
                    "FFR (hyperaemia ×{})",
                    self.hyperaemia_factor.unwrap_or(f64::NAN)
                ),
                f.describe(),
            );
        }
        match (&self.ifr, &self.ifr_error) {
            (Some(i), _) => row("iFR (rest)", i.describe()),
            (None, Some(e)) => row("iFR (rest)", format!("n/a: {e}")),
            _ => {}
        }
        if let Some(p) = self.resting_pd_pa {
            row("resting Pd/Pa", format!("{p:.3}"));
        }
        if let Some(c) = self.cfr {
            row("CFR (lesion flow)", format!("{c:.2}"));
        }
        for (name, f) in [("rest", &self.rest), ("hyperaemia", &self.hyperaemia)] {
            if let Some(f) = f {
                row(
                    &format!("{name}: ΔP mean / peak"),
                    format!("{:.2} / {:.2} mmHg", f.dp_mean_mmhg, f.dp_peak_mmhg),
                );
                row(
                    &format!("{name}: Pa / Pd, Q"),
                    format!(
                        "{:.1} / {:.1} mmHg, {:.2} mL/s",
                        f.p_a_mean_mmhg, f.p_d_mean_mmhg, f.q_mean_ml_s
                    ),
                );
            }
        }
        row("wall time", format!("{:.1} s", self.wall_time_s));
        t
    }
}

/// Reads each state's `waveform.csv` from `dir_of(state)` (`out/<state>/` for a two-state
/// run, `out` for one state) and writes `out/waveforms.png` and `.svg`; returns the PNG's path.
pub fn write_waveforms(
    out: &Path,
    runs: &[(State, &Summary)],
    checkup: &Checkup,
    dir_of: impl Fn(State) -> PathBuf,
) -> Result<PathBuf, CosimError> {
    let mut panels = Vec::with_capacity(runs.len());
    for (st, sum) in runs {
        let w = Waveform::read_csv(&dir_of(*st).join("waveform.csv"))?;
        panels.push(figure::Panel {
            state: *st,
            waveform: w,
            wave_free_s: sum.wave_free_window_s,
        });
    }
    let fig = figure::waveforms(&panels, checkup).map_err(|e| CosimError::Setup {
        field: "waveforms.png",
        detail: e.to_string(),
    })?;
    let [_, png] = fig.write(out).map_err(|e| CosimError::Setup {
        field: "waveforms.png",
        detail: e.to_string(),
    })?;
    Ok(png)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An index exactly at its cut-off is significant (the trials' "≤"); the rest state alone
    /// has iFR and resting Pd/Pa but no FFR or CFR, the hyperaemic one alone the reverse; the
    /// rest state clears the hyperaemia factor and the hyperaemic one keeps the scenario's or
    /// takes the default.
    #[test]
    fn grading_and_partial_runs() {
        assert!(Graded::new(0.80, FFR_CUTOFF).significant);
        assert!(!Graded::new(0.8000001, FFR_CUTOFF).significant);
        assert!(Graded::new(0.89, IFR_CUTOFF)
            .describe()
            .contains("≤ 0.89: significant"));

        let mut s = Scenario::default();
        let factors =
            |s: &Scenario| State::BOTH.map(|st| state_scenario(s, st).network.hyperaemia_factor);
        assert_eq!(factors(&s), [None, Some(DEFAULT_HYPERAEMIA_FACTOR)]);
        s.network.hyperaemia_factor = Some(3.0);
        assert_eq!(factors(&s), [None, Some(3.0)]);

        let json = r#"{"ffr":0.95,"ifr":0.97,"ifr_error":null,"dp_mean_pa":100.0,
            "dp_peak_pa":200.0,"dp_2d_mean_pa":100.0,"p_a_mean_mmhg":90.0,"p_d_mean_mmhg":89.0,
            "physiological_state":"rest","exchanges":1,"windows":1,"iterations_max":1,
            "iterations_mean":1.0,"rtt_median_us":1.0,"rtt_p99_us":1.0,"wall_time_s":1.0,
            "warmup_wall_time_s":0.0,"coupled_wall_time_s":1.0,"warmup_change_pa":null,
            "transport":"in-process","coupling":"explicit","one_way":false,"network":"n",
            "cycles":2,"warmup_cycles":1,"window_s":0.002,"dt_2d_s":0.002,"steps_1d":1,
            "partner_timings":1,"lesion_radius_m":0.0017,"lesion_length_m":0.01,
            "mcap_counts":{},"q_mean_ml_s":1.5}"#;
        let rest: Summary = serde_json::from_str(json).unwrap();
        let mut hyp = rest.clone();
        hyp.ffr = 0.85;
        hyp.q_mean_ml_s = 4.5;
        let only_rest = Checkup::new(&s, &[(State::Rest, &rest)], 1.0);
        assert_eq!(only_rest.ffr, None);
        assert_eq!(only_rest.cfr, None);
        assert_eq!(only_rest.hyperaemia_factor, None);
        assert_eq!(only_rest.resting_pd_pa, Some(0.95));
        assert_eq!(only_rest.ifr.map(|i| i.value), Some(0.97));
        let only_hyp = Checkup::new(&s, &[(State::Hyperaemia, &hyp)], 1.0);
        assert_eq!((only_hyp.ifr, only_hyp.resting_pd_pa), (None, None));
        assert_eq!(only_hyp.hyperaemia_factor, Some(3.0));
        let both = Checkup::new(&s, &[(State::Rest, &rest), (State::Hyperaemia, &hyp)], 1.0);
        assert!((both.cfr.unwrap() - 3.0).abs() < 1e-15);
        assert_eq!(both.ffr.map(|f| f.significant), Some(false));
        assert!(both.table().contains("CFR (lesion flow)"));
    }
}
