//! Figures of a patient run in the look of the study's figures (their SVG builder, layout and
//! styles; PNG by [`Figure::png`]): [`tree_figure`], the tree in its principal plane drawn to
//! scale and coloured by a value along it (FFR, pressure …) with its lesions marked, and
//! [`pressure_figure`], mean pressure along one vessel with the lesion's 2D span shaded.
//! Positions along a branch (`s`) are its samples' arc lengths, as in [`Centerline`].

use nalgebra::{Matrix3, Vector3};

use super::centerline::{Branch, Centerline};
use super::outcome::LesionOutcome;
use crate::study::ensemble::charts::non_finite;
use crate::study::output::charts::{
    frame, header, y_axis, CUTOFF_STYLE, LEGEND_X, PALETTE, PLOT_X0, PLOT_X1, PLOT_Y0, PLOT_Y1,
};
use crate::study::output::svg::Anchor::{self, End, Middle, Start};
use crate::study::output::svg::{nice_ticks, tick_label, Svg};
use crate::study::output::{
    Figure, StudyOutputError, AXIS_STYLE, FIGURE_HEIGHT, FIGURE_WIDTH, GRID_STYLE,
};
use crate::units::MM_M;

/// The tree drawing's area [SVG units]: x0, x1, y0, y1 (room left for labels around it).
const AREA: [f64; 4] = [110.0, 660.0, 92.0, 478.0];
/// Thinnest vessel line drawn [px].
const MIN_WIDTH: f64 = 3.0;
/// The dark outline under every vessel, so that light colours stay visible on white.
const CASING: &str = "#3a3a3a";
/// Branches without values.
const NO_DATA: &str = "#b0b0b0";
/// Cut-off red: labels of lesions at or below it, its value on the colour bar.
const RED: &str = r##"fill="#c00000""##;
/// The colour bar: left x, width, top and bottom y.
const BAR: [f64; 4] = [LEGEND_X + 34.0, 22.0, PLOT_Y0 + 34.0, PLOT_Y1 - 96.0];
/// A legend entry's label starts here, right of its key.
const KEY_X: f64 = LEGEND_X + 38.0;
/// The dashed ring around a lesion's minimal lumen.
const RING_STYLE: &str =
    r##"fill="none" stroke="#111111" stroke-width="1.6" stroke-dasharray="5 3""##;
/// The bracket beside the colour bar over the values at or below the cut-off.
const BRACKET_STYLE: &str = r##"stroke="#c00000" stroke-width="2.4""##;
/// The shading of the lesion's span.
const SPAN_STYLE: &str = r##"fill="#c00000" fill-opacity="0.14""##;
/// Labels over the tree: a white halo, spaces kept ("L1  FFR 0.78").
const LABEL_HALO: &str = r#"stroke="white" stroke-width="3" stroke-linejoin="round" paint-order="stroke" xml:space="preserve""#;
/// Viridis at nine equally spaced stops, lo to hi, as 0xRRGGBB.
const VIRIDIS: [u32; 9] = [
    0x440154, 0x472d7b, 0x3b528b, 0x2c728e, 0x21918c, 0x28ae80, 0x5ec962, 0xaddc30, 0xfde725,
];

/// The colour of `v` on the viridis map from `lo` to `hi` (clamped), as `#rrggbb`.
fn colour(v: f64, lo: f64, hi: f64) -> String {
    let t = ((v - lo) / (hi - lo)).clamp(0.0, 1.0) * (VIRIDIS.len() - 1) as f64;
    let k = (t as usize).min(VIRIDIS.len() - 2);
    let (a, b, f) = (VIRIDIS[k], VIRIDIS[k + 1], t - k as f64);
    let channel = |x: u32, i: u32| f64::from((x >> i) & 0xff);
    let c = |i| (channel(a, i) + f * (channel(b, i) - channel(a, i))).round() as u8;
    format!("#{:02x}{:02x}{:02x}", c(16), c(8), c(0))
}

/// Unrotated text, `size` px, baseline at `(x, y)`, with `extra` attributes.
fn text(svg: &mut Svg, (x, y): (f64, f64), size: f64, anchor: Anchor, extra: &str, t: &str) {
    svg.text(x, y, size, anchor, 0.0, extra, t);
}

/// A legend entry's label (13 px) for the key drawn at baseline `y`.
fn key_label(svg: &mut Svg, y: f64, label: &str) {
    text(svg, (KEY_X, y + 1.0), 13.0, Start, "", label);
}

/// A legend entry: a line sample in `style` and its label, at baseline `y`.
fn key_line(svg: &mut Svg, y: f64, style: &str, label: &str) {
    svg.line(LEGEND_X, y - 4.0, LEGEND_X + 30.0, y - 4.0, style);
    key_label(svg, y, label);
}

/// A line from `a` to `b`.
fn line(svg: &mut Svg, a: (f64, f64), b: (f64, f64), style: &str) {
    svg.line(a.0, a.1, b.0, b.1, style);
}

/// The error for unusable input, with the reason.
fn unusable(figure: &str, reason: String) -> StudyOutputError {
    let figure = figure.to_owned();
    StudyOutputError::Waveform { figure, reason }
}

/// Where `x` falls among `n` ≥ 2 ascending abscissae `xs`: the segment (k − 1, k) and the
/// fraction along it, clamped to [0, 1] (held beyond the ends).
fn locate(n: usize, xs: impl Fn(usize) -> f64, x: f64) -> (usize, f64) {
    let k = (1..n - 1).find(|k| xs(*k) > x).unwrap_or(n - 1);
    (k, ((x - xs(k - 1)) / (xs(k) - xs(k - 1))).clamp(0.0, 1.0))
}

/// `y` at `x` on the polyline `pts` (x ascending) by linear interpolation, held beyond the ends.
fn interp(pts: &[(f64, f64)], x: f64) -> f64 {
    if pts.len() < 2 {
        return pts[0].1;
    }
    let (k, f) = locate(pts.len(), |i| pts[i].0, x);
    pts[k - 1].1 + f * (pts[k].1 - pts[k - 1].1)
}

/// The tree projected onto the plane of its two principal axes [mm]: per branch, per sample,
/// (u, v) about the centroid, u along the axis of largest spread. Signs: the ostium (the root's
/// first sample) at u ≤ 0 and v ≥ 0 (left, up), so that the same tree always looks the same.
fn project(c: &Centerline) -> Vec<Vec<(f64, f64)>> {
    let samples = c.branches.iter().flat_map(|b| &b.samples);
    let points: Vec<Vector3<f64>> = samples.map(|p| Vector3::from(p.x)).collect();
    let mean = points.iter().sum::<Vector3<f64>>() / points.len().max(1) as f64;
    let outer = |m: Matrix3<f64>, p: &Vector3<f64>| m + (p - mean) * (p - mean).transpose();
    let eig = points
        .iter()
        .fold(Matrix3::zeros(), outer)
        .symmetric_eigen();
    let mut order = [0, 1, 2];
    order.sort_by(|a, b| eig.eigenvalues[*b].total_cmp(&eig.eigenvalues[*a]));
    let ostium = points.first().map_or(Vector3::zeros(), |p| p - mean);
    let axis = |k: usize, sign: f64| {
        let e: Vector3<f64> = eig.eigenvectors.column(order[k]).into_owned();
        e * sign * e.dot(&ostium).signum()
    };
    let (e1, e2) = (axis(0, -1.0), axis(1, 1.0)); // signum(±0) is ±1: never a zero axis
    let uv = |x: [f64; 3]| {
        let d = Vector3::from(x) - mean;
        (e1.dot(&d) / MM_M, e2.dot(&d) / MM_M)
    };
    let branch = |b: &Branch| b.samples.iter().map(|p| uv(p.x)).collect();
    c.branches.iter().map(branch).collect()
}

/// Position (u, v) [mm] at arc length `s` on branch `b` projected as `uv`.
fn at(b: &Branch, uv: &[(f64, f64)], s: f64) -> (f64, f64) {
    let (k, f) = locate(b.samples.len(), |i| b.samples[i].s, s);
    let (a, c) = (uv[k - 1], uv[k]);
    (a.0 + f * (c.0 - a.0), a.1 + f * (c.1 - a.1))
}

/// `tree`: the tree projected onto the plane of its two principal axes (PCA of all sample
/// positions, largest spread horizontal, equal scales, a "10 mm" bar), each branch drawn to
/// scale (lumen diameter, ≥ 3 px, dark outline) and coloured by its values: `along` holds per
/// branch id (s [m], value) in order of s, interpolated linearly, held beyond the ends; a
/// branch with none is grey, one listed twice takes the later values. Viridis from `lo` (dark
/// purple) to `hi` (yellow), a colour bar titled `value_label` with `cutoff` (e.g. 0.80) as a
/// dashed red line and the values at or below it bracketed. Each lesion: a dashed ring at its
/// minimal lumen (`mld_position_mm` on its branch), its id and FFR if known ("L1  FFR 0.78",
/// red at or below the cut-off). Errors: no branches ([`StudyOutputError::NoData`]); `lo`,
/// `hi`, `cutoff`, a value, a lesion's position or FFR not finite
/// ([`StudyOutputError::NonFinite`]); `hi ≤ lo`, a branch of < 2 samples, values for or a
/// lesion on a branch not in the tree, s decreasing ([`StudyOutputError::Waveform`]).
#[allow(clippy::too_many_arguments)]
pub fn tree_figure(
    name: &str,
    title: &str,
    c: &Centerline,
    along: &[(u32, Vec<(f64, f64)>)],
    lo: f64,
    hi: f64,
    value_label: &str,
    cutoff: Option<f64>,
    lesions: &[LesionOutcome],
) -> Result<Figure, StudyOutputError> {
    // Checks; then per branch the index of its values in `along` (None: drawn grey).
    let e = |reason: String| unusable(name, reason);
    if c.branches.is_empty() {
        let figure = name.to_owned();
        return Err(StudyOutputError::NoData { figure });
    }
    if let Some(b) = c.branches.iter().find(|b| b.samples.len() < 2) {
        return Err(e(format!("branch {} has fewer than 2 samples", b.id)));
    }
    if let Some(v) = [lo, hi].into_iter().chain(cutoff).find(|v| !v.is_finite()) {
        let case = format!("colour range ({v})");
        return Err(non_finite(name, case, "lo, hi, cut-off"));
    }
    if hi <= lo {
        return Err(e(format!("colour range lo {lo} ≥ hi {hi}")));
    }
    let mut values = vec![None; c.branches.len()];
    for (j, (id, pts)) in along.iter().enumerate() {
        let Some(k) = c.branches.iter().position(|b| b.id == *id) else {
            return Err(e(format!("values along branch {id}, not in the tree")));
        };
        let finite = |p: &(f64, f64)| p.0.is_finite() && p.1.is_finite();
        if let Some(i) = pts.iter().position(|p| !finite(p)) {
            return Err(non_finite(name, format!("branch {id} sample {i}"), "value"));
        }
        if let Some(i) = (1..pts.len()).find(|i| pts[*i].0 < pts[i - 1].0) {
            return Err(e(format!("branch {id}: s decreases at sample {i}")));
        }
        values[k] = Some(j).filter(|_| !pts.is_empty()); // a later series replaces one
    }
    for l in lesions {
        if !c.branches.iter().any(|b| b.id == l.branch) {
            let (id, b) = (&l.id, l.branch);
            return Err(e(format!("lesion {id} on branch {b}, not in the tree")));
        }
        if !l.mld_position_mm.is_finite() || l.ffr.is_some_and(|f| !f.is_finite()) {
            let case = format!("lesion {}", l.id);
            return Err(non_finite(name, case, "MLD position or FFR"));
        }
    }
    let uv = project(c);
    let range = |f: fn(&(f64, f64)) -> f64| {
        let all = || uv.iter().flatten().map(f);
        let lo = all().fold(f64::INFINITY, f64::min);
        (lo, all().fold(f64::NEG_INFINITY, f64::max))
    };
    let ((u0, u1), (v0, v1)) = (range(|p| p.0), range(|p| p.1));
    let [x0, x1, y0, y1] = AREA;
    let scale = ((x1 - x0) / (u1 - u0).max(1.0)).min((y1 - y0) / (v1 - v0).max(1.0));
    let cx = (x0 + x1 - (u0 + u1) * scale) / 2.0;
    let cy = (y0 + y1 + (v0 + v1) * scale) / 2.0;
    let px = |(u, v): (f64, f64)| (cx + u * scale, cy - v * scale);
    let width = |r: f64| (2.0 * r / MM_M * scale).max(MIN_WIDTH);

    let mut svg = Svg::new(f64::from(FIGURE_WIDTH), f64::from(FIGURE_HEIGHT));
    let s = &mut svg;
    header(s, title);
    // One piece per pair of samples, coloured at its middle, with round ends: for a smooth
    // radius profile their outline is the lumen's (a narrowing keeps its length).
    let mut pieces = Vec::new();
    for ((b, uv), vals) in c.branches.iter().zip(&uv).zip(&values) {
        for (w, p) in b.samples.windows(2).zip(uv.windows(2)) {
            let mid = (w[0].s + w[1].s) / 2.0;
            let value = |j: usize| colour(interp(&along[j].1, mid), lo, hi);
            let fill = vals.map_or(NO_DATA.to_owned(), value);
            pieces.push((px(p[0]), px(p[1]), width((w[0].r + w[1].r) / 2.0), fill));
        }
    }
    for (casing, id) in [(true, "casing"), (false, "vessels")] {
        s.open_group(id);
        for (a, z, w, fill) in &pieces {
            let (fill, w) = [(&fill[..], *w), (CASING, w + 2.4)][usize::from(casing)];
            let style = format!(r#"stroke="{fill}" stroke-width="{w:.2}" stroke-linecap="round""#);
            line(s, *a, *z, &style);
        }
        s.close_group();
    }
    s.open_group("lesions");
    for l in lesions {
        let k = c.branches.iter().position(|b| b.id == l.branch);
        let k = k.unwrap_or(0); // checked
        let (b, sm) = (&c.branches[k], l.mld_position_mm * MM_M);
        let [(x, y), pa, pz] = [sm, sm - 1e-3, sm + 1e-3].map(|s| px(at(b, &uv[k], s)));
        let ring = b.samples.iter().map(|q| width(q.r)).fold(0.0, f64::max) / 2.0 + 7.0;
        let circle = format!(r#"<circle cx="{x:.2}" cy="{y:.2}" r="{ring:.2}""#);
        s.raw(&format!("{circle} {RING_STYLE}/>"));
        // The label beside the ring, on the vessel's upper side (the normal pointing up).
        let (dx, dy) = (pz.0 - pa.0, pz.1 - pa.1);
        let side = dx.hypot(dy).max(1e-9) * if dx > 0.0 { -1.0 } else { 1.0 };
        let (nx, ny) = (-dy / side, dx / side);
        // Left of the ring: ends there; right: starts there; above or below: centred.
        let anchor = [End, Middle, Start][usize::from(nx > -0.4) + usize::from(nx > 0.4)];
        let at_label = (x + nx * (ring + 6.0), y + ny * (ring + 10.0) + 5.0);
        let ffr = l.ffr.map_or(String::new(), |f| format!("  FFR {f:.2}"));
        let label = format!("{}{ffr}", l.id);
        let red = matches!((l.ffr, cutoff), (Some(f), Some(c)) if f <= c);
        let fill = [r##"fill="#111111""##, RED][usize::from(red)];
        let style = format!("{fill} {LABEL_HALO}");
        text(s, at_label, 14.0, anchor, &style, &label);
    }
    s.close_group();

    s.open_group("scale-bar");
    let (bx, by, bl) = (x0, y1 + 44.0, 10.0 * scale);
    line(s, (bx, by), (bx + bl, by), AXIS_STYLE);
    for x in [bx, bx + bl] {
        line(s, (x, by - 5.0), (x, by + 5.0), AXIS_STYLE);
    }
    text(s, (bx + bl / 2.0, by + 20.0), 13.0, Middle, "", "10 mm");
    s.close_group();

    colour_bar(s, (lo, hi, cutoff), value_label, values.contains(&None));
    let (name, svg) = (name.to_owned(), svg.finish());
    Ok(Figure { name, svg })
}

/// The colour bar of [`tree_figure`] at the right, with its ticks, the cut-off and the keys of
/// the lesion ring and (if `grey`) of branches without values.
fn colour_bar(s: &mut Svg, (lo, hi, cutoff): (f64, f64, Option<f64>), label: &str, grey: bool) {
    /// Bands of the colour bar.
    const STEPS: usize = 96;
    let [bx, bw, top, bottom] = BAR;
    let y_of = |v: f64| bottom - (v - lo) / (hi - lo) * (bottom - top);
    s.open_group("colour-bar");
    text(s, (LEGEND_X, PLOT_Y0 + 14.0), 13.0, Start, "", label);
    let h = (bottom - top) / STEPS as f64;
    for i in 0..STEPS {
        let v = lo + (i as f64 + 0.5) / STEPS as f64 * (hi - lo);
        let fill = format!(r#"fill="{}""#, colour(v, lo, hi));
        // Slightly taller than a step so that no seams show between them.
        s.rect(bx, bottom - (i + 1) as f64 * h, bw, h + 0.6, &fill);
    }
    let outline = format!(r#"fill="none" {AXIS_STYLE}"#);
    s.rect(bx, top, bw, bottom - top, &outline);
    let (step, ticks) = nice_ticks(lo, hi, 5);
    for t in &ticks {
        let (x, y) = (bx + bw, y_of(*t));
        line(s, (x, y), (x + 5.0, y), AXIS_STYLE);
        let label = tick_label(*t, step);
        text(s, (x + 9.0, y + 4.5), 12.0, Start, "", &label);
    }
    let mut y = bottom + 30.0;
    if let Some(c) = cutoff.filter(|c| (lo..=hi).contains(c)) {
        let yc = y_of(c);
        line(s, (bx - 4.0, yc), (bx - 4.0, bottom), BRACKET_STYLE);
        line(s, (bx - 10.0, yc), (bx + bw + 6.0, yc), CUTOFF_STYLE);
        text(s, (bx - 12.0, yc + 4.5), 12.0, End, RED, &format!("{c:.2}"));
        key_line(s, y, CUTOFF_STYLE, &format!("at or below {c:.2}"));
        y += 22.0;
    }
    let (x, yr) = (LEGEND_X + 15.0, y - 4.0);
    let key = format!(r#"<circle cx="{x}" cy="{yr}" r="8" {RING_STYLE}/>"#);
    s.raw(&key);
    key_label(s, y, "lesion, at its MLD");
    if grey {
        y += 22.0;
        let style = format!(r#"fill="{NO_DATA}" stroke="{CASING}""#);
        s.rect(LEGEND_X + 4.0, y - 11.0, 22.0, 14.0, &style);
        key_label(s, y, "no values");
    }
    s.close_group();
}

/// `pressure_<vessel>`: mean pressure [mmHg] along one vessel against distance `s_mm` [mm]
/// from its start, a curve per named series (e.g. "rest", "hyperaemia"; a value per position),
/// the lesion's span `span_mm` [mm] shaded and labelled `lesion_id`, the legend at the right.
///
/// Errors: fewer than two positions or no series ([`StudyOutputError::NoData`]); a position,
/// pressure or the span not finite ([`StudyOutputError::NonFinite`]); positions not increasing,
/// a series of another length ([`StudyOutputError::Waveform`]).
pub fn pressure_figure(
    name: &str,
    title: &str,
    s_mm: &[f64],
    series: &[(&str, Vec<f64>)],
    span_mm: [f64; 2],
    lesion_id: &str,
) -> Result<Figure, StudyOutputError> {
    let e = |reason: String| unusable(name, reason);
    if s_mm.len() < 2 || series.is_empty() {
        let figure = name.to_owned();
        return Err(StudyOutputError::NoData { figure });
    }
    if let Some(i) = s_mm.iter().position(|s| !s.is_finite()) {
        return Err(non_finite(name, format!("position {i}"), "distance"));
    }
    if let Some(i) = (1..s_mm.len()).find(|i| s_mm[*i] <= s_mm[i - 1]) {
        return Err(e(format!("distance does not increase at position {i}")));
    }
    for (label, p) in series {
        let (n, m) = (p.len(), s_mm.len());
        if n != m {
            let reason = format!("series `{label}` has {n} values for {m} positions");
            return Err(e(reason));
        }
        if let Some(i) = p.iter().position(|v| !v.is_finite()) {
            let case = format!("series `{label}` sample {i}");
            return Err(non_finite(name, case, "pressure"));
        }
    }
    if span_mm.iter().any(|v| !v.is_finite()) {
        return Err(non_finite(name, format!("lesion {lesion_id}"), "span"));
    }
    let (x_lo, x_hi) = (s_mm[0], s_mm[s_mm.len() - 1]);
    let all = || series.iter().flat_map(|(_, p)| p.iter().copied());
    let p_min = all().fold(f64::INFINITY, f64::min);
    let p_max = all().fold(f64::NEG_INFINITY, f64::max);
    // A flat pressure still gets a readable axis; room at the top for the lesion's id.
    let spread = if p_max > p_min { p_max - p_min } else { 2.0 };
    let (y_lo, y_hi) = (p_min - 0.08 * spread, p_max + 0.16 * spread);
    let y_of = |v: f64| PLOT_Y1 - (v - y_lo) / (y_hi - y_lo) * (PLOT_Y1 - PLOT_Y0);
    let x_of = |s: f64| PLOT_X0 + (s - x_lo) / (x_hi - x_lo) * (PLOT_X1 - PLOT_X0);

    let mut svg = Svg::new(f64::from(FIGURE_WIDTH), f64::from(FIGURE_HEIGHT));
    let s = &mut svg;
    header(s, title);
    y_axis(s, y_lo, y_hi, &y_of, "Mean pressure [mmHg]");
    let (step, ticks) = nice_ticks(x_lo, x_hi, 8);
    for t in &ticks {
        let x = x_of(*t);
        line(s, (x, PLOT_Y0), (x, PLOT_Y1), GRID_STYLE);
        line(s, (x, PLOT_Y1), (x, PLOT_Y1 + 5.0), AXIS_STYLE);
        let label = tick_label(*t, step);
        text(s, (x, PLOT_Y1 + 20.0), 13.0, Middle, "", &label);
    }
    let x_label = "Distance from the vessel's start s [mm]";
    let mid = (PLOT_X0 + PLOT_X1) / 2.0;
    text(s, (mid, PLOT_Y1 + 50.0), 15.0, Middle, "", x_label);
    let [a, b] = span_mm;
    let (a, b) = (a.min(b).max(x_lo), a.max(b).min(x_hi));
    s.open_group("lesion");
    if a < b {
        let (xa, xb) = (x_of(a), x_of(b));
        s.rect(xa, PLOT_Y0, xb - xa, PLOT_Y1 - PLOT_Y0, SPAN_STYLE);
        let at_label = ((xa + xb) / 2.0, PLOT_Y0 + 20.0);
        text(s, at_label, 14.0, Middle, "", lesion_id);
    }
    s.close_group();
    let stroke = |i: usize, w: f64| {
        let c = PALETTE[i % PALETTE.len()];
        format!(r#"stroke="{c}" stroke-width="{w}" stroke-linejoin="round""#)
    };
    let point = |(x, v): (&f64, &f64)| (x_of(*x), y_of(*v));
    s.open_group("lines");
    for (i, (_, p)) in series.iter().enumerate() {
        let xy: Vec<_> = s_mm.iter().zip(p).map(point).collect();
        s.polyline(&xy, &stroke(i, 2.2));
    }
    s.close_group();
    frame(s);
    s.open_group("legend");
    let mut y = PLOT_Y0 + 12.0;
    for (i, (label, _)) in series.iter().enumerate() {
        key_line(s, y, &stroke(i, 2.6), label);
        y += 22.0;
    }
    y += 12.0;
    s.rect(LEGEND_X, y - 11.0, 30.0, 14.0, SPAN_STYLE);
    key_label(s, y, &format!("lesion {lesion_id} (2D span)"));
    s.close_group();
    let (name, svg) = (name.to_owned(), svg.finish());
    Ok(Figure { name, svg })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::patient::centerline::Sample;
    use StudyOutputError as E;

    /// Root 20 mm along z, LAD 50 mm on from it, a diagonal 30 mm at 40° to the LAD from its
    /// 15 mm, all straight, sampled every 1 mm, in one plane tilted about z; a cosine lesion of
    /// 50 % diameter stenosis on the LAD over 15–25 mm. Branch k's parent is k − 1.
    fn tree() -> Centerline {
        let turn = |a: f64| [0.6 * a.sin(), 0.8 * a.sin(), a.cos()];
        let (lad, fork) = (turn(0.3), 15.0);
        let fork = [fork * lad[0], fork * lad[1], 20.0 + fork * lad[2]];
        // (id, start [mm], direction, length [mm], radius [mm])
        let branches = [
            (1, [0.0; 3], [0.0, 0.0, 1.0], 20.0, 1.9),
            (2, [0.0, 0.0, 20.0], lad, 50.0, 1.5),
            (3, fork, turn(-0.4), 30.0, 1.1),
        ];
        let branch = |(id, from, dir, len, r): (u32, [f64; 3], [f64; 3], f64, f64)| {
            let sample = |s: f64| {
                let x = [0, 1, 2].map(|k| (from[k] + s * dir[k]) * MM_M);
                let dip = ((if id == 2 { s } else { 0.0 } - 20.0) / 5.0).clamp(-1.0, 1.0);
                let r = r * MM_M * (1.0 - 0.25 * (1.0 + (std::f64::consts::PI * dip).cos()));
                Sample { s: s * MM_M, x, r }
            };
            let samples = (0..=len as usize).map(|i| sample(i as f64)).collect();
            let parent = Some(id - 1).filter(|p| *p > 0);
            Branch {
                id,
                parent,
                samples,
            }
        };
        let branches = branches.into_iter().map(branch).collect();
        Centerline { branches }
    }

    /// A lesion on `branch` with its minimal lumen at `mld_mm` and its FFR (other fields from
    /// their serde defaults, so the fixture follows the type).
    fn lesion(id: &str, branch: u32, mld_mm: f64, ffr: Option<f64>) -> LesionOutcome {
        let (a, b) = (mld_mm - 5.0, mld_mm + 5.0);
        serde_json::from_value(serde_json::json!({
            "id": id, "branch": branch, "vessel": format!("branch_{branch}"), "start_mm": a,
            "end_mm": b, "mld_position_mm": mld_mm, "mld_mm": 1.0, "reference_diameter_mm": 3.0,
            "ds": 0.66, "area_stenosis": 0.88, "length_mm": 10.0, "span_mm": [a, b], "ffr": ffr,
        }))
        .unwrap()
    }

    /// The pressure figure of the example LAD: mean pressures [mmHg] at rest and in
    /// hyperaemia, falling across the lesion's span 12–28 mm.
    fn example_pressure() -> Figure {
        let s: Vec<f64> = (0..=100).map(|i| 0.5 * f64::from(i)).collect();
        let drop = |x: f64, dp: f64| dp * ((x - 12.0) / 16.0).clamp(0.0, 1.0);
        let rest = s.iter().map(|x| 92.0 - 0.02 * x - drop(*x, 4.0)).collect();
        let hyp = s.iter().map(|x| 88.0 - 0.05 * x - drop(*x, 21.0)).collect();
        let (series, title) = ([("rest", rest), ("hyperaemia", hyp)], "Mean pressure, LAD");
        let p = pressure_figure("pressure_branch_2", title, &s, &series, [12.0, 28.0], "L1");
        p.unwrap()
    }

    /// The tree figure of the example tree, cut-off 0.80, the LAD coloured by FFR: 1.0,
    /// falling to 0.75 across 15–25 mm; the root at 1.0, the diagonal without values.
    fn example_tree(lesions: &[LesionOutcome]) -> Figure {
        let lad = (0..=50).map(|i| {
            let s = f64::from(i);
            (s * MM_M, 1.0 - 0.25 * ((s - 15.0) / 10.0).clamp(0.0, 1.0))
        });
        let along = [(1, vec![(0.0, 1.0), (0.02, 1.0)]), (2, lad.collect())];
        let (c, title) = (tree(), "FFR along the left coronary tree");
        let (lo, hi, label, cutoff) = (0.7, 1.0, "FFR [–]", Some(0.8));
        let f = tree_figure("tree", title, &c, &along, lo, hi, label, cutoff, lesions);
        f.unwrap()
    }

    /// A tree lying in a (tilted) plane keeps its shape: the distance between every two
    /// samples (so every branch's length) is the 3D one; the ostium is at the upper left.
    #[test]
    fn projection_of_a_planar_tree_keeps_its_shape() {
        let c = tree();
        let (uv, samples) = (
            project(&c).concat(),
            c.branches.iter().flat_map(|b| &b.samples),
        );
        let x: Vec<[f64; 3]> = samples.map(|p| p.x.map(|x| x / MM_M)).collect();
        for i in 0..x.len() {
            for j in 0..i {
                let d3: f64 = (0..3).map(|k| (x[i][k] - x[j][k]).powi(2)).sum();
                let d2 = (uv[i].0 - uv[j].0).hypot(uv[i].1 - uv[j].1);
                assert!((d3.sqrt() - d2).abs() < 1e-9, "samples {i}, {j}: {d2}");
            }
        }
        assert!(uv[0].0 <= 0.0 && uv[0].1 >= 0.0, "ostium at {:?}", uv[0]);
    }

    /// lo maps to viridis' first colour, hi to its last, the middle to its middle; a value
    /// below lo is clamped to lo.
    #[test]
    fn values_map_to_the_ends_of_the_colour_map() {
        assert_eq!(colour(0.7, 0.7, 1.0), "#440154");
        assert_eq!(colour(1.0, 0.7, 1.0), "#fde725");
        assert_eq!(colour(0.85, 0.7, 1.0), "#21918c");
        assert_eq!(colour(0.2, 0.7, 1.0), "#440154");
    }

    /// Every lesion's id is printed, with its FFR when known; a branch without values is grey
    /// and keyed; the cut-off, the scale bar and both ends of the colours are drawn. Both
    /// figures rasterise to real PNGs.
    #[test]
    fn lesions_are_labelled_and_figures_render() {
        let l1 = lesion("L1", 2, 20.0, Some(0.78));
        let fig = example_tree(&[l1, lesion("L2", 3, 12.0, None)]);
        assert!(fig.svg.contains(">L1  FFR 0.78</text>"), "{}", fig.svg);
        assert!(fig.svg.contains(">L2</text>"));
        assert_eq!(fig.svg.matches("<circle ").count(), 3); // two lesions and the key
        assert!(fig.svg.contains(NO_DATA) && fig.svg.contains(">no values</text>"));
        assert!(fig.svg.contains(">0.80</text>") && fig.svg.contains(">10 mm</text>"));
        assert!(fig.svg.contains("#fde725") && fig.svg.contains(&colour(0.75, 0.7, 1.0)));
        let p = example_pressure();
        assert!(p.svg.contains(">L1</text>") && p.svg.contains(">hyperaemia</text>"));
        for fig in [fig, p] {
            let png = fig.png().unwrap();
            let signed = png.starts_with(b"\x89PNG\r\n\x1a\n");
            assert!(signed && png.len() > 10_000, "{}", fig.name);
        }
    }

    /// No data, values not finite and inconsistent input are errors, not empty figures.
    #[test]
    fn empty_or_bad_input_is_an_error() {
        let empty = Centerline { branches: vec![] };
        let t = |c: &Centerline, along: &[(u32, Vec<(f64, f64)>)], lo, l: &[LesionOutcome]| {
            tree_figure("t", "t", c, along, lo, 1.0, "v", None, l).unwrap_err()
        };
        assert!(matches!(t(&empty, &[], 0.7, &[]), E::NoData { .. }));
        let c = tree();
        assert!(matches!(t(&c, &[], f64::NAN, &[]), E::NonFinite { .. }));
        assert!(matches!(t(&c, &[], 1.0, &[]), E::Waveform { .. }));
        let e = t(&c, &[(9, vec![(0.0, 1.0)])], 0.7, &[]).to_string();
        assert_eq!(e, "t: values along branch 9, not in the tree");
        let stray = [lesion("L1", 9, 1.0, None)];
        assert!(matches!(t(&c, &[], 0.7, &stray), E::Waveform { .. }));
        let p = |s: &[f64], series: &[(&str, Vec<f64>)]| {
            pressure_figure("p", "p", s, series, [1.0, 2.0], "L1").unwrap_err()
        };
        assert!(matches!(p(&[], &[("rest", vec![])]), E::NoData { .. }));
        let e = p(&[0.0, 1.0], &[("rest", vec![90.0])]).to_string();
        assert_eq!(e, "p: series `rest` has 1 values for 2 positions");
        let nan = [("rest", vec![90.0, f64::NAN])];
        assert!(matches!(p(&[0.0, 1.0], &nan), E::NonFinite { .. }));
        let flat = [("rest", vec![90.0, 89.0])];
        assert!(matches!(p(&[1.0, 1.0], &flat), E::Waveform { .. }));
    }

    /// The example tree and its LAD's pressures in /tmp/patient-figs, to look at.
    #[test]
    #[ignore = "writes example figures to /tmp/patient-figs for inspection"]
    fn render_examples() {
        let dir = std::path::Path::new("/tmp/patient-figs");
        std::fs::create_dir_all(dir).unwrap();
        let tree = example_tree(&[lesion("L1", 2, 20.0, Some(0.75))]);
        tree.write(dir).unwrap();
        example_pressure().write(dir).unwrap();
    }
}
