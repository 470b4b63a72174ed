//! `hemocosim local2d` as a user runs it: case files in, summary.json / solution.vtu out, one
//! clear error sentence and exit code 1 on bad input.

use crate::common::{command, read_json, tmp_dir};
use std::path::Path;

/// Writes `case` into `dir/case.toml` and runs `hemocosim -q local2d` on it, output in `dir/out`.
pub(super) fn run(dir: &Path, case: &str, extra: &[&str]) -> std::process::Output {
    std::fs::write(dir.join("case.toml"), case).unwrap();
    command()
        .arg("-q")
        .arg("local2d")
        .arg(dir.join("case.toml"))
        .arg("--out")
        .arg(dir.join("out"))
        .args(extra)
        .output()
        .unwrap()
}

const SMALL: &str = r#"
[vessel]
radius_mm = 1.5
upstream_d = 3.0
downstream_d = 8.0
[lesion]
severity = 0.29289
severity_kind = "diameter"
[blood]
rheology = "newtonian"
[flow]
flow_ml_s = 1.0
[mesh]
level = 0
[solver]
threads = 1
"#;

/// The summary has the keys of the issue, echoes the severity kind and its area equivalent
/// (29.289 % diameter = 50 % area, analytic), and Δp exceeds the Poiseuille drop of the same
/// straight length (8μQL/πR⁴, a lower bound: the lesion only adds losses). The .vtu has one
/// point per P2 node and one quadratic triangle per cell.
#[test]
fn steady_case_writes_summary_and_vtu() {
    let dir = tmp_dir("steady");
    let out = run(&dir, SMALL, &[]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let s = read_json(dir.join("out/summary.json"));
    for key in [
        "dp_pa",
        "cells",
        "dofs",
        "wall_time_s",
        "reattachment_z_over_d",
        "wss_max_pa",
        "inputs",
        "severity_kind",
    ] {
        assert!(s.get(key).is_some(), "missing {key}");
    }
    assert_eq!(s["severity_kind"], "diameter");
    assert!((s["severity_area"].as_f64().unwrap() - 0.5).abs() < 1e-4);
    assert_eq!(s["inputs"]["blood"]["density"], 1060.0);
    let r: f64 = 1.5e-3;
    let l = 2.0 * r * (3.0 + 2.0 + 8.0);
    let poiseuille = 8.0 * 0.00345 * 1e-6 * l / (std::f64::consts::PI * r.powi(4));
    let dp = s["dp_pa"].as_f64().unwrap();
    assert!(
        dp > poiseuille && dp < 20.0 * poiseuille,
        "{dp} vs {poiseuille}"
    );
    let vtu = std::fs::read_to_string(dir.join("out/solution.vtu")).unwrap();
    let cells = s["cells"].as_u64().unwrap();
    assert!(vtu.contains(&format!("NumberOfCells=\"{cells}\"")));
    for name in ["velocity", "pressure", "viscosity", "shear_rate"] {
        assert!(vtu.contains(&format!("Name=\"{name}\"")), "{name}");
    }
}

/// Bad input gives exit code 1 and one sentence naming the field and the constraint.
#[test]
fn bad_input_is_one_clear_error() {
    let dir = tmp_dir("bad");
    let cases = [
        (
            SMALL.replace("severity = 0.29289", "severity = 1.2"),
            "lesion.severity",
        ),
        (
            SMALL.replace("severity = 0.29289", "severity = 0.0"),
            "lesion.severity",
        ),
        (
            // A severity without its kind is ambiguous (area or diameter reduction).
            SMALL.replace("severity_kind = \"diameter\"\n", ""),
            "lesion.severity_kind",
        ),
        (
            SMALL.replace("upstream_d = 3.0", "upstream_d = -1.0"),
            "vessel.upstream_d",
        ),
        (
            SMALL.replace("\"newtonian\"", "\"bingham\""),
            "blood.rheology",
        ),
        (
            SMALL.replace("[lesion]", "[lesion]\nshape = \"star\""),
            "unknown variant",
        ),
        (SMALL.replace("[blood]", "[blood]\nk = 0.01"), "blood.k"),
        (
            SMALL.replace("[mesh]", "[mesh]\nspeed = 3"),
            "unknown field",
        ),
    ];
    for (case, needle) in cases {
        let out = run(&dir, &case, &[]);
        assert_eq!(out.status.code(), Some(1), "{needle}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{needle}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
    }
    // a radius table that is not single-valued
    std::fs::write(
        dir.join("profile.csv"),
        "z_mm,r_mm\n0,1.5\n5,1.0\n4,1.2\n10,1.5\n",
    )
    .unwrap();
    let case = SMALL.replace(
        "[lesion]",
        "[lesion]\nshape = \"table\"\nprofile_csv = \"profile.csv\"",
    );
    let out = run(&dir, &case, &[]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("not single-valued"));
}

/// Waveform mode: the pulsatile summary keys exist, the mean ΔP lies between the steady ΔP at
/// the smallest and the largest flow of the waveform (monotone ΔP(Q), quasi-steady bound with
/// margin for inertia), and series.csv has one row per step of the last cycle.
#[test]
fn waveform_case_reports_cycle_figures() {
    let dir = tmp_dir("wave");
    let mut csv = String::from("t_s,q_m3_s,p_out_pa\n");
    for k in 0..=16 {
        let t = 0.8 * k as f64 / 16.0;
        let q = 1e-6 * (1.0 + 0.3 * (2.0 * std::f64::consts::PI * t / 0.8).sin());
        csv.push_str(&format!("{t},{q},{}\n", 12000.0));
    }
    std::fs::write(dir.join("wave.csv"), csv).unwrap();
    let case = SMALL.replace("flow_ml_s = 1.0", "mode = \"waveform\"\nwaveform_csv = \"wave.csv\"\ninlet_profile = \"womersley\"\ncycles = 1\nsteps_per_cycle = 16");
    let out = run(&dir, &case, &[]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let s = read_json(dir.join("out/summary.json"));
    let get = |k: &str| s[k].as_f64().unwrap_or_else(|| panic!("{k}"));
    let (mean, peak) = (get("dp_mean_pa"), get("dp_peak_pa"));
    assert!(peak > mean);
    assert!((get("p_out_mean_pa") - 12000.0).abs() < 1.0);
    assert!((get("p_in_mean_pa") - get("p_out_mean_pa") - mean).abs() < 1e-6 * get("p_in_mean_pa"));
    let steady_dp = |name: &str, q: &str| {
        let d = tmp_dir(name);
        let out = run(
            &d,
            &SMALL.replace("flow_ml_s = 1.0", &format!("flow_ml_s = {q}")),
            &[],
        );
        assert!(out.status.success());
        let s = read_json(d.join("out/summary.json"));
        s["dp_pa"].as_f64().unwrap()
    };
    let (lo, hi) = (steady_dp("wave-lo", "0.7"), steady_dp("wave-hi", "1.3"));
    assert!(lo < mean && mean < hi, "{lo} < {mean} < {hi}");
    let series = std::fs::read_to_string(dir.join("out/series.csv")).unwrap();
    assert_eq!(series.lines().count(), 17);
}

/// `--grid-study` prints and writes the peak velocity per level (the seed's Fig. 6); the
/// level-0 peak velocity is within 5 % of the level-1 one (grid convergence).
#[test]
fn grid_study_writes_table() {
    let dir = tmp_dir("grid");
    let out = run(
        &dir,
        &SMALL.replace("level = 0", "level = 1"),
        &["--grid-study"],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("V_peak"));
    let csv = std::fs::read_to_string(dir.join("out/grid_study.csv")).unwrap();
    let rows: Vec<Vec<f64>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 2);
    assert_eq!(rows[1][4], 0.0);
    assert!(rows[0][4].abs() < 5.0, "{csv}");
}

/// A flow the solver cannot converge (throat Re ≈ 1 800 with two Newton iterations allowed) ends with
/// exit code 1 and one sentence giving the time and the residual, and writes no summary.
#[test]
fn divergence_is_reported_not_written() {
    let dir = tmp_dir("diverge");
    let case = SMALL
        .replace("flow_ml_s = 1.0", "flow_ml_s = 10.0")
        .replace("threads = 1", "threads = 1\nmax_iter = 2");
    let out = run(&dir, &case, &[]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("diverged at t = 0 s") && err.contains("relative update"),
        "{err}"
    );
    assert!(!err.contains("NaN"), "{err}");
    assert!(!dir.join("out/summary.json").exists());
}
