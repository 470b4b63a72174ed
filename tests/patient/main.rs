//! Patient-specific trees: a centerline tree as the 1D network's left coronary tree (Murray's
//! flow split, the lesion's Poiseuille drop), and through real files: centerlines written by VTK itself
//! (`tests/python/write_centerlines.py`, the `vtk` package's `vtkXMLPolyDataWriter`, laid out as
//! vmtk's `vmtkbranchextractor` writes them) read back, their tree rebuilt and their lesion
//! graded against the one built (the analytic answer: a cosine lesion of known %DS and length).
//!
//! `cargo test --test patient`; the files need `HEMOCOSIM_PYTHON` (set by `tools/test`), and the
//! tests that write them are skipped without it.

#[path = "../common/mod.rs"]
mod common;
mod report;

mod command;

use std::path::Path;
use std::process::Command;

use hemocosim::network1d::{Network, Probe, SchemeKind, Simulation, SolverOptions, StepStats};
use hemocosim::patient::centerline::{Branch, Centerline, Sample};
use hemocosim::patient::grading::{grade, GradingOptions};
use hemocosim::patient::network::{network, vessel_name, IMAGE_PRESSURE};
use hemocosim::patient::vtp::{parse_vtp, read_polydata, VtpError};
use hemocosim::units::{ML_M3, MMHG_PA, MM_M};

/// Writes the test tree to `out` with the writer script and `args`.
pub(crate) fn write(python: &str, out: &Path, args: &[&str]) {
    let script = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/python/write_centerlines.py"
    );
    let o = Command::new(python)
        .arg(script)
        .arg(out)
        .args(args)
        .output()
        .expect("run the centerline writer");
    assert!(
        o.status.success(),
        "writer failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// vmtk's layout (appended base64, zlib blocks, UInt32 headers), inline binary with UInt64
/// headers and no compression, and ASCII: the same tree each time — three branches (the root,
/// the LAD and the diagonal; the bifurcation pieces left out), lengths 20, 50 and 30 mm — and
/// one lesion on the LAD found as built, 50 % DS and 10 mm: within 2 % DS and 1 mm, 20 mm into
/// the branch.
#[test]
fn vtk_centerlines_round_trip_to_the_lesion_built() {
    let Some(python) = common::python("the VTK centerline round trip") else {
        return;
    };
    let dir = common::tmp_dir("round_trip");
    let layouts: [(&str, &[&str]); 3] = [
        ("vmtk", &[]),
        (
            "binary",
            &["--mode", "binary", "--header", "UInt64", "--no-compression"],
        ),
        ("ascii", &["--mode", "ascii"]),
    ];
    let mut first = None;
    for (name, args) in layouts {
        let path = dir.join(format!("{name}.vtp"));
        write(&python, &path, args);
        let text = std::fs::read_to_string(&path).unwrap();
        if name == "vmtk" {
            assert!(text.contains("vtkZLibDataCompressor") && text.contains("encoding=\"base64\""));
        }
        let c = parse_vtp(&text).unwrap();
        let ids: Vec<(u32, Option<u32>)> = c.branches.iter().map(|b| (b.id, b.parent)).collect();
        assert_eq!(ids, vec![(0, None), (2, Some(0)), (3, Some(0))], "{name}");
        let lengths: Vec<f64> = c.branches.iter().map(|b| b.length() / MM_M).collect();
        for (l, want) in lengths.iter().zip([20.0, 50.0, 30.0]) {
            assert!((l - want).abs() < 1e-6, "{name}: {lengths:?}");
        }
        let lesions = grade(&c, &GradingOptions::default());
        assert_eq!(lesions.len(), 1, "{name}: {lesions:?}");
        let l = lesions[0];
        eprintln!(
            "{name}: lesion on branch {} at {:.2} mm: {:.2} % DS, {:.2} % AS, {:.2} mm long, MLD {:.3} mm, RD {:.3} mm",
            l.branch,
            l.s_mld / MM_M,
            100.0 * l.ds,
            100.0 * l.area_stenosis,
            l.length() / MM_M,
            l.mld / MM_M,
            l.reference_diameter / MM_M
        );
        assert_eq!(l.branch, 2);
        assert!((l.ds - 0.5).abs() < 0.02, "{name}: {}", l.ds);
        assert!(
            (l.length() / MM_M - 10.0).abs() < 1.0,
            "{name}: {}",
            l.length() / MM_M
        );
        assert!(
            (l.s_mld / MM_M - 20.0).abs() < 0.25,
            "{name}: {}",
            l.s_mld / MM_M
        );
        // every layout gives the same tree to the file's precision
        match &first {
            None => first = Some(c),
            Some(f) => assert_eq!(f, &c, "{name}"),
        }
    }
}

/// SimVascular's layout (whole paths with their shared points stored once, point arrays
/// `BranchId`, `BifurcationId`, `CenterlineId`, `Path`): the same three branches, numbered as
/// SimVascular numbers them (root 0, LAD 1, diagonal 2; the bifurcation points in none), with the
/// same lengths, and the lesion found as built (within 2 % DS and 1 mm) 20 mm into the LAD.
#[test]
fn simvascular_centerlines_give_the_same_tree_and_lesion() {
    let Some(python) = common::python("the SimVascular centerline round trip") else {
        return;
    };
    let path = common::tmp_dir("simvascular").join("tree.vtp");
    write(&python, &path, &["--simvascular"]);
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.contains("Name=\"BranchId\"") && text.contains("Name=\"BifurcationId\""));
    let c = parse_vtp(&text).unwrap();
    let ids: Vec<(u32, Option<u32>)> = c.branches.iter().map(|b| (b.id, b.parent)).collect();
    assert_eq!(ids, vec![(0, None), (1, Some(0)), (2, Some(0))]);
    let lengths: Vec<f64> = c.branches.iter().map(|b| b.length() / MM_M).collect();
    for (l, want) in lengths.iter().zip([20.0, 50.0, 30.0]) {
        assert!((l - want).abs() < 1e-6, "{lengths:?}");
    }
    let l = grade(&c, &GradingOptions::default());
    assert_eq!(l.len(), 1, "{l:?}");
    eprintln!(
        "simvascular: branch {}, {:.2} % DS, {:.2} mm at {:.2} mm",
        l[0].branch,
        100.0 * l[0].ds,
        l[0].length() / MM_M,
        l[0].s_mld / MM_M
    );
    assert_eq!(l[0].branch, 1);
    assert!((l[0].ds - 0.5).abs() < 0.02 && (l[0].length() / MM_M - 10.0).abs() < 1.0);
    assert!((l[0].s_mld / MM_M - 20.0).abs() < 0.25);
}

/// A 70 % DS, 15 mm lesion written the vmtk way is graded as built too.
#[test]
fn a_severe_lesion_is_graded_as_built() {
    let Some(python) = common::python("the VTK centerline round trip") else {
        return;
    };
    let path = common::tmp_dir("severe").join("tree.vtp");
    write(&python, &path, &["--ds", "0.7", "--length", "15"]);
    let c = parse_vtp(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let l = grade(&c, &GradingOptions::default());
    assert_eq!(l.len(), 1, "{l:?}");
    eprintln!(
        "severe: {:.2} % DS, {:.2} mm",
        100.0 * l[0].ds,
        l[0].length() / MM_M
    );
    assert!((l[0].ds - 0.7).abs() < 0.02 && (l[0].length() / MM_M - 15.0).abs() < 1.0);
}

/// The same tree as `vmtkcenterlines` writes it, whole paths not yet split into branches: the
/// importer splits them where they part (half a radius apart), giving the root and two
/// children; the lesion is found as built (within 2 % DS and 1 mm), on the LAD, 20 mm past the
/// bifurcation plus the part of the bifurcation the split leaves to the child.
#[test]
fn unsplit_centerlines_are_split_where_they_part() {
    let Some(python) = common::python("the VTK centerline round trip") else {
        return;
    };
    let path = common::tmp_dir("raw").join("tree.vtp");
    write(&python, &path, &["--raw"]);
    let c = parse_vtp(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let ids: Vec<(u32, Option<u32>)> = c.branches.iter().map(|b| (b.id, b.parent)).collect();
    assert_eq!(ids, vec![(0, None), (1, Some(0)), (2, Some(0))]);
    let lengths: Vec<f64> = c.branches.iter().map(|b| b.length() / MM_M).collect();
    eprintln!("raw: branch lengths {lengths:.2?} mm (built 20 + 3.2 bifurcation, 50, 30)");
    // the root: 20 mm and the first part of the bifurcation
    assert!(lengths[0] > 20.0 && lengths[0] < 23.2, "{lengths:?}");
    let l = grade(&c, &GradingOptions::default());
    assert_eq!(l.len(), 1, "{l:?}");
    let lad = c.branch(l[0].branch).unwrap();
    eprintln!(
        "raw: {:.2} % DS, {:.2} mm, at {:.2} mm on branch {} ({:.2} mm long)",
        100.0 * l[0].ds,
        l[0].length() / MM_M,
        l[0].s_mld / MM_M,
        l[0].branch,
        lad.length() / MM_M
    );
    assert_eq!(lad.parent, Some(0));
    assert!(lad.length() / MM_M > 50.0 && lad.length() / MM_M < 53.2);
    assert!((l[0].ds - 0.5).abs() < 0.02 && (l[0].length() / MM_M - 10.0).abs() < 1.0);
    // 20 mm into the LAD, which starts up to the 3.2 mm bifurcation piece earlier here
    let past = l[0].s_mld / MM_M - (lad.length() / MM_M - 50.0);
    assert!((past - 20.0).abs() < 0.25, "{past}");
}

/// Bad files: each one error naming what is missing or broken.
#[test]
fn bad_vtp_files_are_refused() {
    let poly = |body: &str| {
        format!(
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" byte_order=\"LittleEndian\"><PolyData><Piece NumberOfPoints=\"2\" NumberOfLines=\"1\">{body}</Piece></PolyData></VTKFile>"
        )
    };
    let points = "<Points><DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">0 0 0 0 0 1</DataArray></Points>";
    let lines = "<Lines><DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">0 1</DataArray><DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">2</DataArray></Lines>";
    let cells = "<CellData><DataArray type=\"Int32\" Name=\"CenterlineIds\" format=\"ascii\">0</DataArray><DataArray type=\"Int32\" Name=\"TractIds\" format=\"ascii\">0</DataArray><DataArray type=\"Int32\" Name=\"GroupIds\" format=\"ascii\">0</DataArray></CellData>";
    let radius = |r: &str| {
        format!("<PointData><DataArray type=\"Float64\" Name=\"MaximumInscribedSphereRadius\" format=\"ascii\">{r}</DataArray></PointData>")
    };
    // a good one, to know the failures below are each due to their one change
    let good = poly(&format!("{}{cells}{points}{lines}", radius("1.0 0.9")));
    let c = parse_vtp(&good).unwrap();
    assert_eq!(c.branches.len(), 1);
    let msg = |t: &str| parse_vtp(t).unwrap_err().to_string();
    // a branch without radius
    let m = msg(&poly(&format!("{cells}{points}{lines}")));
    assert!(m.contains("MaximumInscribedSphereRadius"), "{m}");
    // a negative radius
    let m = msg(&poly(&format!(
        "{}{cells}{points}{lines}",
        radius("1.0 -0.9")
    )));
    assert!(m.contains("radius must be > 0"), "{m}");
    // a radius array of the wrong length
    let m = msg(&poly(&format!("{}{cells}{points}{lines}", radius("1.0"))));
    assert!(m.contains("holds 1 values for 2 points"), "{m}");
    // group ids without the tract ids
    let m = msg(&poly(&format!(
        "{}{}{points}{lines}",
        radius("1.0 0.9"),
        cells.replace("Name=\"TractIds\"", "Name=\"Other\"")
    )));
    assert!(m.contains("no cell array `TractIds`"), "{m}");
    // a line naming a point that is not there
    let m = msg(&poly(&format!(
        "{}{cells}{points}{}",
        radius("1.0 0.9"),
        lines.replace(">0 1<", ">0 5<")
    )));
    assert!(m.contains("names point 5"), "{m}");
    // not PolyData, not XML
    assert!(
        msg(&good.replace("PolyData\" byte", "UnstructuredGrid\" byte"))
            .contains("not a VTK PolyData file")
    );
    assert!(matches!(
        read_polydata("<VTKFile"),
        Err(VtpError::Format(_))
    ));
    // truncated binary data
    let m = msg(&poly(&format!(
        "<PointData><DataArray type=\"Float64\" Name=\"MaximumInscribedSphereRadius\" format=\"binary\">EAAAAAAAAAAAAPA/</DataArray></PointData>{cells}{points}{lines}"
    )));
    assert!(m.contains("end early"), "{m}");
}

/// A straight branch along z of `len` mm, radius `r0` → `r1` mm, with an optional cosine
/// lesion (centre, length [mm], DS), samples every 0.5 mm.
fn branch(
    id: u32,
    parent: Option<u32>,
    len: f64,
    (r0, r1): (f64, f64),
    lesion: Option<(f64, f64, f64)>,
) -> Branch {
    let n = (len / 0.5).round() as usize;
    let samples = (0..=n)
        .map(|k| {
            let s = len * k as f64 / n as f64;
            let mut r = r0 + (r1 - r0) * s / len;
            if let Some((c, l, d)) = lesion {
                if (s - c).abs() <= 0.5 * l {
                    r *= 1.0 - d * 0.5 * (1.0 + (2.0 * std::f64::consts::PI * (s - c) / l).cos());
                }
            }
            Sample {
                s: s * MM_M,
                x: [0.0, 0.0, s * MM_M],
                r: r * MM_M,
            }
        })
        .collect();
    Branch {
        id,
        parent,
        samples,
    }
}

/// Mean flow at the middle and mean pressures at the inlet and outlet [m³/s, Pa] of each vessel
/// in `names` over the eighth cycle (box scheme, Δt = 2 ms; the Kim beds' slowest time
/// constant has decayed by then, as in `network1d::coronary_tree`).
fn means(net: Network, names: &[String]) -> Vec<(f64, f64, f64)> {
    let mut sim = Simulation::new(
        net,
        &SolverOptions {
            scheme: SchemeKind::Box,
            ..Default::default()
        },
    )
    .unwrap();
    let period = sim.period();
    let mut acc = StepStats::default();
    sim.advance_to(7.0 * period, &mut acc).unwrap();
    let probes: Vec<[Probe; 3]> = names
        .iter()
        .map(|n| {
            ["mid.q", "inlet.p", "outlet.p"]
                .map(|q| Probe::parse(&format!("{n}.{q}"), &sim.network).unwrap())
        })
        .collect();
    let mut sums = vec![(0.0, 0.0, 0.0); names.len()];
    let (t0, samples) = (sim.state.t, 200);
    for k in 1..=samples {
        sim.advance_to(t0 + period * k as f64 / samples as f64, &mut acc)
            .unwrap();
        for (s, p) in sums.iter_mut().zip(&probes) {
            let v = p
                .each_ref()
                .map(|p| sim.solver.probe(&sim.network, &sim.state, p));
            s.0 += v[0] / samples as f64;
            s.1 += v[1] / samples as f64;
            s.2 += v[2] / samples as f64;
        }
    }
    sums
}

/// A centerline tree as the left coronary tree of the 1D network: a root (20 mm, Ø 4 → 3.6 mm),
/// an LAD (60 mm, Ø 3.2 → 2.4 mm) and a diagonal (40 mm, Ø 2.2 → 1.8 mm). Without a lesion the
/// beds share the flow by Murray's law: the LAD's and the diagonal's mean flows in the ratio of
/// their inlet diameters cubed within 5 %, the left flow in 0.6–2 mL/s. With a 50 % DS, 10 mm
/// cosine lesion on the LAD, the LAD's mean inlet-to-outlet pressure drop grows by the
/// Poiseuille integral of the narrowing at its mean flow, 8μQ/π ∫ (r⁻⁴ − r_ref⁻⁴) dx (the
/// analytic answer for the 1D model's viscous term; the convective terms give back over the
/// lesion's far side what they take on its near side), with the radii those of the wall at the
/// lesion's mean pressure (r = r_img (1 + (p̄ − p_img) / G), G = (4/3) E h / r_img, the tube
/// law), within 5 %.
#[test]
fn a_centerline_tree_becomes_the_left_coronary_tree() {
    let tree = |lesion| {
        Centerline::new(vec![
            branch(0, None, 20.0, (2.0, 1.8), None),
            branch(1, Some(0), 60.0, (1.6, 1.2), lesion),
            branch(2, Some(0), 40.0, (1.1, 0.9), None),
        ])
        .unwrap()
    };
    let names: Vec<String> = [0, 1, 2].map(vessel_name).to_vec();
    let healthy = means(network("tree", &tree(None)).unwrap(), &names);
    let (q_lad, q_diag) = (healthy[1].0, healthy[2].0);
    let murray = (3.2f64 / 2.2).powi(3);
    eprintln!(
        "healthy: left flow {:.3} mL/s, LAD {:.3}, diagonal {:.3} mL/s (ratio {:.3}, Murray {murray:.3}); LAD drop {:.3} mmHg",
        healthy[0].0 / ML_M3,
        q_lad / ML_M3,
        q_diag / ML_M3,
        q_lad / q_diag,
        (healthy[1].1 - healthy[1].2) / MMHG_PA
    );
    assert!((q_lad / q_diag / murray - 1.0).abs() < 0.05);
    assert!(healthy[0].0 / ML_M3 > 0.6 && healthy[0].0 / ML_M3 < 2.0);
    let lesion = (20.0, 10.0, 0.5);
    let net = network("tree", &tree(Some(lesion))).unwrap();
    let mu = net.blood.viscosity;
    let lad = net.vessels[net.vessel_id(&vessel_name(1)).unwrap().index()].clone();
    let stenosed = means(net, &names);
    let q = stenosed[1].0;
    let p_mean = 0.5 * (stenosed[1].1 + stenosed[1].2) - IMAGE_PRESSURE;
    let g = 4.0 / 3.0 * lad.young_modulus * lad.wall_thickness.unwrap();
    let distended = |r: f64| r * (1.0 + p_mean * r / g);
    // ∫ (r⁻⁴ − r_ref⁻⁴) dx over the lesion, midpoint rule on 2 000 pieces [m⁻³]
    let (c, l, d) = lesion;
    let integral: f64 = (0..2000)
        .map(|k| {
            let s = c - 0.5 * l + l * (k as f64 + 0.5) / 2000.0;
            let r_ref = (1.6 + (1.2 - 1.6) * s / 60.0) * MM_M;
            let r =
                r_ref * (1.0 - d * 0.5 * (1.0 + (2.0 * std::f64::consts::PI * (s - c) / l).cos()));
            (distended(r).powi(-4) - distended(r_ref).powi(-4)) * l * MM_M / 2000.0
        })
        .sum();
    let expected = 8.0 * mu * q / std::f64::consts::PI * integral;
    let extra = (stenosed[1].1 - stenosed[1].2) - (healthy[1].1 - healthy[1].2);
    eprintln!(
        "50 % DS: LAD flow {:.3} mL/s, extra drop {:.3} mmHg against Poiseuille {:.3} mmHg",
        q / ML_M3,
        extra / MMHG_PA,
        expected / MMHG_PA
    );
    assert!(
        (extra / expected - 1.0).abs() < 0.1,
        "{extra} against {expected}"
    );
    assert!(q < q_lad);
}
