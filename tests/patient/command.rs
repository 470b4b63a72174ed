//! `hemocosim patient`: a VTK centerline tree (vmtk's layout, written by the `vtk` package)
//! through grading, the 1D network and the two-way co-simulation of its lesion, to the files of
//! the run; bad trees are one error each.

use crate::common::{self, hemocosim, read_json};

/// A cheap coupled scenario for the lesion's runs: a coarse uniform 2D mesh, 1 ms windows,
/// one warm-up and one coupled cycle.
const FAST: &str = r#"
[lesion]
rheology = "newtonian"
cells_per_d = 3
radial_cells = 4
dt_s = 1e-3
[coupling]
window_s = 1e-3
[run]
cycles = 1
warmup_cycles = 1
"#;

/// The 50 % DS, 10 mm lesion built 20 mm into the LAD is found (within 2 % DS and 1 mm) and
/// gets an FFR below 1 and above the resting Pd/Pa's complement (hyperaemia lowers the ratio);
/// P_d is read short of the 25 mm default because the tree ends sooner; every output file is
/// written, the report names the lesion, and each run left its recording.
#[test]
fn a_vtk_tree_gives_ffr_per_lesion_and_a_report() {
    let Some(python) = common::python("the patient command on a VTK tree") else {
        return;
    };
    let dir = common::tmp_dir("tree");
    let tree = dir.join("tree.vtp");
    crate::write(&python, &tree, &[]);
    std::fs::write(dir.join("fast.toml"), FAST).unwrap();
    let out = dir.join("out");
    let o = hemocosim([
        "patient".as_ref(),
        tree.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
        "--scenario".as_ref(),
        dir.join("fast.toml").as_os_str(),
    ]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{text}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    eprintln!("{text}");
    let s = read_json(out.join("summary.json"));
    let lesions = s["lesions"].as_array().unwrap();
    assert_eq!(lesions.len(), 1, "{lesions:?}");
    let l = &lesions[0];
    assert_eq!(l["id"], "L1");
    assert_eq!(l["vessel"], "branch_2");
    assert!((l["ds"].as_f64().unwrap() - 0.5).abs() < 0.02);
    assert!((l["length_mm"].as_f64().unwrap() - 10.0).abs() < 1.0);
    let ffr = l["ffr"].as_f64().unwrap();
    let rest = l["pd_pa_rest"].as_f64().unwrap();
    assert!(
        ffr > 0.5 && ffr < rest && rest < 1.0,
        "FFR {ffr}, rest Pd/Pa {rest}"
    );
    let pd_at = l["p_d_distance_mm"].as_f64().unwrap();
    assert!(pd_at > 0.0 && pd_at < 25.0, "P_d at {pd_at} mm");
    for f in [
        "lesions.csv",
        "tree.png",
        "pressure_L1.png",
        "report.html",
        "network.toml",
        "runs/L1-rest/run.mcap",
        "runs/L1-hyperaemia/run.mcap",
    ] {
        assert!(out.join(f).exists(), "{f}");
    }
    let csv = std::fs::read_to_string(out.join("lesions.csv")).unwrap();
    assert!(
        csv.lines().nth(1).unwrap().starts_with("L1,2,branch_2,"),
        "{csv}"
    );
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("L1") && html.contains("data:image/png;base64,"));
}

/// A tree file of no known kind, an svOneDSolver model and a tree with a negative radius are
/// each one error naming the file and the problem.
#[test]
fn bad_trees_are_one_error_each() {
    let dir = common::tmp_dir("bad");
    let csv = dir.join("neg.csv");
    std::fs::write(
        &csv,
        "branch,parent,s,x,y,z,r\n0,,0,0,0,0,1.5\n0,,1,0,0,1,-1\n",
    )
    .unwrap();
    let model = dir.join("model.in");
    std::fs::write(&model, "MODEL m\n").unwrap();
    let other = dir.join("tree.stl");
    std::fs::write(&other, "solid\n").unwrap();
    for (path, needle) in [
        (&csv, "radius"),
        (&model, "svOneDSolver model has no centerline"),
        (&other, "a .vtp or a .csv file"),
    ] {
        let o = hemocosim([
            "patient".as_ref(),
            path.as_os_str(),
            "--out".as_ref(),
            dir.join("o").as_os_str(),
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{}", path.display());
        assert_eq!(err.matches("error:").count(), 1, "{err}");
        assert!(err.contains(needle), "`{needle}` not in {err}");
    }
}
