//! The study's output side: CSV tables, figures (SVG + PNG) and the summary table.

use crate::common::tmp_dir;
use hemocosim::study::output::{
    fig10_dp, fig5_waveforms, fig8_ffr, fig9_ifr, parse_study_csv, read_study_csv, read_table1_csv,
    study_csv, summary_table, write_study_csv, write_study_outputs, write_table1_csv, Figure,
    Geometry, Lumen, Rheology, SeverityKind, StudyCase, StudyOutputError, Table1Row, FIGURE_HEIGHT,
    FIGURE_WIDTH, PNG_SCALE,
};

const HEADER: &str = "severity,severity_kind,rheology,geometry,ffr,ifr,dp_mean_mmhg,dp_peak_mmhg,pa_mean_mmhg,pd_mean_mmhg,mld_mm,mla_mm2,mld_diameter_stenosis,mla_area_stenosis,wall_s";

/// A synthetic 24-case study shaped like the seed's: indices fall with severity, irregular
/// lesions lower than smooth, rheologies slightly apart. One FFR sits exactly on the cut-off.
fn study() -> Vec<StudyCase> {
    let mut cases = Vec::new();
    for (si, severity) in [0.4, 0.5, 0.7].into_iter().enumerate() {
        for (ri, rheology) in Rheology::ALL.iter().enumerate() {
            for geometry in Geometry::ALL {
                let irregular = *geometry == Geometry::Irregular;
                let dp = (2.0 + 9.0 * si as f64 * si as f64)
                    * (1.0 + 0.04 * ri as f64)
                    * if irregular { 1.18 } else { 1.0 };
                let pa = 96.0 + 1.0 / 3.0;
                let mut ffr = 1.0
                    - 0.015
                    - 0.09 * (si as f64).powf(1.6)
                    - 0.007 * ri as f64
                    - if irregular { 0.012 } else { 0.0 };
                if si == 2 && ri == 0 && !irregular {
                    ffr = 0.80;
                }
                let ifr = 1.0 - 0.6 * (1.0 - ffr) - if irregular { 0.004 } else { 0.0 };
                cases.push(StudyCase {
                    severity,
                    severity_kind: SeverityKind::Area,
                    rheology: *rheology,
                    geometry: *geometry,
                    ffr,
                    ifr,
                    dp_mean_mmhg: dp,
                    dp_peak_mmhg: 2.7 * dp,
                    pa_mean_mmhg: pa,
                    pd_mean_mmhg: pa - dp,
                    lumen: Lumen {
                        mld_mm: 3.0 * (1.0 - severity).sqrt(),
                        mla_mm2: 7.07 * (1.0 - severity),
                        mld_diameter_stenosis: 1.0 - (1.0 - severity).sqrt(),
                        mla_area_stenosis: severity,
                    },
                    wall_s: 12.5 + (si * 8 + ri * 2) as f64 * 0.1,
                });
            }
        }
    }
    cases
}

fn table1() -> Vec<Table1Row> {
    [
        (0.4, 106.154, 1.31),
        (0.5, 104.296, 1.22),
        (0.7, 93.303, 0.97),
    ]
    .into_iter()
    .map(|(severity, p, q)| Table1Row {
        severity,
        severity_kind: SeverityKind::Area,
        outlet_pressure_mmhg: p,
        inlet_flow_mean_ml_s: q,
    })
    .collect()
}

/// One cycle (T = 0.8 s) of a coronary-like inlet flow in m³/s, starting at t0, lower for a
/// more severe stenosis.
fn waveforms() -> Vec<(String, Vec<(f64, f64)>)> {
    [0.4, 0.5, 0.7]
        .into_iter()
        .map(|s| {
            let scale = 1.0 - 0.5 * s * s;
            let pts = (0..=400)
                .map(|i| {
                    let t = 9.6 + 0.8 * i as f64 / 400.0;
                    let ph = (t - 9.6) / 0.8;
                    let systolic = 0.6 * (-((ph - 0.15) / 0.07).powi(2)).exp();
                    let diastolic = 1.9 * (-((ph - 0.55) / 0.18).powi(2)).exp();
                    (t, (0.35 + systolic + diastolic) * scale * 1e-6)
                })
                .collect();
            (format!("{:.0} % area", s * 100.0), pts)
        })
        .collect()
}

fn bits(c: &StudyCase) -> [u64; 12] {
    [
        c.severity,
        c.ffr,
        c.ifr,
        c.dp_mean_mmhg,
        c.dp_peak_mmhg,
        c.pa_mean_mmhg,
        c.pd_mean_mmhg,
        c.lumen.mld_mm,
        c.lumen.mla_mm2,
        c.lumen.mld_diameter_stenosis,
        c.lumen.mla_area_stenosis,
        c.wall_s,
    ]
    .map(f64::to_bits)
}

#[test]
fn study_csv_header_is_exact_and_round_trip_is_bit_exact() {
    let dir = tmp_dir("round_trip");
    let path = dir.join("study.csv");
    let mut cases = study();
    // Values with no short decimal form.
    cases[0].ffr = 1.0 / 3.0;
    cases[1].dp_mean_mmhg = std::f64::consts::PI * 1e-9;
    cases[2].wall_s = 1e21 + 12345.0;
    write_study_csv(&path, &cases).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    assert_eq!(text.lines().next().unwrap(), HEADER);
    assert_eq!(text.lines().count(), cases.len() + 1);
    let back = read_study_csv(&path).unwrap();
    assert_eq!(back.len(), cases.len());
    for (a, b) in cases.iter().zip(&back) {
        assert_eq!(bits(a), bits(b));
        assert_eq!(
            (a.severity_kind, a.rheology, a.geometry),
            (b.severity_kind, b.rheology, b.geometry)
        );
    }
    // Rewriting replaces the file whole and leaves no temporary file behind.
    write_study_csv(&path, &cases[..2]).unwrap();
    assert_eq!(read_study_csv(&path).unwrap(), cases[..2]);
    let names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, ["study.csv"]);
    // Enum names in the file are the serde names.
    assert!(text.contains(",area,carreau-yasuda,irregular,"));
    assert!(text.contains(",area,power-law,smooth,"));
}

#[test]
fn table1_round_trip_is_bit_exact() {
    let dir = tmp_dir("table1");
    let path = dir.join("table1.csv");
    write_table1_csv(&path, &table1()).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    assert_eq!(
        text.lines().next().unwrap(),
        "severity,severity_kind,outlet_pressure_mmhg,inlet_flow_mean_ml_s"
    );
    assert!(text.contains("0.7,area,93.303,0.97\n"));
    let back = read_table1_csv(&path).unwrap();
    assert_eq!(back, table1());
}

#[test]
fn reader_errors_name_the_line_and_column() {
    let good = study_csv(&study()[..3]);
    let mut lines: Vec<String> = good.lines().map(str::to_owned).collect();

    // Bad float in the `ifr` column (6th) of line 3.
    let mut fields: Vec<&str> = lines[2].split(',').collect();
    fields[5] = "0.9x";
    let bad = fields.join(",");
    lines[2] = bad;
    let e = parse_study_csv(&lines.join("\n"), "run/study.csv").unwrap_err();
    match &e {
        StudyOutputError::Field {
            file,
            line,
            column,
            field,
            value,
            ..
        } => {
            assert_eq!(
                (file.as_str(), *line, *column, *field),
                ("run/study.csv", 3, 6, "ifr")
            );
            assert_eq!(value, "0.9x");
        }
        other => panic!("wrong error {other:?}"),
    }
    let msg = e.to_string();
    assert!(msg.starts_with("run/study.csv:3: column 6 `ifr`"), "{msg}");

    // Unknown rheology on line 2, column 3.
    let text = good.replacen("newtonian", "bingham", 1);
    let e = parse_study_csv(&text, "s.csv").unwrap_err();
    assert!(
        matches!(
            e,
            StudyOutputError::Field {
                line: 2,
                column: 3,
                field: "rheology",
                ..
            }
        ),
        "{e:?}"
    );
    assert!(e.to_string().contains("newtonian, power-law"), "{e}");

    // A wrong header is refused on line 1.
    let text = good.replacen("dp_mean_mmhg", "dp_mean", 1);
    let e = parse_study_csv(&text, "s.csv").unwrap_err();
    assert!(
        matches!(e, StudyOutputError::Header { line: 1, .. }),
        "{e:?}"
    );

    // A missing file names its path.
    let missing = tmp_dir("missing").join("nope.csv");
    let e = read_study_csv(&missing).unwrap_err();
    assert!(e.to_string().contains("nope.csv"), "{e}");
}

struct Decoded {
    width: u32,
    height: u32,
    rgba: Vec<u8>,
}

fn decode_png(bytes: &[u8]) -> Decoded {
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
    let mut decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    decoder.set_transformations(png::Transformations::EXPAND);
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgba);
    buf.truncate(info.buffer_size());
    Decoded {
        width: info.width,
        height: info.height,
        rgba: buf,
    }
}

impl Decoded {
    /// Fraction of pixels in rows [y0, y1) (in SVG units) that are dark (text, axes).
    fn dark_fraction(&self, y0: u32, y1: u32) -> f64 {
        let (y0, y1) = (y0 * PNG_SCALE, y1 * PNG_SCALE);
        let row = self.width as usize * 4;
        let px = &self.rgba[y0 as usize * row..y1 as usize * row];
        let dark = px
            .chunks(4)
            .filter(|p| p[0] < 100 && p[1] < 100 && p[2] < 100)
            .count();
        dark as f64 / (px.len() / 4) as f64
    }

    fn distinct_colours(&self) -> usize {
        let mut c: Vec<[u8; 4]> = self
            .rgba
            .chunks(4)
            .map(|p| [p[0], p[1], p[2], p[3]])
            .collect();
        c.sort_unstable();
        c.dedup();
        c.len()
    }
}

fn check_png(fig: &Figure) {
    let img = decode_png(&fig.png().unwrap());
    assert_eq!(
        (img.width, img.height),
        (FIGURE_WIDTH * PNG_SCALE, FIGURE_HEIGHT * PNG_SCALE),
        "{}",
        fig.name
    );
    assert!(img.distinct_colours() > 50, "{}: too few colours", fig.name);
    let non_white = img
        .rgba
        .chunks(4)
        .filter(|p| p[..3] != [255, 255, 255])
        .count();
    let frac = non_white as f64 / (img.rgba.len() / 4) as f64;
    assert!(
        (0.03..0.6).contains(&frac),
        "{}: non-white fraction {frac}",
        fig.name
    );
    // The title (baseline at y = 34) is rendered: text from the embedded font is dark.
    assert!(
        img.dark_fraction(18, 40) > 0.01,
        "{}: no title text",
        fig.name
    );
    // Above the title there is only background.
    assert_eq!(img.dark_fraction(0, 10), 0.0, "{}", fig.name);
}

fn parse_svg(fig: &Figure) -> roxmltree::Document<'_> {
    roxmltree::Document::parse(&fig.svg).unwrap_or_else(|e| panic!("{}: {e}", fig.name))
}

fn group_texts(doc: &roxmltree::Document<'_>, id: &str) -> Vec<String> {
    let g = doc
        .descendants()
        .find(|n| n.attribute("id") == Some(id))
        .unwrap_or_else(|| panic!("no group {id}"));
    g.descendants()
        .filter(|n| n.has_tag_name("text"))
        .map(|n| n.text().unwrap_or("").to_owned())
        .collect()
}

#[test]
fn bar_charts_are_valid_svg_with_cut_off_and_legend() {
    let cases = study();
    for (fig, cutoff) in [
        (fig8_ffr(&cases).unwrap(), Some("0.80")),
        (fig9_ifr(&cases).unwrap(), Some("0.89")),
        (fig10_dp(&cases).unwrap(), None),
    ] {
        let doc = parse_svg(&fig);
        let root = doc.root_element();
        assert_eq!(
            root.attribute("width"),
            Some(FIGURE_WIDTH.to_string().as_str())
        );
        let legend = group_texts(&doc, "legend");
        for label in [
            "Newtonian",
            "Power law",
            "Carreau–Yasuda",
            "Casson",
            "smooth",
            "irregular",
        ] {
            assert!(
                legend.iter().any(|t| t == label),
                "{}: legend lacks {label}",
                fig.name
            );
        }
        let title = doc
            .descendants()
            .find(|n| n.attribute("id") == Some("title"))
            .unwrap();
        assert!(
            title.text().unwrap().contains("area reduction"),
            "{}",
            fig.name
        );
        // 24 cases → 24 solid bars and 12 hatch overlays.
        let bars = doc
            .descendants()
            .find(|n| n.attribute("id") == Some("bars"))
            .unwrap();
        let rects: Vec<_> = bars
            .descendants()
            .filter(|n| n.has_tag_name("rect"))
            .collect();
        assert_eq!(rects.len(), 36, "{}", fig.name);
        // Each bar carries its value; the smooth/irregular pairs differ, so every label is there.
        let values = group_texts(&doc, "values");
        assert_eq!(values.len(), cases.len(), "{}", fig.name);
        for c in &cases {
            let v = match fig.name.as_str() {
                "fig8_ffr" => format!("{:.3}", c.ffr),
                "fig9_ifr" => format!("{:.3}", c.ifr),
                _ => format!("{:.1}", c.dp_mean_mmhg),
            };
            assert!(values.contains(&v), "{}: no label {v}", fig.name);
        }
        let cut = doc
            .descendants()
            .find(|n| n.attribute("id") == Some("cutoff"));
        match cutoff {
            Some(value) => {
                let line = cut
                    .and_then(|g| g.descendants().find(|n| n.has_tag_name("line")))
                    .unwrap_or_else(|| panic!("{}: no cut-off line", fig.name));
                assert!(line.attribute("stroke-dasharray").is_some());
                assert!(legend.iter().any(|t| t.contains(value)), "{}", fig.name);
            }
            None => assert!(cut.is_none(), "{}: unexpected cut-off", fig.name),
        }
        check_png(&fig);
    }
}

#[test]
fn cut_off_line_sits_at_the_cut_off_value() {
    // With every FFR at 0.8, bar tops and the cut-off line share a y coordinate.
    let mut cases = study();
    for c in &mut cases {
        c.ffr = 0.8;
    }
    let fig = fig8_ffr(&cases).unwrap();
    let doc = parse_svg(&fig);
    let line = doc
        .descendants()
        .find(|n| n.attribute("id") == Some("cutoff"))
        .and_then(|g| g.descendants().find(|n| n.has_tag_name("line")))
        .unwrap();
    let y = line.attribute("y1").unwrap();
    let bars = doc
        .descendants()
        .find(|n| n.attribute("id") == Some("bars"))
        .unwrap();
    assert!(bars
        .descendants()
        .filter(|n| n.has_tag_name("rect"))
        .all(|r| r.attribute("y") == Some(y)));
}

#[test]
fn waveform_figure_has_one_line_per_series_in_ml_per_s() {
    let w = waveforms();
    let fig = fig5_waveforms(&w).unwrap();
    let doc = parse_svg(&fig);
    let lines = doc
        .descendants()
        .find(|n| n.attribute("id") == Some("lines"))
        .unwrap();
    assert_eq!(
        lines
            .children()
            .filter(|n| n.has_tag_name("polyline"))
            .count(),
        3
    );
    let legend = group_texts(&doc, "legend");
    for (label, _) in &w {
        assert!(legend.contains(label), "legend lacks {label}");
    }
    // Peak flow is about 2.2 mL/s: the y ticks reach 2 (mL/s), not 2e-6 (m³/s).
    let ticks: Vec<String> = doc
        .descendants()
        .filter(|n| n.has_tag_name("text") && n.attribute("text-anchor") == Some("end"))
        .map(|n| n.text().unwrap().to_owned())
        .collect();
    assert!(ticks.iter().any(|t| t == "2.0" || t == "2"), "{ticks:?}");
    // Time is shown from the start of the cycle: the first x tick is 0.
    assert!(fig.svg.contains(">0.0</text>") || fig.svg.contains(">0</text>"));
    check_png(&fig);
}

#[test]
fn figures_refuse_unusable_input() {
    assert!(matches!(
        fig8_ffr(&[]),
        Err(StudyOutputError::NoData { .. })
    ));
    let mut cases = study();
    cases[5].ifr = f64::NAN;
    let e = fig9_ifr(&cases).unwrap_err();
    assert!(matches!(e, StudyOutputError::NonFinite { .. }), "{e:?}");
    assert!(e.to_string().contains("fig9_ifr"), "{e}");
    let mut cases = study();
    cases[3].severity_kind = SeverityKind::Diameter;
    assert!(matches!(
        fig10_dp(&cases),
        Err(StudyOutputError::MixedSeverityKinds { .. })
    ));
    let mut cases = study();
    cases.push(cases[0]);
    assert!(matches!(
        fig8_ffr(&cases),
        Err(StudyOutputError::DuplicateCase { .. })
    ));
    let w = vec![("40 %", vec![(0.0, 1e-6), (0.0, 1e-6)])];
    assert!(matches!(
        fig5_waveforms(&w),
        Err(StudyOutputError::Waveform { .. })
    ));
}

#[test]
fn summary_lists_every_case_and_flags_exactly_the_significant_ones() {
    let cases = study();
    let table = summary_table(&cases);
    let lines: Vec<&str> = table.lines().collect();
    assert!(lines.len() <= 30, "one screen: {} lines", lines.len());
    let mut flagged = 0;
    for c in &cases {
        let key = format!("{:.0} %", c.severity * 100.0);
        let row: Vec<&&str> = lines
            .iter()
            .filter(|l| {
                let w: Vec<&str> = l.split_whitespace().collect();
                w.len() >= 5
                    && format!("{} {}", w[0], w[1]) == key
                    && w[3] == c.rheology.name()
                    && w[4] == c.geometry.name()
            })
            .collect();
        assert_eq!(row.len(), 1, "case {key} {} {}", c.rheology, c.geometry);
        let w: Vec<&str> = row[0].split_whitespace().collect();
        let (ffr, ifr) = (w[5], w[6]);
        assert_eq!(ffr.ends_with('*'), c.ffr <= 0.80, "{}", row[0]);
        assert_eq!(ifr.ends_with('*'), c.ifr <= 0.89, "{}", row[0]);
        assert_eq!(ffr.trim_end_matches('*'), format!("{:.3}", c.ffr));
        if c.ffr <= 0.80 || c.ifr <= 0.89 {
            flagged += 1;
        }
    }
    assert!(
        flagged > 0 && flagged < cases.len(),
        "the study data exercises both"
    );
    // The case placed exactly on the FFR cut-off is flagged.
    assert!(table.contains("0.800*"));
    assert!(table.contains(&format!("({flagged} case(s))")));
}

#[test]
fn outputs_are_deterministic() {
    let (a, b) = (tmp_dir("det_a"), tmp_dir("det_b"));
    let wa = write_study_outputs(&a, &study(), &table1(), &waveforms()).unwrap();
    let wb = write_study_outputs(&b, &study(), &table1(), &waveforms()).unwrap();
    let names: Vec<String> = wa
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        names,
        [
            "study.csv",
            "table1.csv",
            "fig8_ffr.svg",
            "fig8_ffr.png",
            "fig9_ifr.svg",
            "fig9_ifr.png",
            "fig10_dp.svg",
            "fig10_dp.png",
            "fig5_waveforms.svg",
            "fig5_waveforms.png",
        ]
    );
    for (pa, pb) in wa.iter().zip(&wb) {
        assert_eq!(
            std::fs::read(pa).unwrap(),
            std::fs::read(pb).unwrap(),
            "{}",
            pa.display()
        );
    }
    assert_eq!(summary_table(&study()), summary_table(&study()));
}
