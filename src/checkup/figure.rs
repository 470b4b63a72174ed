//! `waveforms.png`: P_a, P_d and the lesion flow over the last beat of each state of a clinical
//! run, one column per state (pressures above, flow below), the resting wave-free window
//! shaded, FFR and iFR with their cut-offs in the title.

use super::{Checkup, State};
use crate::cosim::Waveform;
use crate::study::output::svg::{nice_ticks, tick_label, Anchor, Svg};
use crate::study::output::{Figure, StudyOutputError, AXIS_STYLE as AXIS, GRID_STYLE as GRID};
use crate::units::{pa_to_mmhg, ML_M3};

/// One state's column.
#[derive(Debug, Clone)]
pub struct Panel {
    /// The state.
    pub state: State,
    /// Its last beat.
    pub waveform: Waveform,
    /// Its wave-free window from the beat's start [s] (shaded at rest).
    pub wave_free_s: Option<[f64; 2]>,
}

const WIDTH: f64 = 960.0;
const HEIGHT: f64 = 620.0;
const LEFT: f64 = 78.0;
const GAP: f64 = 70.0;
const RIGHT: f64 = 24.0;
const P_TOP: f64 = 92.0;
const P_BOTTOM: f64 = 352.0;
const Q_TOP: f64 = 402.0;
const Q_BOTTOM: f64 = 560.0;
const PA: &str = r##"stroke="#000000" stroke-width="2""##;
const PD: &str = r##"stroke="#0072B2" stroke-width="2""##;
const Q: &str = r##"stroke="#009E73" stroke-width="2""##;
const WINDOW: &str = r##"fill="#E69F00" fill-opacity="0.22" stroke="none""##;

/// One plot box: its pixel frame and the data range it shows.
struct Frame {
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
    t_hi: f64,
    lo: f64,
    hi: f64,
}

impl Frame {
    fn x(&self, t: f64) -> f64 {
        self.x0 + t / self.t_hi * (self.x1 - self.x0)
    }
    fn y(&self, v: f64) -> f64 {
        self.y1 - (v - self.lo) / (self.hi - self.lo) * (self.y1 - self.y0)
    }
    /// Grid, ticks, box and the axis labels.
    fn axes(&self, svg: &mut Svg, y_label: &str, x_label: bool) {
        let (step, ticks) = nice_ticks(self.lo, self.hi, 5);
        for v in &ticks {
            let y = self.y(*v);
            svg.line(self.x0, y, self.x1, y, GRID);
            svg.text(
                self.x0 - 7.0,
                y + 4.0,
                12.0,
                Anchor::End,
                0.0,
                "",
                &tick_label(*v, step),
            );
        }
        let (tstep, tticks) = nice_ticks(0.0, self.t_hi, 6);
        for t in &tticks {
            let x = self.x(*t);
            svg.line(x, self.y0, x, self.y1, GRID);
            svg.line(x, self.y1, x, self.y1 + 4.0, AXIS);
            svg.text(
                x,
                self.y1 + 17.0,
                12.0,
                Anchor::Middle,
                0.0,
                "",
                &tick_label(*t, tstep),
            );
        }
        svg.rect(
            self.x0,
            self.y0,
            self.x1 - self.x0,
            self.y1 - self.y0,
            r##"fill="none" stroke="#222222" stroke-width="1.2""##,
        );
        let mid = (self.y0 + self.y1) / 2.0;
        svg.text(
            self.x0 - 52.0,
            mid,
            13.0,
            Anchor::Middle,
            -90.0,
            "",
            y_label,
        );
        if x_label {
            svg.text(
                (self.x0 + self.x1) / 2.0,
                self.y1 + 38.0,
                13.0,
                Anchor::Middle,
                0.0,
                "",
                "Time in the beat t [s]",
            );
        }
    }
    fn curve(&self, svg: &mut Svg, t: &[f64], v: &[f64], style: &str) {
        let pts: Vec<(f64, f64)> = t
            .iter()
            .zip(v)
            .map(|(t, v)| (self.x(*t), self.y(*v)))
            .collect();
        svg.polyline(&pts, style);
    }
}

/// The wave-free window `[a, b]` (from the beat's start; past the beat's end it is the next
/// beat's, as the detector reads the periodic continuation) as spans inside `[0, period]`.
fn beat_spans([a, b]: [f64; 2], period: f64) -> Vec<(f64, f64)> {
    let width = (b - a).clamp(0.0, period);
    let a = a.rem_euclid(period);
    let b = a + width;
    if b <= period {
        vec![(a, b)]
    } else {
        vec![(a, period), (0.0, b - period)]
    }
}

/// A padded range over `values` (at least `min_span` wide).
fn range(values: impl Iterator<Item = f64>, min_span: f64) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    let span = (hi - lo).max(min_span);
    let mid = 0.5 * (hi + lo);
    (mid - 0.55 * span, mid + 0.55 * span)
}

/// The figure of `panels` (one or two states) with the indices of `checkup` in the title; a
/// panel without two finite samples is an error naming its state.
pub fn waveforms(panels: &[Panel], checkup: &Checkup) -> Result<Figure, StudyOutputError> {
    const NAME: &str = "waveforms";
    for p in panels {
        let w = &p.waveform;
        let finite = w
            .t_s
            .iter()
            .chain(&w.p_a_pa)
            .chain(&w.p_d_pa)
            .chain(&w.q_m3_s)
            .all(|v| v.is_finite());
        if w.t_s.len() < 2 || !finite {
            return Err(StudyOutputError::Waveform {
                figure: NAME.into(),
                reason: format!(
                    "the {} beat has {} samples{}",
                    p.state.name(),
                    w.t_s.len(),
                    if finite { "" } else { ", not all finite" }
                ),
            });
        }
    }
    if panels.is_empty() {
        return Err(StudyOutputError::NoData {
            figure: NAME.into(),
        });
    }
    let mut svg = Svg::new(WIDTH, HEIGHT);
    let mut title = Vec::new();
    if let Some(f) = &checkup.ffr {
        title.push(format!("FFR {}", f.describe()));
    }
    if let Some(i) = &checkup.ifr {
        title.push(format!("iFR {}", i.describe()));
    }
    if let Some(c) = checkup.cfr {
        title.push(format!("CFR {c:.2}"));
    }
    svg.text(
        WIDTH / 2.0,
        30.0,
        17.0,
        Anchor::Middle,
        0.0,
        r#"id="title""#,
        &title.join(" · "),
    );
    let l = &checkup.lesion;
    svg.text(
        WIDTH / 2.0,
        52.0,
        13.0,
        Anchor::Middle,
        0.0,
        r##"fill="#555555""##,
        &format!(
            "{:.0} % diameter ({:.0} % area) stenosis in {}, {} blood; last beat of each state",
            100.0 * l.diameter_stenosis,
            100.0 * l.area_stenosis,
            l.vessel,
            l.rheology
        ),
    );
    // One pressure range and one flow range for all columns, so the states compare by eye.
    let mmhg = |v: &f64| pa_to_mmhg(*v);
    let (p_lo, p_hi) = range(
        panels
            .iter()
            .flat_map(|p| p.waveform.p_a_pa.iter().chain(&p.waveform.p_d_pa).map(mmhg)),
        10.0,
    );
    let (q_lo, q_hi) = range(
        panels
            .iter()
            .flat_map(|p| p.waveform.q_m3_s.iter().map(|q| q / ML_M3)),
        0.5,
    );
    let n = panels.len() as f64;
    let col_w = (WIDTH - LEFT - RIGHT - GAP * (n - 1.0)) / n;
    for (k, p) in panels.iter().enumerate() {
        let w = &p.waveform;
        let x0 = LEFT + k as f64 * (col_w + GAP);
        let t_hi = w.t_s[w.t_s.len() - 1];
        let pf = Frame {
            x0,
            x1: x0 + col_w,
            y0: P_TOP,
            y1: P_BOTTOM,
            t_hi,
            lo: p_lo,
            hi: p_hi,
        };
        let qf = Frame {
            x0,
            x1: x0 + col_w,
            y0: Q_TOP,
            y1: Q_BOTTOM,
            t_hi,
            lo: q_lo,
            hi: q_hi,
        };
        svg.open_group(p.state.name());
        if let (State::Rest, Some(window)) = (p.state, p.wave_free_s) {
            let spans = beat_spans(window, t_hi);
            for &(a, b) in &spans {
                svg.rect(pf.x(a), pf.y0, pf.x(b) - pf.x(a), pf.y1 - pf.y0, WINDOW);
            }
            let (a, b) = spans[0];
            svg.text(
                (pf.x(a) + pf.x(b)) / 2.0,
                pf.y0 + 16.0,
                11.0,
                Anchor::Middle,
                0.0,
                r##"fill="#8a5a00""##,
                "wave-free window",
            );
        }
        pf.axes(&mut svg, "Pressure [mmHg]", false);
        qf.axes(&mut svg, "Lesion flow [mL/s]", true);
        let pa: Vec<f64> = w.p_a_pa.iter().map(mmhg).collect();
        let pd: Vec<f64> = w.p_d_pa.iter().map(mmhg).collect();
        let q: Vec<f64> = w.q_m3_s.iter().map(|q| q / ML_M3).collect();
        pf.curve(&mut svg, &w.t_s, &pa, PA);
        pf.curve(&mut svg, &w.t_s, &pd, PD);
        qf.curve(&mut svg, &w.t_s, &q, Q);
        let heading = match (p.state, checkup.hyperaemia_factor) {
            (State::Hyperaemia, Some(f)) => format!("Hyperaemia (microvascular resistance / {f})"),
            (State::Hyperaemia, None) => "Hyperaemia".to_string(),
            (State::Rest, _) => "Rest".to_string(),
        };
        svg.text(
            x0,
            P_TOP - 10.0,
            14.0,
            Anchor::Start,
            0.0,
            r#"font-weight="bold""#,
            &heading,
        );
        // legend inside the pressure box, top right
        let lx = pf.x1 - 120.0;
        for (j, (label, style)) in [("Pa (proximal)", PA), ("Pd (distal)", PD)]
            .iter()
            .enumerate()
        {
            let y = pf.y0 + 38.0 + 18.0 * j as f64;
            svg.line(lx, y - 4.0, lx + 22.0, y - 4.0, style);
            svg.text(lx + 28.0, y, 12.0, Anchor::Start, 0.0, "", label);
        }
        svg.close_group();
    }
    Ok(Figure {
        name: NAME.to_owned(),
        svg: svg.finish(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A window past the beat's end maps back into the beat; one across the end splits in two.
    #[test]
    fn wave_free_spans_fold_into_the_beat() {
        assert_eq!(beat_spans([1.25, 1.75], 1.0), vec![(0.25, 0.75)]);
        assert_eq!(beat_spans([0.5, 0.75], 1.0), vec![(0.5, 0.75)]);
        let s = beat_spans([0.75, 1.25], 1.0);
        assert_eq!(s, vec![(0.75, 1.0), (0.0, 0.25)]);
    }
}
