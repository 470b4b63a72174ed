//! The report of a patient run: one self-contained HTML page for a clinician or a reviewer,
//! readable offline — the style inline, no script, no font or style sheet fetched, the
//! pictures embedded as `data:image/png;base64,…`.
//!
//! The page, top to bottom: the title (the input file), what FFR and iFR mean here
//! (model-derived, not measured), one sentence per lesion, the lesion table with each index
//! flagged against its cut-off by a marker and a word (never colour alone), the lesions whose
//! runs failed with their error, the tree picture, each lesion's pressure picture, and the
//! inputs used.
//!
//! An index is judged as shown, to two decimals (FFR 0.8049 reads "0.80" and is positive), so
//! the verdict never contradicts the number beside it.

use std::fmt::Write as _;

use super::outcome::{LesionOutcome, PatientSummary};
use crate::study::output::svg::escape;

/// The report page of `summary`: `tree_png` the tree picture (empty: none), `pressure_pngs`
/// each lesion's pressure picture as (lesion id, PNG bytes). All text is HTML-escaped.
pub fn report_html(
    summary: &PatientSummary,
    tree_png: &[u8],
    pressure_pngs: &[(String, Vec<u8>)],
) -> String {
    let mut h = String::with_capacity(
        4096 + 2 * (tree_png.len() + pressure_pngs.iter().map(|p| p.1.len()).sum::<usize>()),
    );
    let input = escape(&summary.input);
    h.push_str("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n");
    h.push_str("<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n");
    let _ = writeln!(h, "<title>FFR / iFR report — {input}</title>");
    h.push_str(STYLE);
    h.push_str("</head>\n<body>\n");
    let _ = writeln!(h, "<h1>FFR / iFR report: <code>{input}</code></h1>");
    note(&mut h, summary);
    findings(&mut h, summary);
    lesion_table(&mut h, summary);
    failures(&mut h, summary);
    pictures(&mut h, summary, tree_png, pressure_pngs);
    inputs(&mut h, summary);
    h.push_str("</body>\n</html>\n");
    h
}

/// The page's style: system fonts only, nothing fetched.
const STYLE: &str = "<style>
body { font-family: system-ui, -apple-system, 'Segoe UI', 'DejaVu Sans', sans-serif;
  margin: 1.5em auto; max-width: 1150px; padding: 0 1em; color: #1a1a1a; background: #fff;
  line-height: 1.45; }
h1 { font-size: 1.5em; border-bottom: 2px solid #1a4d80; padding-bottom: 0.3em; }
h2 { font-size: 1.2em; margin-top: 1.6em; color: #1a4d80; }
table { border-collapse: collapse; margin: 0.5em 0; font-size: 0.88em; }
th, td { border: 1px solid #b0b8c0; padding: 0.3em 0.4em; text-align: right; vertical-align: top; }
th { background: #e8eef4; }
td.text, th.text { text-align: left; }
.wide { overflow-x: auto; }
.note { background: #f4f6f8; border-left: 4px solid #1a4d80; padding: 0.6em 1em; }
.pos { background: #fde2e0; font-weight: bold; }
.neg { background: #e3f2e5; }
.flag { display: block; font-size: 0.85em; white-space: nowrap; }
.error { background: #fff3d6; border-left: 4px solid #b36b00; padding: 0.4em 0.8em; }
figure { margin: 1em 0; }
figure img { max-width: 100%; height: auto; border: 1px solid #d0d6dc; }
figcaption { font-size: 0.9em; color: #444; }
</style>
";

/// What the numbers are: model-derived indices and their cut-offs.
fn note(h: &mut String, s: &PatientSummary) {
    let _ = writeln!(
        h,
        "<p class=\"note\"><strong>About these numbers.</strong> FFR and iFR here are \
         <em>computed by a model</em>, not measured with a pressure wire: a 1D blood-flow \
         network of the coronary tree rebuilt from the centerlines, coupled to a 2D \
         axisymmetric flow model of each lesion, with assumed (not patient-measured) inflow and \
         microvascular resistances. FFR is the mean distal over the mean aortic pressure \
         (P<sub>d</sub>/P<sub>a</sub>) in modelled hyperaemia (the microvascular resistances \
         divided by {}); iFR is P<sub>d</sub>/P<sub>a</sub> at rest over the diastolic \
         wave-free window. Flagged against the usual cut-offs, FFR ≤ {} and iFR ≤ {} \
         (“positive”), judged at two decimals. They depend on the segmentation and the \
         model’s assumptions and are no substitute for a clinical measurement.</p>",
        num(s.settings.hyperaemia_factor, 2),
        num(s.ffr_cutoff, 2),
        num(s.ifr_cutoff, 2),
    );
}

/// One sentence per lesion.
fn findings(h: &mut String, s: &PatientSummary) {
    h.push_str("<h2>Findings</h2>\n");
    if s.lesions.is_empty() {
        h.push_str("<p>No lesion was found in the tree.</p>\n");
        return;
    }
    h.push_str("<ul>\n");
    for l in &s.lesions {
        let _ = writeln!(h, "<li>{}</li>", escape(&sentence(l, s)));
    }
    h.push_str("</ul>\n");
}

/// "L1 on branch 2: 49.9 % DS, FFR 0.78 ≤ 0.80 — functionally significant; iFR 0.86 ≤ 0.89 —
/// positive at rest" (not escaped).
fn sentence(l: &LesionOutcome, s: &PatientSummary) -> String {
    let judge = |name: &str, v: Option<f64>, cutoff: f64, words: [&str; 2]| match v {
        Some(v) => {
            let pos = positive(v, cutoff);
            let (cmp, word) = if pos {
                ("≤", words[0])
            } else {
                (">", words[1])
            };
            format!("{name} {} {cmp} {} — {word}", num(v, 2), num(cutoff, 2))
        }
        None => format!("no {name}"),
    };
    let ffr = ["functionally significant", "not functionally significant"];
    let ifr = ["positive at rest", "negative at rest"];
    let mut t = format!(
        "{} on branch {}: {} % DS, {}; {}",
        l.id,
        l.branch,
        num(100.0 * l.ds, 1),
        judge("FFR", l.ffr, s.ffr_cutoff, ffr),
        judge("iFR", l.ifr, s.ifr_cutoff, ifr),
    );
    let d = l.p_d_distance_mm; // 0: not recorded
    if d > 0.0 && d < s.settings.p_d_distance_mm - 1e-9 {
        let _ = write!(
            t,
            " (P_d read {} mm past it: the tree ends sooner)",
            num(d, 1)
        );
    }
    if let Some(e) = &l.error {
        let _ = write!(t, " (the run failed: {e})");
    }
    t
}

/// An index at or below its cut-off, both taken to two decimals as shown.
fn positive(value: f64, cutoff: f64) -> bool {
    (value * 100.0).round() <= (cutoff * 100.0).round()
}

/// The lesion table's header cells.
const HEADER: &str = "<th class=\"text\">Lesion</th><th>Branch</th>\
    <th>MLD at (extent) [mm]</th><th>Length [mm]</th><th>MLD [mm]</th><th>RD [mm]</th>\
    <th>%DS</th><th>%AS</th><th>FFR</th><th>iFR</th><th>ΔP rest [mmHg]</th>\
    <th>ΔP hyper&shy;aemia [mmHg]</th><th>P<sub>a</sub> hyper&shy;aemia [mmHg]</th>\
    <th>P<sub>d</sub> hyper&shy;aemia [mmHg]</th>";

/// The lesion table.
fn lesion_table(h: &mut String, s: &PatientSummary) {
    if s.lesions.is_empty() {
        return;
    }
    h.push_str("<h2>Lesions</h2>\n<div class=\"wide\"><table>\n<thead><tr>");
    h.push_str(HEADER);
    h.push_str("</tr></thead>\n<tbody>\n");
    for l in &s.lesions {
        let _ = write!(
            h,
            "<tr><td class=\"text\"><strong>{}</strong></td><td>{}</td><td>{}<br>({}–{})</td>\
             <td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td>",
            escape(&l.id),
            l.branch,
            num(l.mld_position_mm, 1),
            num(l.start_mm, 1),
            num(l.end_mm, 1),
            num(l.length_mm, 1),
            num(l.mld_mm, 2),
            num(l.reference_diameter_mm, 2),
            num(100.0 * l.ds, 1),
            num(100.0 * l.area_stenosis, 1),
        );
        index_cell(h, l.ffr, s.ffr_cutoff);
        index_cell(h, l.ifr, s.ifr_cutoff);
        for v in [
            l.dp_rest_mmhg,
            l.dp_hyperaemia_mmhg,
            l.pa_hyperaemia_mmhg,
            l.pd_hyperaemia_mmhg,
        ] {
            let v = v.map_or_else(|| "—".to_owned(), |v| num(v, 1));
            let _ = write!(h, "<td>{v}</td>");
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</tbody>\n</table></div>\n");
    let _ = writeln!(
        h,
        "<p>▼ positive: at or below the cut-off (FFR ≤ {}, iFR ≤ {}); ○ negative: above it; \
         — not computed.</p>",
        num(s.ffr_cutoff, 2),
        num(s.ifr_cutoff, 2)
    );
}

/// An FFR or iFR cell: the value, and a marker with a word for its side of `cutoff`.
fn index_cell(h: &mut String, value: Option<f64>, cutoff: f64) {
    let Some(v) = value else {
        h.push_str("<td>—<span class=\"flag\">not computed</span></td>");
        return;
    };
    let (class, flag) = if positive(v, cutoff) {
        ("pos", "▼ positive")
    } else {
        ("neg", "○ negative")
    };
    let _ = write!(
        h,
        "<td class=\"{class}\">{}<span class=\"flag\">{flag}</span></td>",
        num(v, 2)
    );
}

/// The lesions whose runs failed, each with its error.
fn failures(h: &mut String, s: &PatientSummary) {
    let failed = s
        .lesions
        .iter()
        .filter_map(|l| Some((l, l.error.as_deref()?)));
    for (k, (l, error)) in failed.enumerate() {
        if k == 0 {
            h.push_str("<h2>Failed lesions</h2>\n");
        }
        let (id, error) = (escape(&l.id), escape(error));
        let _ = writeln!(
            h,
            "<p class=\"error\"><strong>⚠ {id} (branch {})</strong>: {error}</p>",
            l.branch
        );
    }
}

/// The tree picture and each lesion's pressure picture.
fn pictures(
    h: &mut String,
    s: &PatientSummary,
    tree_png: &[u8],
    pressure_pngs: &[(String, Vec<u8>)],
) {
    h.push_str("<h2>The tree</h2>\n");
    if tree_png.is_empty() {
        h.push_str("<p>No tree picture.</p>\n");
    } else {
        figure(h, tree_png, "The centerline tree with its lesions");
    }
    if s.lesions.is_empty() && pressure_pngs.is_empty() {
        return;
    }
    h.push_str("<h2>Pressures</h2>\n");
    for l in &s.lesions {
        match pressure_pngs.iter().find(|(id, _)| *id == l.id) {
            Some((_, png)) => {
                let caption = format!("{}: pressures (branch {})", l.id, l.branch);
                figure(h, png, &caption);
            }
            None => {
                let _ = writeln!(h, "<p>{}: no pressure picture.</p>", escape(&l.id));
            }
        }
    }
    // pictures of ids not in the table are still shown rather than dropped
    for (id, png) in pressure_pngs {
        if !s.lesions.iter().any(|l| l.id == *id) {
            figure(h, png, &format!("{id}: pressures"));
        }
    }
}

/// An embedded PNG with its caption (escaped here).
fn figure(h: &mut String, png: &[u8], caption: &str) {
    let caption = escape(caption);
    let _ = writeln!(
        h,
        "<figure><img src=\"data:image/png;base64,{}\" alt=\"{caption}\">\
         <figcaption>{caption}</figcaption></figure>",
        base64(png)
    );
}

/// The settings and the input.
fn inputs(h: &mut String, s: &PatientSummary) {
    let p = &s.settings;
    h.push_str("<h2>Inputs used</h2>\n<table>\n");
    let (f, i) = (num(s.ffr_cutoff, 2), num(s.ifr_cutoff, 2));
    let rows = [
        ("Input file", format!("<code>{}</code>", escape(&s.input))),
        ("Format", escape(&s.format)),
        ("Branches", s.branches.to_string()),
        ("Hyperaemia factor", num(p.hyperaemia_factor, 2)),
        ("Rheology (2D blood model)", escape(&p.rheology)),
        ("Mesh (2D)", escape(&p.mesh)),
        (
            "Cycles per run",
            format!("{} coupled after {} warm-up", p.cycles, p.warmup_cycles),
        ),
        (
            "P<sub>d</sub> read past the lesion [mm]",
            num(p.p_d_distance_mm, 1),
        ),
        ("Cut-offs", format!("FFR ≤ {f}, iFR ≤ {i}")),
        ("Wall time", wall(s.wall_s)),
    ];
    for (k, v) in rows {
        let _ = writeln!(
            h,
            "<tr><th class=\"text\">{k}</th><td class=\"text\">{v}</td></tr>"
        );
    }
    h.push_str("</table>\n");
}

/// `x` to `digits` decimals; a non-finite number as "—".
fn num(x: f64, digits: usize) -> String {
    if x.is_finite() {
        format!("{x:.digits$}")
    } else {
        "—".to_owned()
    }
}

/// A wall time [s] as "42.0 s" or "12 min 3 s".
fn wall(s: f64) -> String {
    let t = s.round() as u64;
    if !s.is_finite() || s < 0.0 {
        "—".to_owned()
    } else if s < 120.0 {
        format!("{s:.1} s")
    } else {
        format!("{} min {} s", t / 60, t % 60)
    }
}

/// Standard base64 (RFC 4648 §4, with padding) of `bytes`.
fn base64(bytes: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            *chunk.get(1).unwrap_or(&0),
            *chunk.get(2).unwrap_or(&0),
        ];
        let v = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for k in 0..4 {
            if k <= chunk.len() {
                out.push(ALPHABET[(v >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::patient::outcome::PatientSettings;

    fn lesion(id: &str, ffr: Option<f64>, error: Option<&str>) -> LesionOutcome {
        LesionOutcome {
            id: id.to_owned(),
            branch: 2,
            vessel: "branch_2".to_owned(),
            start_mm: 15.0,
            end_mm: 25.0,
            mld_position_mm: 20.0,
            mld_mm: 1.6,
            reference_diameter_mm: 3.2,
            ds: 0.499,
            area_stenosis: 0.749,
            length_mm: 10.0,
            span_mm: [10.0, 30.0],
            p_d_distance_mm: if ffr.is_some() { 20.0 } else { 12.5 },
            ffr,
            ifr: ffr.map(|f| f + 0.05),
            pd_pa_rest: ffr.map(|f| f + 0.08),
            dp_rest_mmhg: ffr.map(|_| 4.0),
            dp_hyperaemia_mmhg: ffr.map(|_| 18.0),
            pa_hyperaemia_mmhg: ffr.map(|_| 90.0),
            pd_hyperaemia_mmhg: ffr.map(|f| 90.0 * f),
            error: error.map(str::to_owned),
        }
    }

    fn summary(lesions: Vec<LesionOutcome>) -> PatientSummary {
        PatientSummary {
            input: "tree.vtp".to_owned(),
            format: "vtp".to_owned(),
            branches: 3,
            lesions,
            settings: PatientSettings {
                hyperaemia_factor: 4.0,
                rheology: "carreau".to_owned(),
                mesh: "graded 1".to_owned(),
                cycles: 3,
                warmup_cycles: 2,
                p_d_distance_mm: 20.0,
            },
            ffr_cutoff: 0.80,
            ifr_cutoff: 0.89,
            wall_s: 42.0,
        }
    }

    /// The encoder against RFC 4648's test vectors (section 10).
    #[test]
    fn base64_matches_rfc_4648_vectors() {
        for (input, want) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(input.as_bytes()), want, "{input:?}");
        }
        assert_eq!(base64(&[0xff, 0xfe, 0x00]), "//4A");
    }

    /// Text is escaped for HTML content and attributes, in the page too (file name, ids).
    #[test]
    fn text_is_escaped() {
        assert_eq!(
            escape(r#"<a href="x">&'"#),
            "&lt;a href=&quot;x&quot;&gt;&amp;&apos;"
        );
        let mut s = summary(vec![lesion("L<1>", Some(0.78), None)]);
        s.input = "<script>alert(1)</script>&.vtp".to_owned();
        let h = report_html(&s, &[], &[]);
        assert!(!h.contains("<script>"), "{h}");
        assert!(h.contains("&lt;script&gt;alert(1)&lt;/script&gt;&amp;.vtp"));
        assert!(h.contains("L&lt;1&gt;") && !h.contains("L<1>"));
    }

    /// Every lesion and picture is on the page, a failed lesion shows its error, and no
    /// resource is fetched (every `src`/`href` is a `data:` URL).
    #[test]
    fn every_lesion_and_image_is_there_and_nothing_is_fetched() {
        let s = summary(vec![
            lesion("L1", Some(0.78), None),
            lesion("L2", Some(0.91), None),
            lesion("L3", None, Some("the 2D solver diverged at t = 0.31 s")),
        ]);
        let tree = b"tree picture".to_vec();
        let pressures = vec![
            ("L1".to_owned(), b"first".to_vec()),
            ("L2".to_owned(), b"second".to_vec()),
        ];
        let h = report_html(&s, &tree, &pressures);
        for id in ["L1", "L2", "L3"] {
            assert!(h.contains(&format!("<strong>{id}</strong>")), "{id}");
        }
        for png in [&tree, &pressures[0].1, &pressures[1].1] {
            assert!(h.contains(&format!("data:image/png;base64,{}", base64(png))));
        }
        assert!(!h.contains("http://") && !h.contains("https://"));
        for attr in ["src=", "href="] {
            for (at, _) in h.match_indices(attr) {
                let value = &h[at + attr.len()..];
                assert!(value.starts_with("\"data:"), "{}", &h[at..at + 40]);
            }
        }
        assert_eq!(h.matches("<img ").count(), 3);
        // the sentence, the flags in words and the failure
        assert!(h.contains("L1 on branch 2: 49.9 % DS, FFR 0.78 ≤ 0.80 — functionally significant"));
        assert!(h.contains("FFR 0.91 &gt; 0.80 — not functionally significant"));
        assert!(h.contains(">0.78<span class=\"flag\">▼ positive<"));
        assert!(h.contains(">0.96<span class=\"flag\">○ negative<"));
        assert!(h.contains("Failed lesions"));
        assert!(h.contains("L3 (branch 2)</strong>: the 2D solver diverged at t = 0.31 s"));
        assert!(h.contains("L3: no pressure picture") && h.contains("P_d read 12.5 mm past it"));
        assert!(h.contains("not measured") && h.contains("42.0 s"));
    }

    /// FFR and iFR are judged against their cut-offs at the two decimals shown.
    #[test]
    fn indices_are_judged_as_shown() {
        assert!(positive(0.8049, 0.80) && positive(0.80, 0.80) && positive(0.891, 0.89));
        assert!(!positive(0.806, 0.80) && !positive(0.81, 0.80) && !positive(0.90, 0.89));
        assert_eq!(wall(754.0), "12 min 34 s");
    }
}
