//! The study figures: grouped bar charts of FFR, iFR and ΔP (the seed's Figs. 8–10) and the 1D
//! inlet-flow waveforms (the seed's Fig. 5), written as SVG and rasterised to PNG with an
//! embedded font.
//!
//! Layout of a bar chart: one group per severity (ascending), inside it one pair of bars per
//! rheology (smooth solid, irregular hatched, same colour), the clinical cut-off as a dashed
//! horizontal line, the value printed above each bar, the legend at the right.

use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};

use resvg::{tiny_skia, usvg};

use super::svg::{nice_ticks, tick_label, Anchor, Svg, FONT_FAMILY};
use super::types::{percent_label, Geometry, Rheology, StudyCase};
use super::StudyOutputError;
use crate::clinical::{FFR_CUTOFF, IFR_CUTOFF};
use crate::units::ML_M3;

/// Figure width in SVG user units (px at scale 1).
pub const FIGURE_WIDTH: u32 = 960;
/// Figure height in SVG user units.
pub const FIGURE_HEIGHT: u32 = 560;
/// PNGs are rendered at this multiple of the SVG size: 1920 × 1120 px.
pub const PNG_SCALE: u32 = 2;

/// The DejaVu Sans typeface, embedded so that PNG text never depends on the machine's fonts
/// (see `builtin/SOURCE.txt`).
static FONT_TTF: &[u8] = include_bytes!("builtin/DejaVuSans.ttf");

// Plot area and legend position (SVG user units).
pub(crate) const PLOT_X0: f64 = 84.0;
pub(crate) const PLOT_X1: f64 = 748.0;
pub(crate) const PLOT_Y0: f64 = 64.0;
pub(crate) const PLOT_Y1: f64 = 470.0;
pub(crate) const LEGEND_X: f64 = 770.0;
pub(crate) const MAX_BAR_W: f64 = 34.0;
/// Narrower bars (a study with many severities) get no value label: the labels would overlap.
pub(crate) const MIN_LABELLED_BAR_W: f64 = 10.0;

/// Okabe–Ito colours, distinguishable with the common colour-vision deficiencies.
pub(crate) const PALETTE: [&str; 7] = [
    "#0072B2", "#E69F00", "#009E73", "#CC79A7", "#D55E00", "#56B4E9", "#000000",
];

pub(crate) const AXIS_STYLE: &str = r##"stroke="#222222" stroke-width="1.2""##;
pub(crate) const GRID_STYLE: &str = r##"stroke="#dddddd" stroke-width="0.8""##;
pub(crate) const CUTOFF_STYLE: &str =
    r##"stroke="#c00000" stroke-width="1.8" stroke-dasharray="9 5""##;
/// Value labels above bars: a white halo keeps them readable where the cut-off line crosses.
pub(crate) const VALUE_LABEL_STYLE: &str = r##"fill="#333333" stroke="white" stroke-width="2.4" stroke-linejoin="round" paint-order="stroke""##;
const HATCH_DEFS: &str = r#"<defs><pattern id="hatch" patternUnits="userSpaceOnUse" width="6" height="6" patternTransform="rotate(45)"><rect x="0" y="0" width="2.6" height="6" fill="white" fill-opacity="0.8"/></pattern></defs>"#;

fn rheology_colour(r: Rheology) -> &'static str {
    match r {
        Rheology::Newtonian => PALETTE[0],
        Rheology::PowerLaw => PALETTE[1],
        Rheology::CarreauYasuda => PALETTE[2],
        Rheology::Casson => PALETTE[3],
    }
}

/// A finished figure: its file stem (e.g. `fig8_ffr`) and its SVG text.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Figure {
    /// File stem, without extension.
    pub name: String,
    /// The SVG document.
    pub svg: String,
}

impl Figure {
    /// The figure rasterised to PNG, [`PNG_SCALE`] × the SVG size, white background, text in
    /// the embedded font.
    pub fn png(&self) -> Result<Vec<u8>, StudyOutputError> {
        let render = |reason: String| StudyOutputError::Render {
            figure: self.name.clone(),
            reason,
        };
        let opt = usvg::Options {
            font_family: FONT_FAMILY.to_owned(),
            fontdb: font_database(),
            ..usvg::Options::default()
        };
        let tree = usvg::Tree::from_str(&self.svg, &opt).map_err(|e| render(e.to_string()))?;
        let size = tree.size().to_int_size();
        let (w, h) = (size.width() * PNG_SCALE, size.height() * PNG_SCALE);
        let mut pixmap =
            tiny_skia::Pixmap::new(w, h).ok_or_else(|| render(format!("empty size {w}×{h}")))?;
        pixmap.fill(tiny_skia::Color::WHITE);
        let scale = PNG_SCALE as f32;
        resvg::render(
            &tree,
            tiny_skia::Transform::from_scale(scale, scale),
            &mut pixmap.as_mut(),
        );
        pixmap.encode_png().map_err(|e| render(e.to_string()))
    }

    /// Write `<name>.svg` and `<name>.png` into `dir`; returns the two paths.
    pub fn write(&self, dir: &Path) -> Result<[PathBuf; 2], StudyOutputError> {
        let svg_path = dir.join(format!("{}.svg", self.name));
        let png_path = dir.join(format!("{}.png", self.name));
        let png = self.png()?;
        for (path, bytes) in [(&svg_path, self.svg.as_bytes()), (&png_path, &png[..])] {
            std::fs::write(path, bytes).map_err(|source| StudyOutputError::Io {
                file: path.display().to_string(),
                source,
            })?;
        }
        Ok([svg_path, png_path])
    }
}

fn font_database() -> Arc<usvg::fontdb::Database> {
    static DB: OnceLock<Arc<usvg::fontdb::Database>> = OnceLock::new();
    DB.get_or_init(|| {
        let mut db = usvg::fontdb::Database::new();
        db.load_font_data(FONT_TTF.to_vec());
        db.set_sans_serif_family(FONT_FAMILY);
        Arc::new(db)
    })
    .clone()
}

/// The seed's Fig. 8: FFR per severity, rheology and geometry, with the 0.80 cut-off.
pub fn fig8_ffr(cases: &[StudyCase]) -> Result<Figure, StudyOutputError> {
    bar_chart(
        &BarSpec {
            name: "fig8_ffr",
            quantity: "FFR",
            title: "Fig. 8 – Fractional flow reserve, smooth vs irregular lesions",
            y_label: "FFR [–]",
            value: |c| c.ffr,
            decimals: 3,
            cutoff: Some((FFR_CUTOFF, format!("cut-off FFR = {FFR_CUTOFF:.2}"))),
        },
        cases,
    )
}

/// The seed's Fig. 9: iFR per severity, rheology and geometry, with the 0.89 cut-off.
pub fn fig9_ifr(cases: &[StudyCase]) -> Result<Figure, StudyOutputError> {
    bar_chart(
        &BarSpec {
            name: "fig9_ifr",
            quantity: "iFR",
            title: "Fig. 9 – Instantaneous wave-free ratio, smooth vs irregular lesions",
            y_label: "iFR [–]",
            value: |c| c.ifr,
            decimals: 3,
            cutoff: Some((IFR_CUTOFF, format!("cut-off iFR = {IFR_CUTOFF:.2}"))),
        },
        cases,
    )
}

/// The seed's Fig. 10: mean pressure drop ΔP = P_a − P_d per severity, rheology and geometry.
pub fn fig10_dp(cases: &[StudyCase]) -> Result<Figure, StudyOutputError> {
    bar_chart(
        &BarSpec {
            name: "fig10_dp",
            quantity: "ΔP",
            title: "Fig. 10 – Mean pressure drop across the lesion, smooth vs irregular",
            y_label: "Mean pressure drop ΔP [mmHg]",
            value: |c| c.dp_mean_mmhg,
            decimals: 1,
            cutoff: None,
        },
        cases,
    )
}

struct BarSpec {
    name: &'static str,
    quantity: &'static str,
    title: &'static str,
    y_label: &'static str,
    value: fn(&StudyCase) -> f64,
    decimals: usize,
    cutoff: Option<(f64, String)>,
}

fn bar_chart(spec: &BarSpec, cases: &[StudyCase]) -> Result<Figure, StudyOutputError> {
    let figure = spec.name;
    let first = cases.first().ok_or(StudyOutputError::NoData {
        figure: figure.to_owned(),
    })?;
    let kind = first.severity_kind;
    if let Some(c) = cases.iter().find(|c| c.severity_kind != kind) {
        return Err(StudyOutputError::MixedSeverityKinds {
            figure: figure.to_owned(),
            first: kind,
            other: c.severity_kind,
        });
    }
    for (i, c) in cases.iter().enumerate() {
        let v = (spec.value)(c);
        if !v.is_finite() || !c.severity.is_finite() {
            return Err(StudyOutputError::NonFinite {
                figure: figure.to_owned(),
                case: describe(c),
                quantity: spec.quantity,
            });
        }
        if cases[..i].iter().any(|d| same_case(c, d)) {
            return Err(StudyOutputError::DuplicateCase {
                figure: figure.to_owned(),
                case: describe(c),
            });
        }
    }
    let mut severities: Vec<f64> = cases.iter().map(|c| c.severity).collect();
    severities.sort_by(f64::total_cmp);
    severities.dedup();
    let rheologies: Vec<Rheology> = Rheology::ALL
        .iter()
        .copied()
        .filter(|r| cases.iter().any(|c| c.rheology == *r))
        .collect();
    let geometries: Vec<Geometry> = Geometry::ALL
        .iter()
        .copied()
        .filter(|g| cases.iter().any(|c| c.geometry == *g))
        .collect();

    let max_value = cases
        .iter()
        .map(spec.value)
        .chain(spec.cutoff.as_ref().map(|(c, _)| *c))
        .fold(0.0_f64, f64::max);
    let min_value = cases.iter().map(spec.value).fold(0.0_f64, f64::min);
    let span = (max_value - min_value).max(f64::MIN_POSITIVE);
    let y_lo = if min_value < 0.0 {
        min_value - 0.12 * span
    } else {
        0.0
    };
    let y_hi = if max_value > 0.0 {
        max_value + 0.14 * span
    } else {
        1.0
    };
    let y_of = |v: f64| PLOT_Y1 - (v - y_lo) / (y_hi - y_lo) * (PLOT_Y1 - PLOT_Y0);

    let mut svg = Svg::new(f64::from(FIGURE_WIDTH), f64::from(FIGURE_HEIGHT));
    svg.raw(HATCH_DEFS);
    let title = format!("{} (severity by {})", spec.title, kind.label());
    header(&mut svg, &title);
    y_axis(&mut svg, y_lo, y_hi, &y_of, spec.y_label);

    // Bars.
    let group_w = (PLOT_X1 - PLOT_X0) / severities.len() as f64;
    let pair_gap = 0.35;
    let slots =
        (rheologies.len() * geometries.len()) as f64 + pair_gap * (rheologies.len() as f64 - 1.0);
    // Bars no wider than MAX_BAR_W, so a small study does not draw slabs.
    let bar_w = (group_w * 0.82 / slots).min(MAX_BAR_W);
    let inner = bar_w * slots;
    let baseline = y_of(0.0);
    // (x, y, value): drawn after the cut-off line so that they stay legible over it.
    let mut value_labels: Vec<(f64, f64, f64)> = Vec::with_capacity(cases.len());
    svg.open_group("bars");
    for (gi, s) in severities.iter().enumerate() {
        let gx = PLOT_X0 + group_w * gi as f64 + (group_w - inner) / 2.0;
        for (ri, r) in rheologies.iter().enumerate() {
            for (k, g) in geometries.iter().enumerate() {
                let Some(c) = cases
                    .iter()
                    .find(|c| c.severity == *s && c.rheology == *r && c.geometry == *g)
                else {
                    continue;
                };
                let v = (spec.value)(c);
                let x = gx + bar_w * ((ri * geometries.len() + k) as f64 + pair_gap * ri as f64);
                let (top, h) = if v >= 0.0 {
                    (y_of(v), baseline - y_of(v))
                } else {
                    (baseline, y_of(v) - baseline)
                };
                let colour = rheology_colour(*r);
                svg.rect(
                    x,
                    top,
                    bar_w,
                    h,
                    &format!(r##"fill="{colour}" stroke="#333333" stroke-width="0.6""##),
                );
                if *g == Geometry::Irregular {
                    svg.rect(x, top, bar_w, h, r#"fill="url(#hatch)""#);
                }
                let label_y = if v >= 0.0 { top - 4.0 } else { top + h + 4.0 };
                if bar_w >= MIN_LABELLED_BAR_W {
                    value_labels.push((x + bar_w / 2.0 + 3.2, label_y, v));
                }
            }
        }
        svg.text(
            PLOT_X0 + group_w * (gi as f64 + 0.5),
            PLOT_Y1 + 22.0,
            14.0,
            Anchor::Middle,
            0.0,
            "",
            &percent_label(*s),
        );
    }
    svg.close_group();
    if y_lo < 0.0 {
        svg.line(PLOT_X0, baseline, PLOT_X1, baseline, AXIS_STYLE);
    }
    svg.text(
        (PLOT_X0 + PLOT_X1) / 2.0,
        PLOT_Y1 + 50.0,
        15.0,
        Anchor::Middle,
        0.0,
        "",
        &format!("Stenosis severity ({})", kind.label()),
    );

    // Cut-off line.
    if let Some((cutoff, _)) = &spec.cutoff {
        let y = y_of(*cutoff);
        svg.open_group("cutoff");
        svg.line(PLOT_X0, y, PLOT_X1, y, CUTOFF_STYLE);
        svg.close_group();
    }
    svg.open_group("values");
    for (x, y, v) in value_labels {
        svg.text(
            x,
            y,
            9.0,
            if v >= 0.0 { Anchor::Start } else { Anchor::End },
            -90.0,
            VALUE_LABEL_STYLE,
            &format!("{:.*}", spec.decimals, v),
        );
    }
    svg.close_group();
    frame(&mut svg);

    // Legend.
    svg.open_group("legend");
    let mut y = PLOT_Y0 + 8.0;
    svg.text(LEGEND_X, y + 4.0, 13.0, Anchor::Start, 0.0, "", "Rheology");
    y += 22.0;
    for r in &rheologies {
        let colour = rheology_colour(*r);
        svg.rect(
            LEGEND_X,
            y - 11.0,
            16.0,
            14.0,
            &format!(r##"fill="{colour}" stroke="#333333" stroke-width="0.6""##),
        );
        svg.text(
            LEGEND_X + 24.0,
            y + 1.0,
            13.0,
            Anchor::Start,
            0.0,
            "",
            r.label(),
        );
        y += 22.0;
    }
    y += 12.0;
    svg.text(LEGEND_X, y + 4.0, 13.0, Anchor::Start, 0.0, "", "Lesion");
    y += 22.0;
    for g in &geometries {
        svg.rect(
            LEGEND_X,
            y - 11.0,
            16.0,
            14.0,
            r##"fill="#777777" stroke="#333333" stroke-width="0.6""##,
        );
        if *g == Geometry::Irregular {
            svg.rect(LEGEND_X, y - 11.0, 16.0, 14.0, r#"fill="url(#hatch)""#);
        }
        svg.text(
            LEGEND_X + 24.0,
            y + 1.0,
            13.0,
            Anchor::Start,
            0.0,
            "",
            g.label(),
        );
        y += 22.0;
    }
    if let Some((_, label)) = &spec.cutoff {
        y += 12.0;
        svg.line(LEGEND_X, y - 4.0, LEGEND_X + 30.0, y - 4.0, CUTOFF_STYLE);
        svg.text(
            LEGEND_X + 38.0,
            y + 1.0,
            13.0,
            Anchor::Start,
            0.0,
            "",
            label,
        );
        svg.text(
            LEGEND_X + 38.0,
            y + 18.0,
            11.0,
            Anchor::Start,
            0.0,
            r##"fill="#555555""##,
            "(at or below: significant)",
        );
    }
    svg.close_group();
    Ok(Figure {
        name: figure.to_owned(),
        svg: svg.finish(),
    })
}

/// The seed's Fig. 5: the lesion inlet flow Q(t) from the 1D network over one cardiac cycle, one
/// line per series (e.g. per severity).
///
/// Each series is `(label, samples)` with samples `(t [s], Q [m³/s])`, t increasing; it is
/// plotted against the time since its first sample, in mL/s.
pub fn fig5_waveforms<L: AsRef<str>>(
    series: &[(L, Vec<(f64, f64)>)],
) -> Result<Figure, StudyOutputError> {
    const NAME: &str = "fig5_waveforms";
    let err = |reason: String| StudyOutputError::Waveform {
        figure: NAME.to_owned(),
        reason,
    };
    if series.iter().all(|(_, s)| s.is_empty()) {
        return Err(StudyOutputError::NoData {
            figure: NAME.to_owned(),
        });
    }
    let mut curves: Vec<(&str, Vec<(f64, f64)>)> = Vec::with_capacity(series.len());
    for (label, samples) in series {
        let label = label.as_ref();
        if samples.len() < 2 {
            return Err(err(format!("series `{label}` has fewer than 2 samples")));
        }
        let t0 = samples[0].0;
        let mut pts = Vec::with_capacity(samples.len());
        for (i, (t, q)) in samples.iter().enumerate() {
            if !t.is_finite() || !q.is_finite() {
                return Err(err(format!("series `{label}` sample {i} is not finite")));
            }
            if i > 0 && *t <= samples[i - 1].0 {
                return Err(err(format!(
                    "series `{label}`: time does not increase at sample {i}"
                )));
            }
            pts.push((t - t0, q / ML_M3));
        }
        curves.push((label, pts));
    }
    let t_hi = curves
        .iter()
        .filter_map(|(_, p)| p.last().map(|x| x.0))
        .fold(0.0, f64::max);
    let q_max = curves
        .iter()
        .flat_map(|(_, p)| p.iter().map(|x| x.1))
        .fold(0.0_f64, f64::max);
    let q_min = curves
        .iter()
        .flat_map(|(_, p)| p.iter().map(|x| x.1))
        .fold(0.0_f64, f64::min);
    // All-zero flow still gets a readable 0–1 mL/s axis.
    let span = if q_max > q_min { q_max - q_min } else { 1.0 };
    let y_lo = if q_min < 0.0 {
        q_min - 0.06 * span
    } else {
        0.0
    };
    let y_hi = if q_max > q_min {
        q_max + 0.08 * span
    } else {
        q_max + span
    };
    let y_of = |v: f64| PLOT_Y1 - (v - y_lo) / (y_hi - y_lo) * (PLOT_Y1 - PLOT_Y0);
    let x_of = |t: f64| PLOT_X0 + t / t_hi * (PLOT_X1 - PLOT_X0);

    let mut svg = Svg::new(f64::from(FIGURE_WIDTH), f64::from(FIGURE_HEIGHT));
    header(
        &mut svg,
        "Fig. 5 – Lesion inlet flow from the 1D network over one cardiac cycle",
    );
    y_axis(&mut svg, y_lo, y_hi, &y_of, "Inlet flow Q [mL/s]");
    let (step, ticks) = nice_ticks(0.0, t_hi, 8);
    for t in &ticks {
        let x = x_of(*t);
        svg.line(x, PLOT_Y0, x, PLOT_Y1, GRID_STYLE);
        svg.line(x, PLOT_Y1, x, PLOT_Y1 + 5.0, AXIS_STYLE);
        svg.text(
            x,
            PLOT_Y1 + 20.0,
            13.0,
            Anchor::Middle,
            0.0,
            "",
            &tick_label(*t, step),
        );
    }
    svg.text(
        (PLOT_X0 + PLOT_X1) / 2.0,
        PLOT_Y1 + 50.0,
        15.0,
        Anchor::Middle,
        0.0,
        "",
        "Time in the cardiac cycle t [s]",
    );
    if y_lo < 0.0 {
        svg.line(PLOT_X0, y_of(0.0), PLOT_X1, y_of(0.0), AXIS_STYLE);
    }
    svg.open_group("lines");
    for (i, (_, pts)) in curves.iter().enumerate() {
        let xy: Vec<(f64, f64)> = pts.iter().map(|(t, q)| (x_of(*t), y_of(*q))).collect();
        svg.polyline(
            &xy,
            &format!(
                r#"stroke="{}" stroke-width="2.2" stroke-linejoin="round""#,
                PALETTE[i % PALETTE.len()]
            ),
        );
    }
    svg.close_group();
    frame(&mut svg);
    svg.open_group("legend");
    let mut y = PLOT_Y0 + 8.0;
    svg.text(LEGEND_X, y + 4.0, 13.0, Anchor::Start, 0.0, "", "Severity");
    y += 24.0;
    for (i, (label, _)) in curves.iter().enumerate() {
        svg.line(
            LEGEND_X,
            y - 4.0,
            LEGEND_X + 30.0,
            y - 4.0,
            &format!(
                r#"stroke="{}" stroke-width="2.6""#,
                PALETTE[i % PALETTE.len()]
            ),
        );
        svg.text(
            LEGEND_X + 38.0,
            y + 1.0,
            13.0,
            Anchor::Start,
            0.0,
            "",
            label,
        );
        y += 22.0;
    }
    svg.close_group();
    Ok(Figure {
        name: NAME.to_owned(),
        svg: svg.finish(),
    })
}

pub(crate) fn header(svg: &mut Svg, title: &str) {
    svg.text(
        f64::from(FIGURE_WIDTH) / 2.0,
        34.0,
        17.0,
        Anchor::Middle,
        0.0,
        r#"id="title""#,
        title,
    );
}

pub(crate) fn y_axis(svg: &mut Svg, lo: f64, hi: f64, y_of: &dyn Fn(f64) -> f64, label: &str) {
    let (step, ticks) = nice_ticks(lo, hi, 6);
    for v in &ticks {
        let y = y_of(*v);
        svg.line(PLOT_X0, y, PLOT_X1, y, GRID_STYLE);
        svg.line(PLOT_X0 - 5.0, y, PLOT_X0, y, AXIS_STYLE);
        svg.text(
            PLOT_X0 - 9.0,
            y + 4.5,
            13.0,
            Anchor::End,
            0.0,
            "",
            &tick_label(*v, step),
        );
    }
    let mid = (PLOT_Y0 + PLOT_Y1) / 2.0;
    svg.text(24.0, mid, 15.0, Anchor::Middle, -90.0, "", label);
}

pub(crate) fn frame(svg: &mut Svg) {
    svg.rect(
        PLOT_X0,
        PLOT_Y0,
        PLOT_X1 - PLOT_X0,
        PLOT_Y1 - PLOT_Y0,
        r##"fill="none" stroke="#222222" stroke-width="1.2""##,
    );
}

fn same_case(a: &StudyCase, b: &StudyCase) -> bool {
    a.key() == b.key()
}

pub(crate) fn describe(c: &StudyCase) -> String {
    format!(
        "severity {} ({}), {}, {}",
        c.severity, c.severity_kind, c.rheology, c.geometry
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::output::SeverityKind;

    fn case(severity: f64, rheology: Rheology, geometry: Geometry, dp: f64) -> StudyCase {
        StudyCase {
            severity,
            severity_kind: SeverityKind::Diameter,
            rheology,
            geometry,
            ffr: 0.9,
            ifr: 0.95,
            dp_mean_mmhg: dp,
            dp_peak_mmhg: dp,
            pa_mean_mmhg: 90.0,
            pd_mean_mmhg: 90.0 - dp,
            lumen: crate::study::output::Lumen {
                mld_mm: 1.5,
                mla_mm2: 1.77,
                mld_diameter_stenosis: 0.5,
                mla_area_stenosis: 0.75,
            },
            wall_s: 1.0,
        }
    }

    /// Pressure recovery can make a mean ΔP negative: that bar hangs below a drawn zero line
    /// and the axis reaches below zero.
    #[test]
    fn negative_bars_hang_below_a_zero_line() {
        let cases = [
            case(0.3, Rheology::Casson, Geometry::Smooth, -1.5),
            case(0.3, Rheology::Casson, Geometry::Irregular, 4.0),
        ];
        let fig = fig10_dp(&cases).unwrap();
        assert!(fig.svg.contains("diameter reduction"));
        assert!(fig.svg.contains(">-1.5</text>"));
        assert!(fig.svg.contains(">-2</text>") || fig.svg.contains(">-1</text>"));
        // Only the rheology and geometries present are in the legend.
        assert!(!fig.svg.contains("Newtonian"));
        assert!(fig.svg.contains(">irregular</text>"));
        assert!(fig.png().unwrap().len() > 1000);
    }

    /// Many severities make narrow bars: they are drawn, but unlabelled.
    #[test]
    fn narrow_bars_have_no_value_labels() {
        let mut cases = Vec::new();
        for i in 0..8 {
            for r in Rheology::ALL {
                for g in Geometry::ALL {
                    cases.push(case(0.1 * f64::from(i), *r, *g, 3.0));
                }
            }
        }
        let fig = fig10_dp(&cases).unwrap();
        let values = fig.svg.split(r#"<g id="values">"#).nth(1).unwrap();
        assert!(values.starts_with("\n</g>"), "{}", &values[..200]);
        assert_eq!(fig.svg.matches(r#"fill="url(#hatch)""#).count(), 8 * 4 + 1);
    }

    #[test]
    fn reverse_flow_extends_the_axis_below_zero() {
        let pts: Vec<(f64, f64)> = (0..50)
            .map(|i| (f64::from(i) * 0.02, (f64::from(i) * 0.3).sin() * 1e-6))
            .collect();
        let fig = fig5_waveforms(&[("reverse", pts)]).unwrap();
        let zero = fig5_waveforms(&[("zero", vec![(0.0, 0.0), (1.0, 0.0)])]).unwrap();
        assert!(
            zero.svg.contains(r#"text-anchor="end">1.0</text>"#),
            "{}",
            zero.svg
        );
        assert!(fig.svg.contains(">-1.0</text>") || fig.svg.contains(">-1</text>"));
    }
}
