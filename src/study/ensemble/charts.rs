//! Figures of an uncertainty and sensitivity ensemble, in the look of the study's figures (its
//! SVG builder, layout, palette and styles; PNG through [`Figure::png`]):
//! - [`sobol_chart`]: the first- and total-order Sobol indices of one output per input, as
//!   grouped bars with their bootstrap intervals as error bars;
//! - [`distribution_chart`]: a histogram of one output over the samples with the clinical
//!   cut-off, the 5/50/95 % percentiles and the fraction of samples at or below the cut-off.
//!
//! [`percentile`] (numpy's default) is shared with the summary: the percentiles drawn are the
//! ones printed.

use super::indices::Index;
use crate::study::output::charts::{
    frame, header, y_axis, CUTOFF_STYLE, LEGEND_X, MAX_BAR_W, MIN_LABELLED_BAR_W, PALETTE, PLOT_X0,
    PLOT_X1, PLOT_Y0, PLOT_Y1, VALUE_LABEL_STYLE,
};
use crate::study::output::svg::Anchor::{self, Middle, Start};
use crate::study::output::svg::{nice_ticks, tick_label, Svg};
use crate::study::output::{
    Figure, StudyOutputError, AXIS_STYLE, FIGURE_HEIGHT, FIGURE_WIDTH, GRID_STYLE,
};

/// Fewest and most histogram bins of [`distribution_chart`].
const MIN_BINS: usize = 8;
const MAX_BINS: usize = 40;
/// Input names are cut to this many characters (with an ellipsis) on the Sobol chart's x axis.
const MAX_NAME_CHARS: usize = 32;
/// Font size of the input names [px].
const NAME_SIZE: f64 = 12.0;
/// Font size of the values above the Sobol bars [px].
const VALUE_SIZE: f64 = 10.0;
/// Long input names are rotated by at least this angle [°].
const MIN_NAME_ROTATION: f64 = 30.0;
/// Centre of the plot's width, where x-axis titles go.
const MID_X: f64 = (PLOT_X0 + PLOT_X1) / 2.0;
const BAR_STYLE: &str = r##"stroke="#333333" stroke-width="0.6""##;
const ERROR_STYLE: &str = r##"stroke="#222222" stroke-width="1.3""##;
const HIST_STYLE: &str =
    r##"fill="#56B4E9" fill-opacity="0.85" stroke="#ffffff" stroke-width="0.8""##;
const PERCENTILE_STYLE: &str = r##"stroke="#333333" stroke-width="1.1""##;
const NOTE_STYLE: &str = r##"fill="#555555""##;

/// The `p`-quantile (`p` in [0, 1], clamped) of ascending `sorted` values by linear
/// interpolation between order statistics: numpy's default method (`"linear"`, Hyndman & Fan
/// type 7), position h = (n − 1) p between x\[⌊h⌋\] and x\[⌊h⌋ + 1\]. NaN for no values.
pub fn percentile(sorted: &[f64], p: f64) -> f64 {
    let Some(last) = sorted.len().checked_sub(1) else {
        return f64::NAN;
    };
    let h = last as f64 * p.clamp(0.0, 1.0);
    let (lo, hi) = (h as usize, (h as usize + 1).min(last)); // h ≥ 0: `as` is the floor
    sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
}

/// Approximate advance width of `text` in DejaVu Sans at `size` px (glyph classes, rounded up).
fn text_width(text: &str, size: f64) -> f64 {
    let em = |c| match c {
        'i' | 'l' | 'j' | '\'' | '|' | '.' | ',' | ':' | ';' | ' ' | '!' => 0.33,
        'f' | 't' | 'r' | '-' | '(' | ')' | '[' | ']' => 0.43,
        'm' | 'w' | 'M' | 'W' | '%' => 0.98,
        '0'..='9' => 0.64,
        'A'..='Z' => 0.74,
        _ => 0.63,
    };
    text.chars().map(em).sum::<f64>() * size
}

/// The widest of `texts` at `size` px, by [`text_width`].
fn max_width(texts: &[String], size: f64) -> f64 {
    let widths = texts.iter().map(|t| text_width(t, size));
    widths.fold(0.0, f64::max)
}

/// A number with the fewest decimals (2 to 6) that show it exactly, e.g. `0.80`, `0.875`.
fn short_number(x: f64) -> String {
    let shows = |d: &usize| format!("{x:.d$}").parse() == Ok(x);
    let decimals = (2..6).find(shows).unwrap_or(6);
    format!("{x:.decimals$}")
}

/// Unrotated text, `size` px, baseline at (x, y).
fn text(svg: &mut Svg, x: f64, y: f64, size: f64, anchor: Anchor, text: &str) {
    svg.text(x, y, size, anchor, 0.0, "", text);
}

/// An error bar at `x` from `y_low` to `y_high` with caps `cap` either side.
fn whisker(svg: &mut Svg, x: f64, y_low: f64, y_high: f64, cap: f64) {
    svg.line(x, y_low, x, y_high, ERROR_STYLE);
    svg.line(x - cap, y_low, x + cap, y_low, ERROR_STYLE);
    svg.line(x - cap, y_high, x + cap, y_high, ERROR_STYLE);
}

/// The key drawn before a legend entry's label: nothing, a box or a line sample in a style, an
/// error bar.
enum Key<'a> {
    Text, // none: a heading or a line of text
    Swatch(&'a str),
    Line(&'a str),
    ErrorBar,
}

/// The legend column at the right of the plot (where the study figures have theirs), filled
/// downwards; `y` is the next entry's baseline.
struct Legend {
    y: f64,
}

impl Legend {
    /// One entry: its key, its label and, unless empty, a smaller grey note under the label.
    fn entry(&mut self, svg: &mut Svg, key: Key, label: &str, note: &str) {
        let (x, y) = (LEGEND_X, self.y);
        let x = match key {
            Key::Text => x,
            Key::Swatch(style) => {
                svg.rect(x, y - 11.0, 16.0, 14.0, style);
                x + 24.0
            }
            Key::Line(style) => {
                svg.line(x, y - 4.0, x + 30.0, y - 4.0, style);
                x + 38.0
            }
            Key::ErrorBar => {
                whisker(svg, x + 8.0, y + 3.0, y - 12.0, 4.0);
                x + 24.0
            }
        };
        text(svg, x, y + 1.0, 13.0, Start, label);
        if !note.is_empty() {
            svg.text(x, y + 17.0, 11.0, Start, 0.0, NOTE_STYLE, note);
        }
        self.y += if note.is_empty() { 22.0 } else { 42.0 };
    }
}

/// The error for a value that is NaN or infinite.
pub(crate) fn non_finite(figure: &str, case: String, quantity: &'static str) -> StudyOutputError {
    let figure = figure.to_owned();
    StudyOutputError::NonFinite {
        figure,
        case,
        quantity,
    }
}

/// No inputs, a count mismatch or a value not finite is an error.
fn check_indices(figure: &str, inputs: &[String], ix: &[Index]) -> Result<(), StudyOutputError> {
    if inputs.is_empty() && ix.is_empty() {
        return Err(StudyOutputError::NoData {
            figure: figure.to_owned(),
        });
    }
    if inputs.len() != ix.len() {
        let (figure, labels, values) = (figure.to_owned(), inputs.len(), ix.len());
        return Err(StudyOutputError::LabelCount {
            figure,
            labels,
            values,
        });
    }
    for (input, ix) in inputs.iter().zip(ix) {
        let values = [ix.first, ix.first_conf, ix.total, ix.total_conf];
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            let quantity = ["S1", "S1 interval", "ST", "ST interval"][i];
            return Err(non_finite(figure, format!("input `{input}`"), quantity));
        }
    }
    Ok(())
}

/// An input name as shown: at most [`MAX_NAME_CHARS`] characters, else cut with an ellipsis.
fn shown_name(name: &str) -> String {
    match name.char_indices().nth(MAX_NAME_CHARS - 1) {
        Some((i, _)) if name.chars().count() > MAX_NAME_CHARS => format!("{}…", &name[..i]),
        _ => name.to_owned(),
    }
}

/// The first-order (S1) and total-order (ST) Sobol indices of one output per input, as grouped
/// bars (S1 first palette colour, ST second) with the bootstrap interval (value ± half-width)
/// as error bars, inputs along x in the order given, values printed above the bars (if wide
/// enough). y from min(0, lowest lower bound) to max(1, highest upper bound), raised to keep
/// the values inside. Names too wide for their group are rotated (30°, steeper for narrow
/// groups) and the plot shortened to fit them; names over 32 characters are cut (…).
///
/// Errors: no inputs ([`StudyOutputError::NoData`]), names and indices differing in number
/// ([`StudyOutputError::LabelCount`]), a value not finite ([`StudyOutputError::NonFinite`]).
pub fn sobol_chart(
    name: &str,
    title: &str,
    inputs: &[String],
    indices: &[Index],
) -> Result<Figure, StudyOutputError> {
    check_indices(name, inputs, indices)?;
    let k = inputs.len();
    // (value, half-width) of S1 and ST per input.
    let pair = |ix: &Index| [(ix.first, ix.first_conf), (ix.total, ix.total_conf)];
    let bars: Vec<[(f64, f64); 2]> = indices.iter().map(pair).collect();
    let all = || bars.iter().flatten().copied();
    let lower = all().map(|(v, c)| v - c.abs()).fold(0.0, f64::min);
    // The top of a bar's whisker, or the zero line: where its value label starts.
    let upper_of = |(v, c): (f64, f64)| (v + c.abs()).max(0.0);
    let upper = all().map(upper_of).fold(0.0, f64::max);

    // x layout: one group per input, its S1 and ST bars side by side.
    let group_w = (PLOT_X1 - PLOT_X0) / k as f64;
    let bar_w = (group_w * 0.36).min(MAX_BAR_W);
    let gap = bar_w * 0.08;
    let names: Vec<String> = inputs.iter().map(|s| shown_name(s)).collect();
    let widest = max_width(&names, NAME_SIZE);
    let rotated = widest > group_w - 8.0;
    // If rotated, names at least 1.25 lines apart measured across them.
    let steep = (1.25 * NAME_SIZE / group_w).min(1.0).asin();
    let rotation = steep.to_degrees().max(MIN_NAME_ROTATION);
    let (sin, cos) = rotation.to_radians().sin_cos();
    let height = f64::from(FIGURE_HEIGHT);
    // Rotated names hang below the plot, clear of the x-axis title (cap height ~11 px) at the
    // bottom: the plot is shortened by what they need beyond the standard margin.
    let (x_title_y, bottom) = if rotated {
        let below = 6.0 + 1.05 * NAME_SIZE * cos + widest * sin;
        (height - 14.0, PLOT_Y1.min(height - 14.0 - 19.0 - below))
    } else {
        (PLOT_Y1 + 50.0, PLOT_Y1)
    };
    let plot_h = bottom - PLOT_Y0;

    // Value labels: horizontal when they fit on a bar, else vertical, else none.
    let labels: Vec<String> = all().map(|(v, _)| format!("{v:.2}")).collect();
    let label_w = max_width(&labels, VALUE_SIZE);
    let upright = label_w <= bar_w;
    let show_values = upright || bar_w >= MIN_LABELLED_BAR_W;
    let headroom = match (show_values, upright) {
        (false, _) => 6.0,
        (true, true) => 6.0 + VALUE_SIZE,
        (true, false) => 6.0 + label_w,
    };
    // A margin under negative bounds, none under a zero one.
    let y_lo = lower - f64::from(lower < 0.0) * 0.03 * (upper - lower);
    // y_hi puts the highest label start `headroom` px under the frame: y_of(upper) = Y0 + headroom.
    let y_hi = ((upper * plot_h - headroom * y_lo) / (plot_h - headroom)).max(1.0);
    let y_of = |v: f64| bottom - (v - y_lo) / (y_hi - y_lo) * plot_h;

    let mut svg = Svg::new(f64::from(FIGURE_WIDTH), height);
    let s = &mut svg;
    header(s, title);
    // Its label is drawn below, centred on this plot's (maybe shortened) height.
    y_axis(s, y_lo, y_hi, &y_of, "");
    let baseline = y_of(0.0);
    let styles = [PALETTE[0], PALETTE[1]].map(|c| format!(r#"fill="{c}" {BAR_STYLE}"#));
    let (mut whiskers, mut tops) = (Vec::with_capacity(2 * k), Vec::with_capacity(2 * k));
    s.open_group("bars");
    for (gi, pair) in bars.iter().enumerate() {
        let x0 = PLOT_X0 + group_w * gi as f64 + (group_w - 2.0 * bar_w - gap) / 2.0;
        for (j, &(v, c)) in pair.iter().enumerate() {
            let x = x0 + j as f64 * (bar_w + gap);
            let (top, h) = (y_of(v.max(0.0)), (y_of(v) - baseline).abs());
            s.rect(x, top, bar_w, h, &styles[j]);
            whiskers.push((x + bar_w / 2.0, y_of(v - c.abs()), y_of(v + c.abs())));
            tops.push((x + bar_w / 2.0, y_of(upper_of((v, c))) - 4.0));
        }
    }
    s.close_group();
    if y_lo < 0.0 {
        s.line(PLOT_X0, baseline, PLOT_X1, baseline, AXIS_STYLE);
    }
    s.open_group("errors");
    for &(x, y_low, y_high) in &whiskers {
        whisker(s, x, y_low, y_high, (bar_w * 0.2).max(2.0));
    }
    s.close_group();
    s.open_group("values");
    for ((x, y), label) in tops.iter().zip(&labels).filter(|_| show_values) {
        let (x, anchor, rotate) = if upright {
            (*x, Middle, 0.0)
        } else {
            (x + 0.35 * VALUE_SIZE, Start, -90.0)
        };
        s.text(x, *y, VALUE_SIZE, anchor, rotate, VALUE_LABEL_STYLE, label);
    }
    s.close_group();
    let frame_style = format!(r#"fill="none" {AXIS_STYLE}"#);
    s.rect(PLOT_X0, PLOT_Y0, PLOT_X1 - PLOT_X0, plot_h, &frame_style);

    s.open_group("inputs");
    for (gi, label) in names.iter().enumerate() {
        let x = PLOT_X0 + group_w * (gi as f64 + 0.5);
        if rotated {
            s.line(x, bottom, x, bottom + 4.0, AXIS_STYLE);
            let y = bottom + 6.0 + 0.8 * NAME_SIZE * cos;
            s.text(x, y, NAME_SIZE, Start, rotation, "", label);
        } else {
            text(s, x, bottom + 20.0, NAME_SIZE, Middle, label);
        }
    }
    s.close_group();
    text(s, MID_X, x_title_y, 15.0, Middle, "Input");
    let mid_y = (PLOT_Y0 + bottom) / 2.0;
    s.text(24.0, mid_y, 15.0, Middle, -90.0, "", "Sobol index [–]");

    s.open_group("legend");
    let mut legend = Legend { y: PLOT_Y0 + 12.0 };
    legend.entry(s, Key::Text, "Sobol index", "");
    for (style, label) in styles.iter().zip(["S1 (first order)", "ST (total order)"]) {
        legend.entry(s, Key::Swatch(style), label, "");
    }
    legend.entry(s, Key::ErrorBar, "bootstrap interval", "");
    s.close_group();
    let (name, svg) = (name.to_owned(), svg.finish());
    Ok(Figure { name, svg })
}

/// Equal-width bins from `lo`: bin i holds the values in [lo + i·width, lo + (i+1)·width), the
/// last bin closed.
struct Histogram {
    lo: f64,
    width: f64,
    counts: Vec<usize>,
}

/// The histogram of ascending finite `sorted` values (at least one) over [min, max]. Bins by
/// the Freedman–Diaconis rule (width 2 IQR n^(−1/3)), or Sturges' ⌈log₂ n⌉ + 1 when the IQR is
/// zero, clamped to 8..=40 bins; values all equal give one bin of width 1 % of max(|v|, 1)
/// centred on them.
fn histogram(sorted: &[f64]) -> Histogram {
    let n = sorted.len();
    let (lo, range) = (sorted[0], sorted[n - 1] - sorted[0]);
    if range <= 0.0 {
        let width = 0.01 * lo.abs().max(1.0);
        return Histogram {
            lo: lo - width / 2.0,
            width,
            counts: vec![n],
        };
    }
    let iqr = percentile(sorted, 0.75) - percentile(sorted, 0.25);
    let raw_bins = if iqr > 0.0 {
        (range / (2.0 * iqr * (n as f64).powf(-1.0 / 3.0))).ceil()
    } else {
        (n as f64).log2().ceil() + 1.0
    };
    let bins = (raw_bins as usize).clamp(MIN_BINS, MAX_BINS);
    let width = range / bins as f64;
    let mut counts = vec![0; bins];
    for v in sorted {
        counts[(((v - lo) / width) as usize).min(bins - 1)] += 1;
    }
    Histogram { lo, width, counts }
}

/// A percentile's line and label: the line's x, the label's centre and baseline, its text.
type Mark = (f64, f64, f64, String);

/// The 5, 50 and 95 % percentiles' marks, labels at the top of the plot stacked in rows where
/// they would overlap; `x_of` maps values to x, `step` is the x axis' tick step.
fn percentile_marks(sorted: &[f64], x_of: &dyn Fn(f64) -> f64, step: f64) -> Vec<Mark> {
    let mut rows: Vec<f64> = Vec::new(); // the right end of each row's last label
    let mut marks = Vec::with_capacity(3);
    for (p, pct) in [(0.05, "5 %"), (0.5, "50 %"), (0.95, "95 %")] {
        let v = percentile(sorted, p);
        let label = format!("{pct}: {}", tick_label(v, step / 10.0));
        let half = text_width(&label, 11.0) / 2.0 + 2.0;
        let x = x_of(v);
        let centre = x.clamp(PLOT_X0 + half, PLOT_X1 - half);
        let row = rows.iter().position(|right| *right + 6.0 <= centre - half);
        let row = row.unwrap_or_else(|| {
            rows.push(f64::NEG_INFINITY);
            rows.len() - 1
        });
        rows[row] = centre + half;
        marks.push((x, centre, PLOT_Y0 + 16.0 + 14.0 * row as f64, label));
    }
    marks
}

/// A histogram of the sample `values` of one output (bins: see below), the 5, 50 and 95 %
/// [`percentile`]s as thin vertical lines labelled with their values at the top of the plot,
/// and, with `cutoff = Some((0.80, "FFR"))` (the cut-off value and the quantity's short name),
/// the cut-off as a dashed red vertical line, named in the legend ("cut-off FFR = 0.80") with
/// the fraction of samples at or below it ("P(FFR ≤ 0.80) = 0.23"). `x_label` names the x axis.
///
/// Bins: Freedman–Diaconis (Sturges for a zero IQR), clamped to 8..=40; all values equal give
/// one narrow bin. Errors: no values ([`StudyOutputError::NoData`]), a value or the cut-off not
/// finite ([`StudyOutputError::NonFinite`]).
pub fn distribution_chart(
    name: &str,
    title: &str,
    x_label: &str,
    values: &[f64],
    cutoff: Option<(f64, &str)>,
) -> Result<Figure, StudyOutputError> {
    if values.is_empty() {
        return Err(StudyOutputError::NoData {
            figure: name.to_owned(),
        });
    }
    if let Some(i) = values.iter().position(|v| !v.is_finite()) {
        return Err(non_finite(name, format!("sample {i}"), "value"));
    }
    if let Some((c, quantity)) = cutoff.filter(|(c, _)| !c.is_finite()) {
        return Err(non_finite(
            name,
            format!("cut-off {c} of {quantity}"),
            "cut-off",
        ));
    }
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let (n, hist) = (sorted.len(), histogram(&sorted));
    let bins = hist.counts.len();
    let hist_hi = hist.lo + hist.width * bins as f64;
    let c = cutoff.map_or(hist.lo, |(c, _)| c);
    let (lo, hi) = (hist.lo.min(c), hist_hi.max(c));
    // One bin (all values equal) is drawn a third of the plot wide at most.
    let pad = (0.04 * (hi - lo)).max(if bins == 1 { hist.width } else { 0.0 });
    let (x_lo, x_hi) = (lo - pad, hi + pad);
    let x_of = |v: f64| PLOT_X0 + (v - x_lo) / (x_hi - x_lo) * (PLOT_X1 - PLOT_X0);
    let (x_step, x_ticks) = nice_ticks(x_lo, x_hi, 8);
    let marks = percentile_marks(&sorted, &x_of, x_step);

    // Bars stay under the percentile labels; counts get whole-number ticks.
    let label_bottom = marks.iter().map(|m| m.2).fold(PLOT_Y0, f64::max) + 8.0;
    let plot_h = PLOT_Y1 - PLOT_Y0;
    let max_count = hist.counts.iter().copied().max().unwrap_or(0) as f64;
    let fill = (PLOT_Y1 - label_bottom) / plot_h;
    let mut y_hi = (max_count / fill).max(max_count * 1.08).max(6.0);
    if (nice_ticks(0.0, y_hi, 6).0 - 2.5).abs() < 1e-9 {
        y_hi = 15.0 * (1.0 + 1e-6); // a step of 2.5 (top in (12, 15]) becomes 5
    }
    let y_of = |v: f64| PLOT_Y1 - v / y_hi * plot_h;

    let mut svg = Svg::new(f64::from(FIGURE_WIDTH), f64::from(FIGURE_HEIGHT));
    let s = &mut svg;
    header(s, title);
    y_axis(s, 0.0, y_hi, &y_of, "Samples per bin");
    for t in &x_ticks {
        let x = x_of(*t);
        s.line(x, PLOT_Y0, x, PLOT_Y1, GRID_STYLE);
        s.line(x, PLOT_Y1, x, PLOT_Y1 + 5.0, AXIS_STYLE);
        text(s, x, PLOT_Y1 + 20.0, 13.0, Middle, &tick_label(*t, x_step));
    }
    text(s, MID_X, PLOT_Y1 + 50.0, 15.0, Middle, x_label);
    s.open_group("histogram");
    for (i, count) in hist.counts.iter().enumerate().filter(|(_, c)| **c > 0) {
        let x0 = x_of(hist.lo + hist.width * i as f64);
        let x1 = x_of(hist.lo + hist.width * (i + 1) as f64);
        let top = y_of(*count as f64);
        s.rect(x0, top, x1 - x0, PLOT_Y1 - top, HIST_STYLE);
    }
    s.close_group();
    if let Some((c, _)) = cutoff {
        s.open_group("cutoff");
        s.line(x_of(c), PLOT_Y0, x_of(c), PLOT_Y1, CUTOFF_STYLE);
        s.close_group();
    }
    // Over the cut-off line; each line starts under the lowest label over it (stacked labels
    // may share its x), so no line crosses a label.
    s.open_group("percentiles");
    for (x, centre, y, label) in &marks {
        let over = |(_, c, _, t): &&Mark| (x - c).abs() <= text_width(t, 11.0) / 2.0 + 2.0;
        let top = marks.iter().filter(over).map(|m| m.2 + 4.0);
        s.line(
            *x,
            top.fold(*y + 4.0, f64::max),
            *x,
            PLOT_Y1,
            PERCENTILE_STYLE,
        );
        s.text(*centre, *y, 11.0, Middle, 0.0, VALUE_LABEL_STYLE, label);
    }
    s.close_group();
    frame(s);

    s.open_group("legend");
    let mut legend = Legend { y: PLOT_Y0 + 12.0 };
    legend.entry(s, Key::Text, "Ensemble", "");
    let plural = |k: usize| if k == 1 { "" } else { "s" };
    // The bin width to three significant digits.
    let decimals = (2.0 - hist.width.log10().floor()).max(0.0) as usize;
    let width = format!("{:.decimals$}", hist.width);
    let note = format!("{bins} bin{}, width {width}", plural(bins));
    let samples = format!("{n} sample{}", plural(n));
    legend.entry(s, Key::Swatch(HIST_STYLE), &samples, &note);
    let key = Key::Line(PERCENTILE_STYLE);
    legend.entry(s, key, "percentiles", "5, 50 and 95 %");
    if let Some((c, quantity)) = cutoff {
        let c_text = short_number(c);
        let label = format!("cut-off {quantity} = {c_text}");
        legend.entry(s, Key::Line(CUTOFF_STYLE), &label, "");
        let below = sorted.iter().filter(|v| **v <= c).count() as f64 / n as f64;
        let p = match format!("{below:.2}").as_str() {
            "0.00" if below > 0.0 => "< 0.01".to_owned(),
            "1.00" if below < 1.0 => "> 0.99".to_owned(),
            s => format!("= {s}"),
        };
        legend.y += 8.0;
        legend.entry(s, Key::Text, &format!("P({quantity} ≤ {c_text}) {p}"), "");
    }
    s.close_group();
    let (name, svg) = (name.to_owned(), svg.finish());
    Ok(Figure { name, svg })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::ensemble::sampling::SplitMix64;
    use StudyOutputError as E;

    /// The lines starting with `<{tag} ` inside `<g id="{id}">` (the whole SVG for "").
    fn elements<'a>(svg: &'a str, id: &str, tag: &str) -> Vec<&'a str> {
        let (open, mut inner) = (format!("<{tag} "), svg);
        if !id.is_empty() {
            let group = svg.split(&format!(r#"<g id="{id}">"#)).nth(1).expect(id);
            inner = group.split("</g>").next().unwrap();
        }
        inner.lines().filter(|l| l.starts_with(&open)).collect()
    }

    /// The numeric attribute `name` of one element's markup.
    fn attr(element: &str, name: &str) -> f64 {
        let value = element.split(&format!(r#" {name}=""#)).nth(1).expect(name);
        value[..value.find('"').unwrap()].parse().unwrap()
    }

    /// The text of a `<text>` element's line.
    fn content(element: &str) -> &str {
        let start = element.find('>').unwrap() + 1;
        &element[start..element.len() - "</text>".len()]
    }

    fn index(first: f64, total: f64, conf: f64) -> Index {
        Index {
            first,
            first_conf: conf,
            total,
            total_conf: conf,
        }
    }

    /// `n` draws of N(mean, sd²), seeded (Box–Muller on SplitMix64).
    fn normal(n: usize, mean: f64, sd: f64, seed: u64) -> Vec<f64> {
        let mut rng = SplitMix64::new(seed);
        let mut draw = || {
            let (u, v) = (1.0 - rng.uniform(), rng.uniform());
            mean + sd * (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
        };
        (0..n).map(|_| draw()).collect()
    }

    /// Against numpy.percentile (default method), worked by hand: [1, 2, 3, 4] at 5 % is
    /// 1 + 0.15 · (2 − 1) = 1.15 (h = 3 · 0.05), at 95 % 3 + 0.85 = 3.85.
    #[test]
    fn percentile_is_numpys_linear_interpolation() {
        let close = |x: &[f64], p: f64, numpy: f64| (percentile(x, p) - numpy).abs() < 1e-12;
        let x = [1.0, 2.0, 3.0, 4.0];
        assert!(close(&x, 0.05, 1.15) && close(&x, 0.5, 2.5) && close(&x, 0.95, 3.85));
        assert!(close(&x, 0.0, 1.0) && close(&x, 1.0, 4.0));
        let y = [10.0, 20.0, 30.0, 40.0, 50.0];
        assert!(close(&y, 0.05, 12.0) && close(&y, 0.5, 30.0) && close(&y, 0.95, 48.0));
        assert!(close(&[0.7, 0.8, 0.9], 0.25, 0.75) && close(&[7.0], 0.3, 7.0));
        assert!(percentile(&[], 0.5).is_nan());
    }

    /// Every input is named, each bar's height is its value times one scale (and 0.6 sits at
    /// 60 % of the 0–1 axis), and each bar has a whisker with two caps.
    #[test]
    fn sobol_bars_are_proportional_with_error_bars() {
        let names = ["severity", "viscosity_scale", "probe_d"];
        let inputs = names.map(String::from);
        let indices = [0.05, 0.04, 0.02].map(|c| index(c * 12.0, c * 14.0, c));
        let fig = sobol_chart("sobol_ffr", "Sobol indices", &inputs, &indices).unwrap();
        let texts = elements(&fig.svg, "inputs", "text");
        assert!(texts.into_iter().map(content).eq(names));
        let rects = elements(&fig.svg, "bars", "rect");
        let values = [0.6, 0.7, 0.48, 0.56, 0.24, 0.28];
        assert_eq!(rects.len(), values.len());
        let scale = (PLOT_Y1 - PLOT_Y0) / 1.0;
        for (r, v) in rects.iter().zip(values) {
            assert!((attr(r, "height") - v * scale).abs() < 0.02, "{r}");
            let bottom = attr(r, "y") + attr(r, "height");
            assert!((bottom - PLOT_Y1).abs() < 0.02, "{r}");
        }
        let lines = elements(&fig.svg, "errors", "line");
        assert_eq!(lines.len(), 3 * values.len());
        // The first whisker spans 0.6 ± 0.05.
        let span = attr(lines[0], "y1") - attr(lines[0], "y2");
        assert!((span - 0.1 * scale).abs() < 0.03, "{}", lines[0]);
        assert!(fig.svg.contains(">0.56</text>"));
        let png = fig.png().unwrap();
        assert!(png.starts_with(b"\x89PNG\r\n\x1a\n") && png.len() > 20_000);
    }

    /// Negative first-order estimates hang below a drawn zero line, and long names are rotated
    /// under a shortened plot.
    #[test]
    fn negative_indices_and_long_names() {
        let inputs = vec!["microvascular_resistance_scale".to_owned(); 8];
        let fig = sobol_chart("s", "t", &inputs, &[index(-0.04, 0.3, 0.05); 8]).unwrap();
        assert!(fig.svg.contains(">-0.04</text>"));
        let names = elements(&fig.svg, "inputs", "text");
        assert!(names.iter().all(|t| t.contains(r#"transform="rotate(30 "#)));
        let frame = fig.svg.lines().rev().find(|l| l.contains(r#"fill="none""#));
        assert!(attr(frame.unwrap(), "height") < PLOT_Y1 - PLOT_Y0);
        // The S1 bar hangs from the zero line the ST bar stands on.
        let rects = elements(&fig.svg, "bars", "rect");
        let zero = attr(rects[1], "y") + attr(rects[1], "height");
        assert!((attr(rects[0], "y") - zero).abs() < 0.02, "{}", rects[0]);
        let lines = elements(&fig.svg, "", "line");
        let on_zero = |l: &&str| l.contains(AXIS_STYLE) && (attr(l, "y1") - zero).abs() < 0.02;
        assert!(lines.iter().any(|l| on_zero(l) && attr(l, "x2") == PLOT_X1));
    }

    /// The counts add up to the number of values, the bins stay within 8..=40 and cover every
    /// value; equal values make one bin, a zero IQR with a spread falls back to Sturges.
    #[test]
    fn histogram_counts_every_value() {
        for n in [1, 2, 7, 300, 5000] {
            let mut v = normal(n, 0.82, 0.05, n as u64);
            v.sort_by(f64::total_cmp);
            let h = histogram(&v);
            assert_eq!(h.counts.iter().sum::<usize>(), n, "n = {n}");
            let top = h.lo + h.width * h.counts.len() as f64;
            assert!(h.lo <= v[0] && v[n - 1] <= top + 1e-12, "n = {n}");
            assert!(n == 1 || (MIN_BINS..=MAX_BINS).contains(&h.counts.len()));
        }
        let h = histogram(&[0.8; 5]);
        assert!(h.counts == [5] && h.lo < 0.8 && h.lo + h.width > 0.8);
        let v: Vec<f64> = std::iter::once(0.5).chain([0.9; 99]).collect();
        assert_eq!(histogram(&v).counts.len(), 8);
    }

    /// The cut-off line is where the x axis puts 0.80 (its tick there), the fraction at or
    /// below it is printed, the percentile lines and bars are drawn.
    #[test]
    fn distribution_cutoff_line_sits_on_the_axis() {
        let values = normal(300, 0.82, 0.05, 5);
        let fig = distribution_chart("f", "t", "x", &values, Some((0.8, "FFR"))).unwrap();
        // 0.80 is one of the x ticks (step 0.05): the line is at that tick.
        let on_axis = |t: &&str| attr(t, "y") == PLOT_Y1 + 20.0 && content(t) == "0.80";
        let texts = elements(&fig.svg, "", "text");
        let tick = texts.into_iter().find(on_axis).unwrap();
        let line = elements(&fig.svg, "cutoff", "line")[0];
        let dx = attr(line, "x1") - attr(tick, "x");
        assert!(dx.abs() < 0.011, "{line} vs {tick}");
        assert_eq!(attr(line, "x1"), attr(line, "x2"));
        let below = values.iter().filter(|v| **v <= 0.8).count() as f64 / 300.0;
        assert!(fig.svg.contains(&format!("P(FFR ≤ 0.80) = {below:.2}")));
        assert_eq!(elements(&fig.svg, "percentiles", "line").len(), 3);
        let mut sorted = values.clone();
        sorted.sort_by(f64::total_cmp);
        let filled = histogram(&sorted).counts.iter().filter(|c| **c > 0).count();
        assert_eq!(elements(&fig.svg, "histogram", "rect").len(), filled);
        let png = fig.png().unwrap();
        assert!(png.starts_with(b"\x89PNG\r\n\x1a\n") && png.len() > 20_000);
        let one = distribution_chart("one", "t", "x", &[0.9; 4], None).unwrap();
        assert_eq!(elements(&one.svg, "histogram", "rect").len(), 1);
        assert!(!one.svg.contains(r#"<g id="cutoff">"#));
    }

    /// No values, non-finite values and mismatched names are errors, not empty figures.
    #[test]
    fn empty_or_non_finite_input_is_an_error() {
        let d = |v: &[f64], c| distribution_chart("d", "t", "x", v, c).unwrap_err();
        assert!(matches!(d(&[], None), E::NoData { .. }));
        let e = d(&[0.8, f64::NAN], None).to_string();
        assert_eq!(e, "d: value of case sample 1 is not finite");
        let infinite = Some((f64::INFINITY, "FFR"));
        assert!(matches!(d(&[0.8], infinite), E::NonFinite { .. }));
        let sobol = |names: &[&str], ix: &[Index]| {
            let names: Vec<String> = names.iter().map(|s| s.to_string()).collect();
            sobol_chart("s", "t", &names, ix).unwrap_err().to_string()
        };
        let (ok, bad) = (index(0.1, 0.2, 0.01), index(0.1, f64::NAN, 0.01));
        assert_eq!(sobol(&[], &[]), "s: no data to plot");
        let e = sobol(&["a", "b"], &[ok, bad]);
        assert_eq!(e, "s: ST of case input `b` is not finite");
        assert_eq!(sobol(&["a", "b"], &[ok]), "s: 2 labels for 1 values");
    }

    /// A realistic ensemble's two figures in /tmp/ensemble-charts, to look at.
    #[test]
    #[ignore = "writes example figures to /tmp/ensemble-charts for inspection"]
    fn render_examples() {
        let dir = std::path::Path::new("/tmp/ensemble-charts");
        std::fs::create_dir_all(dir).unwrap();
        let names = "severity lesion_length_mm hyperaemia_factor microvascular_resistance_scale \
            viscosity_scale inflow_scale heart_rate_bpm probe_d";
        let inputs: Vec<String> = names.split_whitespace().map(String::from).collect();
        let s = [
            0.58, 0.66, 0.12, 0.17, 0.08, 0.12, 0.09, 0.14, 0.02, 0.04, 0.03, 0.05, -0.01, 0.01,
            0.0, 0.002,
        ];
        let indices: Vec<Index> = s.chunks(2).map(|p| index(p[0], p[1], 0.03)).collect();
        let title = "Sobol indices of FFR (N = 1024, 95 % bootstrap)";
        let sobol = sobol_chart("sobol_ffr", title, &inputs, &indices).unwrap();
        let values = normal(300, 0.82, 0.05, 42);
        let (title, cutoff) = ("FFR over the ensemble", Some((0.80, "FFR")));
        let dist = distribution_chart("ffr_distribution", title, "FFR [–]", &values, cutoff);
        sobol.write(dir).unwrap();
        dist.unwrap().write(dir).unwrap();
    }
}
