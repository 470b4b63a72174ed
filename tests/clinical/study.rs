//! The study runner end to end (`study`): a coarse study through the 1D network and
//! the pulsatile 2D lesion model, asserting the seed's findings as physical outcomes, resuming,
//! the output files, and an independent magnitude check against the Young–Tsai lumped law.
//!
//! Coarse settings so that the default suite stays fast (debug, opt-level 2): 1D Δx 8 mm
//! (1 mm in the stenosed LAD), 3 cycles at a 0.5 mmHg periodicity tolerance; 2D mesh level 0,
//! 32 BDF2 steps per cycle, 2 cycles, a shorter vessel. The accuracy of these settings is not
//! what is tested; the orderings below are physical consequences that hold at any resolution
//! (a narrower or rougher lumen has more resistance), and the full-resolution study is the
//! benchmark (`cargo run -p tools --release -- bench-study`).

use crate::common::{read_json, tmp_dir};
use std::collections::HashMap;
use std::path::Path;

use hemocosim::network1d::lumped::{PressureDrop, YoungTsai};
use hemocosim::network1d::tube::Blood;
use hemocosim::study::output::{
    read_study_csv, Geometry, Rheology, StudyCase, STUDY_COLUMNS, TABLE1_COLUMNS,
};
use hemocosim::study::{run_study, CaseRecord, Study, StudyReport};
use hemocosim::units::{pa_to_mmhg, ML_M3, MM_M};

fn coarse(severities: &[f64], rheologies: &[&str]) -> Study {
    let text = format!(
        r#"
severities = {severities:?}
severity_kind = "area"
rheologies = {rheologies:?}
geometries = ["smooth", "irregular"]
hyperaemia_factor = 4.0
[network1d]
dx_mm = 8.0
lesion_dx_mm = 1.0
max_cycles = 3
tolerance_mmhg = 0.5
samples_per_cycle = 64
[lesion2d]
upstream_d = 3.0
downstream_d = 12.0
probe_d = 10.0
mesh_level = 0
steps_per_cycle = 32
cycles = 2
"#
    );
    let s = Study::parse(&text).expect("coarse study parses");
    s.validate().expect("coarse study is valid");
    s
}

fn run(study: &Study, dir: &Path) -> StudyReport {
    run_study(study, dir, 2, |_| {}).expect("study runs")
}

/// The seed's findings (Figs. 8–10): FFR and iFR fall with severity for every rheology and
/// geometry; at equal severity and rheology the irregular lesion gives lower FFR and iFR and a
/// higher mean ΔP than the smooth one. Physical orderings: the lumen of the more severe lesion
/// is narrower everywhere, the irregular lesion's ripples narrow the smooth profile further,
/// and the 1D flows at equal severity are the same for both geometries.
fn assert_seed_findings(cases: &[StudyCase]) {
    let key = |c: &StudyCase| (c.rheology, c.geometry);
    let mut by: HashMap<(Rheology, Geometry), Vec<&StudyCase>> = HashMap::new();
    for c in cases {
        by.entry(key(c)).or_default().push(c);
    }
    for (k, v) in &mut by {
        v.sort_by(|a, b| a.severity.total_cmp(&b.severity));
        for w in v.windows(2) {
            assert!(
                w[1].ffr < w[0].ffr,
                "{k:?}: FFR {} at {} is not below {} at {}",
                w[1].ffr,
                w[1].severity,
                w[0].ffr,
                w[0].severity
            );
            assert!(
                w[1].ifr < w[0].ifr,
                "{k:?}: iFR {} at {} is not below {} at {}",
                w[1].ifr,
                w[1].severity,
                w[0].ifr,
                w[0].severity
            );
            assert!(w[1].dp_mean_mmhg > w[0].dp_mean_mmhg, "{k:?}: ΔP");
        }
    }
    for c in cases.iter().filter(|c| c.geometry == Geometry::Smooth) {
        let irr = cases
            .iter()
            .find(|d| {
                d.geometry == Geometry::Irregular
                    && d.rheology == c.rheology
                    && d.severity == c.severity
            })
            .expect("every smooth case has an irregular twin");
        let what = format!("{} {}", c.severity, c.rheology);
        assert!(
            irr.ffr < c.ffr,
            "{what}: FFR irregular {} ≥ smooth {}",
            irr.ffr,
            c.ffr
        );
        assert!(
            irr.ifr < c.ifr,
            "{what}: iFR irregular {} ≥ smooth {}",
            irr.ifr,
            c.ifr
        );
        assert!(
            irr.dp_mean_mmhg > c.dp_mean_mmhg,
            "{what}: ΔP irregular {} ≤ smooth {}",
            irr.dp_mean_mmhg,
            c.dp_mean_mmhg
        );
    }
    for c in cases {
        assert!(
            c.ffr > 0.0 && c.ffr < 1.0 && c.ifr > 0.0 && c.ifr < 1.0,
            "{c:?}"
        );
        assert!(c.dp_peak_mmhg > c.dp_mean_mmhg, "{c:?}");
    }
}

/// Independent magnitude check: a lumped estimate — the Young–Tsai law
/// (`network1d::lumped::YoungTsai`, itself checked against svOneDSolver's closed form) for the
/// lesion (same reference area, throat area and length) plus Poiseuille's 8μLQ/(πR⁴) for the
/// straight vessel between the P_a section (2D inlet) and the P_d section, μ = 3.45 mPa·s, at the
/// hyperaemic mean flow of the 2D run — is within a factor 2 of the 2D mean ΔP of the smooth
/// Newtonian lesion. They differ because Young–Tsai is a steady-flow fit (K_v, K_t = 1.52) to
/// experiments on other lesion shapes, the 2D ΔP is a cycle mean of a pulsatile flow (the
/// quadratic loss of the mean flow is not the mean of the quadratic loss), and the jet past the
/// lesion is not Poiseuille flow until it has reattached.
fn assert_young_tsai_magnitude(study: &Study, records: &[CaseRecord]) {
    let l = &study.lesion2d;
    let mut checked = 0;
    for r in records
        .iter()
        .filter(|r| r.row.rheology == Rheology::Newtonian && r.row.geometry == Geometry::Smooth)
    {
        let mu = 3.45e-3;
        let r0 = l.radius_mm * MM_M;
        let a0 = std::f64::consts::PI * r0 * r0;
        let delta = 1.0 - (1.0 - r.row.severity).sqrt();
        let ls = l.lesion_length_mm * MM_M;
        let yt = YoungTsai {
            reference_area: a0,
            throat_area: a0 * (1.0 - delta).powi(2),
            length: ls,
            kt: 1.52,
            ku: 1.2,
        };
        let blood = Blood {
            density: 1060.0,
            viscosity: mu,
        };
        let q = r.hyperaemia.q_mean_ml_s * ML_M3;
        let straight = (l.upstream_d + l.probe_d) * 2.0 * r0 - 0.5 * ls;
        let poiseuille = 8.0 * mu * straight * q / (std::f64::consts::PI * r0.powi(4));
        let dp_lumped = pa_to_mmhg(yt.pressure_drop(q, 0.0, &blood).0 + poiseuille);
        let ratio = r.hyperaemia.dp_mean_mmhg / dp_lumped;
        assert!(
            (0.5..2.0).contains(&ratio),
            "severity {}: 2D ΔP {} mmHg vs lumped {} mmHg",
            r.row.severity,
            r.hyperaemia.dp_mean_mmhg,
            dp_lumped
        );
        checked += 1;
    }
    assert!(checked > 0);
}

/// A coarse study (2 severities × Newtonian, Casson × smooth, irregular = 8 cases): the seed's
/// findings, the Young–Tsai magnitude, the output files with the issue's columns, then resume:
/// a rerun skips every job and gives the same rows bit for bit; a case whose saved inputs no
/// longer match is rerun alone and reproduces its row (the solvers are deterministic).
#[test]
fn coarse_study_shows_the_seeds_findings_and_resumes() {
    let study = coarse(&[0.4, 0.7], &["newtonian", "casson"]);
    let dir = tmp_dir("coarse");
    let first = run(&study, &dir);
    assert_eq!(first.cases.len(), 8);
    assert_eq!(first.network1d_ran.len(), 4);
    assert_eq!(first.cases_ran.len(), 8);
    assert_seed_findings(&first.cases);
    assert_young_tsai_magnitude(&study, &first.records);
    // The minimal lumen columns: a smooth lesion's is its outline's severity (golden-section
    // search against the closed form 1 − (1 − δ)² at the throat, to 1e-9); the irregular one is
    // tighter (the ripple cuts below the throat).
    for c in &first.cases {
        let outline = c.severity_kind.area_reduction(c.severity);
        let l = c.lumen;
        assert!(l.mla_area_stenosis >= outline - 1e-9, "{c:?}");
        if c.geometry == Geometry::Smooth {
            assert!((l.mla_area_stenosis - outline).abs() < 1e-9, "{c:?}");
        } else {
            assert!(l.mla_area_stenosis > outline + 0.01, "{c:?}");
        }
        let d_ratio = 1.0 - l.mld_diameter_stenosis;
        assert!((1.0 - d_ratio * d_ratio - l.mla_area_stenosis).abs() < 1e-12);
    }
    // Hyperaemia raises the lesion flow (the coronary resistances are 4× lower).
    for r in &first.records {
        assert!(
            r.hyperaemia.q_mean_ml_s > 1.5 * r.rest.q_mean_ml_s,
            "{:?}",
            r.row
        );
        assert_eq!(r.wave_free_windows.len(), 1);
        // the solver's figures are kept with each run
        for s in [&r.rest, &r.hyperaemia] {
            assert!(s.dofs > 1000 && s.factorizations >= 1, "{s:?}");
            assert!(s.newton_iterations >= u64::from(s.steps_per_cycle));
            let t = s.solver_times_s;
            assert!(t.assembly > 0.0 && t.factor > 0.0 && t.solve > 0.0, "{t:?}");
        }
        let w = &r.wave_free_windows[0];
        assert!(w.notch_s > w.peak_s && w.start_s > w.notch_s && w.end_s > w.start_s);
    }

    // Outputs: the issue's columns and files.
    let header = |f: &str| {
        std::fs::read_to_string(dir.join(f))
            .unwrap()
            .lines()
            .next()
            .unwrap()
            .to_owned()
    };
    assert_eq!(
        header("study.csv"),
        "severity,severity_kind,rheology,geometry,ffr,ifr,dp_mean_mmhg,dp_peak_mmhg,pa_mean_mmhg,pd_mean_mmhg,mld_mm,mla_mm2,mld_diameter_stenosis,mla_area_stenosis,wall_s"
    );
    assert_eq!(header("study.csv"), STUDY_COLUMNS.join(","));
    assert_eq!(header("table1.csv"), TABLE1_COLUMNS.join(","));
    for f in ["fig5_waveforms", "fig8_ffr", "fig9_ifr", "fig10_dp"] {
        let png = std::fs::read(dir.join(format!("{f}.png"))).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{f}.png");
        let svg = std::fs::read_to_string(dir.join(format!("{f}.svg"))).unwrap();
        assert!(
            svg.starts_with("<svg") || svg.starts_with("<?xml"),
            "{f}.svg"
        );
    }
    let csv = read_study_csv(&dir.join("study.csv")).unwrap();
    assert_eq!(csv, first.cases);
    assert_eq!(first.table1.len(), 2);
    assert!(first.table1.iter().all(|t| t.outlet_pressure_mmhg > 60.0));

    // Resume: nothing to do, same bits.
    let second = run(&study, &dir);
    assert!(second.network1d_ran.is_empty() && second.cases_ran.is_empty());
    assert_eq!(second.cases_resumed.len(), 8);
    assert_eq!(second.cases, first.cases);

    // A saved case whose inputs differ from the study's is redone, and only it.
    let id = "area70-casson-irregular";
    let path = dir.join("cases").join(format!("{id}.json"));
    let text = std::fs::read_to_string(&path).unwrap();
    let mut saved: serde_json::Value = serde_json::from_str(&text).unwrap();
    saved["inputs"]["hyperaemia_factor"] = serde_json::json!(3.0);
    std::fs::write(&path, serde_json::to_string(&saved).unwrap()).unwrap();
    let third = run(&study, &dir);
    assert!(third.network1d_ran.is_empty());
    assert_eq!(third.cases_ran, vec![id.to_owned()]);
    let k = first
        .records
        .iter()
        .position(|r| r.inputs.case.id() == id)
        .unwrap();
    let mut a = first.cases[k];
    let mut b = third.cases[k];
    (a.wall_s, b.wall_s) = (0.0, 0.0);
    assert_eq!(a, b, "the rerun reproduces the case");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The coarse study over the seed's three severities and all four rheologies (24 cases):
/// the seed's findings for every rheology. Slow in debug: 116 s of CPU (159 s wall on the shared
/// 2-core machine under load).
#[test]
#[ignore]
fn coarse_study_all_rheologies() {
    let study = coarse(
        &[0.4, 0.5, 0.7],
        &["newtonian", "power-law", "carreau-yasuda", "casson"],
    );
    let dir = tmp_dir("all");
    let rep = run(&study, &dir);
    assert_eq!(rep.cases.len(), 24);
    assert_seed_findings(&rep.cases);
    assert_young_tsai_magnitude(&study, &rep.records);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Bad study input: one clear error naming the field (unknown rheology, severity ≥ 1, missing
/// kind, a co-simulation setting out of range, a ripple the co-simulation does not have)
/// before anything runs.
#[test]
fn bad_study_input_names_the_field() {
    for (text, field) in [
        ("rheologies = [\"bingham\"]", "`rheologies`"),
        (
            "severities = [0.4, 1.0]\nseverity_kind = \"area\"",
            "`severities`",
        ),
        ("severities = [0.4]", "`severity_kind`"),
        (
            "[coupled]\nenabled = true\n[coupled.run]\ncycles = 0",
            "`coupled.run.cycles`",
        ),
        (
            "[coupled]\nenabled = true\n[lesion2d]\nirregularity_ripples = 4",
            "`lesion2d.irregularity_ripples`",
        ),
        (
            "[lesion2d]\nmesh = \"graded\"\nmesh_level = 2",
            "`lesion2d.mesh_level`",
        ),
    ] {
        let dir = tmp_dir("bad");
        let e = Study::parse(text)
            .and_then(|s| run_study(&s, &dir, 1, |_| {}))
            .unwrap_err()
            .to_string();
        assert!(e.contains(field), "{text}: {e}");
        assert!(
            !dir.join("cases").exists() && !dir.join("cases-coupled").exists(),
            "nothing ran"
        );
    }
}

/// Regression: the default study stopped at `area70-power-law-irregular` in hyperaemia, where
/// the level-0 2D run at T/100 steps diverged (the jet of the 70 % lesion at a throat Reynolds
/// number of about 2000). The run is redone from its start at twice the steps per cycle, and
/// the case finishes; the rest run, which converges at T/100, is left alone. Default 1D
/// settings, the uniform level-0 2D mesh and a hyperaemic factor of 5 for that one case (the
/// divergence depends on them: at the default factor 4 it diverged at t = 0.135 s, inflow
/// 6.06 mL/s, until time steps factorised in single precision; at 5 it diverges at
/// t = 0.105 s, inflow 6.36 mL/s; the graded default mesh converges at T/100).
#[test]
fn diverging_2d_run_is_redone_with_finer_steps() {
    let study = Study::parse(
        r#"
severities = [0.7]
severity_kind = "area"
rheologies = ["power-law"]
geometries = ["irregular"]
hyperaemia_factor = 5.0
[lesion2d]
mesh_level = 0
"#,
    )
    .unwrap();
    let dir = tmp_dir("refine");
    let rep = run(&study, &dir);
    let r = &rep.records[0];
    assert_eq!(r.rest.steps_per_cycle, 100);
    assert_eq!(r.hyperaemia.steps_per_cycle, 200);
    assert!(r.row.ffr > 0.8 && r.row.ffr < 0.95, "{:?}", r.row);
    // The saved record says so too.
    let saved: CaseRecord = serde_json::from_str(
        &std::fs::read_to_string(dir.join("cases/area70-power-law-irregular.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(saved.hyperaemia.steps_per_cycle, 200);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The study two-way through the co-simulation (`coupled.enabled`, `hemocosim study --coupled`):
/// coarse 1D grid, one coupled cycle after two warm-up cycles, the 70 % and 40 % smooth
/// Newtonian lesions. Checked: the seed's severity ordering; each `study.csv` row is the
/// hyperaemic (FFR, ΔP) and resting (iFR) run's own `summary.json`, whose recordings exist;
/// a rerun resumes; and against the independent one-way study (the seed's method, 2D model
/// driven by the 1D waveforms, P_d 10 D past the lesion instead of the 1D pressure 6 D past it)
/// FFR agrees within 0.02 and ΔP within 25 %: the two-way feedback of the lesion's resistance on
/// the coronary flow is small at these severities.
#[test]
fn coupled_study_runs_two_way_and_agrees_with_one_way() {
    let mut study = coarse(&[0.4, 0.7], &["newtonian"]);
    study.geometries = vec!["smooth".into()];
    let one_way = run(&study, &tmp_dir("oneway"));
    study.coupled.enabled = true;
    study.coupled.run.cycles = 1;
    study.coupled.run.warmup_cycles = 2;
    study.validate().unwrap();
    let dir = tmp_dir("coupled");
    let rep = run(&study, &dir);
    assert_eq!(rep.cases.len(), 2);
    assert!(rep.records.is_empty());
    assert_eq!(rep.coupled_records.len(), 2);
    let (c40, c70) = (&rep.cases[0], &rep.cases[1]);
    assert!(c70.ffr < c40.ffr && c70.ifr < c40.ifr, "{c40:?} {c70:?}");
    assert!(c70.dp_mean_mmhg > c40.dp_mean_mmhg);
    for (r, ow) in rep.coupled_records.iter().zip(&one_way.cases) {
        let id = r.inputs.case.id();
        let summary = |state: &str| -> serde_json::Value {
            let p = dir.join(format!("coupled/{id}-{state}/summary.json"));
            assert!(dir.join(format!("coupled/{id}-{state}/run.mcap")).exists());
            read_json(p)
        };
        let (rest, hyper) = (summary("rest"), summary("hyperaemia"));
        assert_eq!(r.row.ffr, hyper["ffr"].as_f64().unwrap());
        assert_eq!(r.row.ifr, rest["ifr"].as_f64().unwrap());
        assert_eq!(
            r.row.dp_mean_mmhg,
            pa_to_mmhg(hyper["dp_mean_pa"].as_f64().unwrap())
        );
        assert!(hyper["physiological_state"]
            .as_str()
            .unwrap()
            .starts_with("hyperaemia"));
        assert!((r.row.ffr - ow.ffr).abs() < 0.02, "{:?} vs {ow:?}", r.row);
        assert!(
            (r.row.dp_mean_mmhg / ow.dp_mean_mmhg - 1.0).abs() < 0.25,
            "{:?} vs {ow:?}",
            r.row
        );
    }
    let again = run(&study, &dir);
    assert!(again.cases_ran.is_empty());
    assert_eq!(again.cases, rep.cases);
    let _ = std::fs::remove_dir_all(&dir);
}
