//! Physical trends and regularisation independence on a coronary-sized lesion (D = 3 mm,
//! 2 ml/s), mesh level 0 for speed; the grid-convergence check is `#[ignore]`d.

use crate::common::tmp_dir;
use hemocosim::stenosis2d::{Case, CaseFile};
use std::path::Path;

fn case(extra_lesion: &str, blood: &str, level: u32) -> Case {
    let text = format!(
        "[vessel]\nupstream_d = 3.0\ndownstream_d = 8.0\n[lesion]\n{extra_lesion}\n[blood]\n{blood}\n[flow]\nflow_ml_s = 2.0\n[mesh]\nlevel = {level}\n[solver]\nthreads = 1\n[output]\nvtk = false\n"
    );
    CaseFile::parse(&text)
        .unwrap()
        .validate(Path::new("."))
        .unwrap()
}

fn dp(c: &Case) -> f64 {
    c.run().unwrap().summary.dp_pa
}

/// ΔP grows with severity (40 < 50 < 70 % area), and the irregular lesion (ε = 0.05, N = 6)
/// loses at least as much as the smooth one of the same severity (the seed's Fig. 10 trend).
#[test]
fn dp_grows_with_severity_and_irregularity() {
    let nt = "rheology = \"newtonian\"";
    let d40 = dp(&case("severity_kind = \"area\"\nseverity = 0.4", nt, 0));
    let d50 = dp(&case("severity_kind = \"area\"\nseverity = 0.5", nt, 0));
    let d70 = dp(&case("severity_kind = \"area\"\nseverity = 0.7", nt, 0));
    assert!(d40 < d50 && d50 < d70, "{d40} {d50} {d70}");
    let irr = dp(&case(
        "severity_kind = \"area\"\nseverity = 0.5\nshape = \"irregular\"",
        nt,
        0,
    ));
    assert!(irr >= d50, "irregular {irr} smooth {d50}");
    eprintln!("dp 40/50/70 %: {d40:.2} {d50:.2} {d70:.2} Pa, irregular 50 %: {irr:.2} Pa");
}

/// Regularisation independence: the Casson result with the reference clipping equals the
/// Papanastasiou-regularised one for m = 1e3 s and 1e4 s within 1 %, and the power-law result
/// does not change by more than 0.5 % when the clip bounds are widened 10× (the clip is not
/// active where it matters).
#[test]
fn regularisation_independence() {
    let clipped = dp(&case(
        "severity_kind = \"area\"\nseverity = 0.5",
        "rheology = \"casson\"",
        0,
    ));
    for m in [1e3, 1e4] {
        let p = dp(&case(
            "severity_kind = \"area\"\nseverity = 0.5",
            &format!("rheology = \"casson\"\npapanastasiou_m = {m}"),
            0,
        ));
        assert!(
            (p - clipped).abs() < 0.01 * clipped,
            "m = {m}: {p} vs {clipped}"
        );
    }
    let pl = dp(&case(
        "severity_kind = \"area\"\nseverity = 0.5",
        "rheology = \"power-law\"",
        0,
    ));
    let wide = dp(&case(
        "severity_kind = \"area\"\nseverity = 0.5",
        "rheology = \"power-law\"\nmu_min = 1e-5\nmu_max = 0.56",
        0,
    ));
    assert!((wide - pl).abs() < 5e-3 * pl, "{wide} vs {pl}");
}

/// Grid convergence on levels 0, 1, 2 (Carreau–Yasuda, 50 %): the level-1 → 2 change in ΔP and
/// peak velocity is smaller than the level-0 → 1 change, and below 2 %.
/// Slow: `cargo test --release --test stenosis2d -- --ignored trends::`.
#[test]
#[ignore]
fn grid_convergence() {
    let cy = "rheology = \"carreau-yasuda\"";
    let r: Vec<(f64, f64)> = (0..=2)
        .map(|l| {
            let s = case("severity_kind = \"area\"\nseverity = 0.5", cy, l)
                .run()
                .unwrap()
                .summary;
            eprintln!(
                "level {l}: {} dofs, dp {:.4} Pa, u_max {:.5} m/s",
                s.dofs, s.dp_pa, s.u_max_m_s
            );
            (s.dp_pa, s.u_max_m_s)
        })
        .collect();
    let d01 = (r[1].0 - r[0].0).abs();
    let d12 = (r[2].0 - r[1].0).abs();
    assert!(d12 < d01 && d12 < 0.02 * r[2].0, "{r:?}");
    let u01 = (r[1].1 - r[0].1).abs();
    let u12 = (r[2].1 - r[1].1).abs();
    assert!(u12 < u01 && u12 < 0.02 * r[2].1, "{r:?}");
}

/// The steady ∂ΔP/∂Q of summary.json (one sensitivity solve with the Newton factorisation)
/// agrees with a central finite difference of two steady solves (independent check) within 2 %.
#[test]
fn steady_ddp_dq_matches_finite_difference() {
    let cy = "rheology = \"carreau-yasuda\"";
    let at = |q: f64| {
        let text = format!(
            "[vessel]\nupstream_d = 3.0\ndownstream_d = 8.0\n[lesion]\nseverity = 0.6\nseverity_kind = \"area\"\n[blood]\n{cy}\n[flow]\nflow_ml_s = {q}\n[mesh]\nlevel = 0\n[solver]\nthreads = 1\n[output]\nvtk = false\n"
        );
        CaseFile::parse(&text)
            .unwrap()
            .validate(Path::new("."))
            .unwrap()
            .run()
            .unwrap()
            .summary
    };
    let s = at(2.0);
    let (p, m) = (at(2.002), at(1.998));
    let fd = (p.dp_pa - m.dp_pa) / (0.004e-6);
    assert!(
        (s.ddp_dq_pa_s_m3 - fd).abs() < 0.02 * fd,
        "{} vs {fd}",
        s.ddp_dq_pa_s_m3
    );
}

/// A `table` lesion given as a CSV sampling of the cosine lesion (every 0.05 mm) reproduces
/// the cosine result: ΔP within 0.5 % (a second, independent description of the same wall).
#[test]
fn table_profile_reproduces_cosine() {
    let dir = tmp_dir("table");
    let (r0, d) = (1.5f64, 3.0f64);
    let (up, ls, down) = (3.0 * d, 2.0 * d, 8.0 * d);
    let delta = 1.0 - (1.0f64 - 0.5).sqrt();
    let mut csv = String::from("z_mm,r_mm\n");
    let n = ((up + ls + down) / 0.05).round() as usize;
    for k in 0..=n {
        let z = k as f64 * 0.05;
        let x = z - up - 0.5 * ls;
        let r = if x.abs() <= 0.5 * ls {
            r0 * (1.0 - delta * 0.5 * (1.0 + (2.0 * std::f64::consts::PI * x / ls).cos()))
        } else {
            r0
        };
        csv.push_str(&format!("{z},{r}\n"));
    }
    std::fs::write(dir.join("profile.csv"), csv).unwrap();
    let nt = "rheology = \"newtonian\"";
    let cosine = dp(&case("severity_kind = \"area\"\nseverity = 0.5", nt, 0));
    let text = format!(
        "[vessel]\nupstream_d = 3.0\ndownstream_d = 8.0\n[lesion]\nshape = \"table\"\nprofile_csv = \"profile.csv\"\n[blood]\n{nt}\n[flow]\nflow_ml_s = 2.0\n[mesh]\nlevel = 0\n[solver]\nthreads = 1\n[output]\nvtk = false\n"
    );
    let table = CaseFile::parse(&text)
        .unwrap()
        .validate(&dir)
        .unwrap()
        .run()
        .unwrap()
        .summary
        .dp_pa;
    eprintln!("table {table:.4} Pa, cosine {cosine:.4} Pa");
    assert!(
        (table - cosine).abs() < 5e-3 * cosine,
        "table {table} cosine {cosine}"
    );
}
