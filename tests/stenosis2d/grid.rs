//! The graded mesh layout and the grid-convergence study (`local2d --grid-study`): where the
//! cells go, the mesh settings and inputs that are refused, and the accuracy of the default
//! resolution against Richardson extrapolation (`#[ignore]`d, slow:
//! `cargo test --test stenosis2d -- --ignored grid::`).

use super::cli::run;
use crate::common::tmp_dir;
use hemocosim::stenosis2d::grid_study::{self, REFINEMENTS};
use hemocosim::stenosis2d::{
    Case, CaseFile, GradedSpec, LesionShape, Mesh, MeshSpec, RunError, SeverityKind, Vessel,
};
use std::path::Path;

fn case(text: &str) -> Result<Case, String> {
    CaseFile::parse(text)
        .map_err(|e| e.to_string())?
        .validate(Path::new("."))
        .map_err(|e| e.to_string())
}

fn irregular(severity: f64) -> Vessel {
    let r = 1.5e-3;
    Vessel {
        radius: r,
        outlet_radius: r,
        upstream: 10.0 * r,
        lesion_length: 4.0 * r,
        downstream: 30.0 * r,
        severity,
        severity_kind: SeverityKind::Diameter,
        shape: LesionShape::Irregular {
            amplitude: 0.05,
            ripples: 6,
        },
    }
}

/// The default graded mesh of an irregular lesion has at least `wall_points_per_ripple` wall
/// vertices in every ripple wavelength Ls/N (counted on the mesh), its axial cells grow by at
/// most the growth ratio (plus the equidistribution's rounding) and are no larger than
/// `max_cell_d` diameters; refinement 1.5 multiplies the axial and radial cell counts by 1.5.
#[test]
fn graded_mesh_resolves_every_ripple() {
    let v = irregular(0.7);
    let g = GradedSpec::default();
    let m = Mesh::build(&v, &MeshSpec::Graded(g)).unwrap();
    let z = &m.z_vertices;
    let wavelength = v.lesion_length / 6.0;
    let start = v.upstream;
    for k in 0..6 {
        let (a, b) = (
            start + k as f64 * wavelength,
            start + (k + 1) as f64 * wavelength,
        );
        let n = z.iter().filter(|&&x| x >= a && x < b).count();
        assert!(
            n as f64 >= g.wall_points_per_ripple,
            "ripple {k}: {n} wall points"
        );
    }
    let d = v.diameter();
    for w in z.windows(3) {
        let (h0, h1) = (w[1] - w[0], w[2] - w[1]);
        assert!(h1 / h0 <= g.growth * 1.02 && h0 / h1 <= g.growth * 1.02);
        assert!(h1 <= g.max_cell_d * d * 1.02);
    }
    let fine = Mesh::build(&v, &MeshSpec::Graded(g).refined(1.5)).unwrap();
    let ratio = fine.nz as f64 / m.nz as f64;
    assert!((ratio - 1.5).abs() < 0.02, "{ratio}");
    assert_eq!(fine.nr, (g.radial_cells as f64 * 1.5).round() as usize);
}

/// Too few wall points per ripple and the other out-of-range graded settings are one error
/// naming the field; a key of the uniform layout without `level` is refused too.
#[test]
fn bad_mesh_settings_name_the_field() {
    for (mesh, field) in [
        (
            "wall_points_per_ripple = 4.0",
            "mesh.wall_points_per_ripple",
        ),
        ("lesion_cells_per_d = 2.0", "mesh.lesion_cells_per_d"),
        ("growth = 1.0", "mesh.growth"),
        ("refinement = 20.0", "mesh.refinement"),
        ("jet_cells_per_d = 0.5", "mesh.jet_cells_per_d"),
        ("wall_clustering = 5.0", "mesh.wall_clustering"),
        ("cells_per_d = 10", "mesh.cells_per_d"),
        ("level = 1\nrefinement = 2.0", "mesh.refinement"),
    ] {
        let err = case(&format!(
            "[lesion]\nseverity_kind = \"area\"\nshape = \"irregular\"\n[mesh]\n{mesh}\n"
        ))
        .unwrap_err();
        assert!(err.contains(field), "{mesh}: {err}");
    }
}

/// `flow_ml_s = 1e9` (a unit slip) ends at once with the throat Reynolds number named, exit 1,
/// before any mesh is built.
#[test]
fn absurd_flow_is_refused_up_front() {
    let dir = tmp_dir("absurd-flow");
    let t0 = std::time::Instant::now();
    let out = run(
        &dir,
        "[lesion]\nseverity_kind = \"area\"\n[flow]\nflow_ml_s = 1e9\n",
        &[],
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("flow.q") && err.contains("throat Reynolds"),
        "{err}"
    );
    assert!(!dir.join("out/summary.json").exists());
    // not a timing assertion on the solver: nothing is solved at all
    assert!(t0.elapsed().as_secs() < 30);
}

/// A 70 % diameter lesion with only 2 D of vessel after it: the jet's recirculation leaves the
/// domain, and the run says so instead of reporting a truncated answer.
#[test]
fn recirculation_reaching_the_outlet_is_refused() {
    let c = case(
        "[vessel]\nupstream_d = 2.0\ndownstream_d = 1.0\n[lesion]\nseverity = 0.7\nseverity_kind = \"diameter\"\n[flow]\nflow_ml_s = 2.0\n[mesh]\nrefinement = 0.5\n",
    )
    .unwrap();
    match c.run() {
        Err(RunError::RecirculationAtOutlet { outlet_d, .. }) => {
            assert!((outlet_d - 2.0).abs() < 1e-9, "{outlet_d}")
        }
        other => panic!("expected the recirculation error, got {other:?}"),
    }
}

/// The grid study of a small smooth case (50 % area, 1 ml/s, coarse refinements 0.5, 0.75,
/// 1.125): the three ΔP converge monotonically, the errors against the extrapolated value
/// shrink with refinement, and the CSV has a row per resolution and figure.
#[test]
fn grid_study_extrapolates_a_converging_case() {
    let dir = tmp_dir("grid-study");
    let out = run(
        &dir,
        "[vessel]\nupstream_d = 3.0\ndownstream_d = 8.0\n[lesion]\nseverity_kind = \"area\"\n[flow]\nflow_ml_s = 1.0\n[output]\nvtk = false\n",
        &["--grid-study", "--refinements", "0.5,0.75,1.125"],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let csv = std::fs::read_to_string(dir.join("out/grid_study.csv")).unwrap();
    let rows: Vec<Vec<&str>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .filter(|r: &Vec<&str>| r[6] == "dp_pa")
        .collect();
    assert_eq!(rows.len(), 3, "{csv}");
    let err: Vec<f64> = rows.iter().map(|r| r[11].parse().unwrap()).collect();
    assert!(
        err[0].abs() > err[1].abs() && err[1].abs() > err[2].abs(),
        "{err:?}"
    );
    assert!(err[2].abs() < 1.0, "{err:?}");
}

/// The default resolution is grid-converged where it is hardest: 70 % diameter (91 % area),
/// smooth and irregular, Newtonian and Carreau–Yasuda, 2 ml/s, 50 D downstream. ΔP at
/// refinement 1 within 1 % of the Richardson limit from refinements 1, 1.5, 2.25 (an
/// independent check of the resolution: the extrapolation uses only finer meshes of the same
/// family). Slow (minutes): `cargo test --test stenosis2d -- --ignored grid::`.
#[test]
#[ignore]
fn default_resolution_within_one_percent_at_70_percent_diameter() {
    for shape in ["cosine", "irregular"] {
        for rheology in ["newtonian", "carreau-yasuda"] {
            let c = case(&format!(
                "[vessel]\ndownstream_d = 50.0\n[lesion]\nseverity = 0.7\nseverity_kind = \"diameter\"\nshape = \"{shape}\"\n[blood]\nrheology = \"{rheology}\"\n[flow]\nflow_ml_s = 2.0\n[output]\nvtk = false\n"
            ))
            .unwrap();
            let s = grid_study::run(&c, &REFINEMENTS).unwrap();
            let e = s.error_pct(0, 0).unwrap();
            assert!(e.abs() <= 1.0, "{shape} {rheology}: ΔP error {e:.2} %");
        }
    }
}
