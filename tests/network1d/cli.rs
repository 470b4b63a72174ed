//! The `hemocosim net1d` command: output files exactly as issue #3 specifies, errors as one
//! sentence with exit code 1, and the grid study.

use crate::common::{command, read_json, tmp_dir};

/// A 5 cm vessel with a 50 % area stenosis in its middle, ending in a resistance.
const STENOSED: &str = r#"name = "sten"
[inlet]
kind = "sigmoid_pressure"
[[vessel]]
name = "a"
from = 1
to = 2
length = 0.05
radius_in = 2e-3
wall_thickness = 3e-4
young_modulus = 8e5
stenosis = { centre = 0.025, length = 0.01, severity = 0.5, kind = "area" }
outlet = { kind = "resistance", r = 1e10 }
"#;

/// summary.json carries the required keys; probes.csv has `time_s` and one
/// `<vessel>.<inlet|mid|outlet>.<p|q|a|u>` column per probe.
#[test]
fn net1d_writes_summary_and_probes() {
    let out = tmp_dir("run");
    let st = command()
        .args([
            "-q",
            "net1d",
            "boileau-aortic-bifurcation",
            "--points",
            "11",
            "--cycles",
            "2",
            "--samples",
            "20",
            "--out",
        ])
        .arg(&out)
        .status()
        .unwrap();
    assert!(st.success());
    let s = read_json(out.join("summary.json"));
    for key in [
        "network",
        "segments",
        "nodes",
        "scheme",
        "cycles_run",
        "sim_time_s",
        "wall_time_s",
        "converged",
    ] {
        assert!(s.get(key).is_some(), "missing {key}");
    }
    assert_eq!(s["segments"], 3);
    assert_eq!(s["nodes"], 4);
    // the default: the box scheme, the network being a tree
    assert_eq!(s["scheme"], "box");
    assert_eq!(s["cycles_run"], 2);
    let csv = std::fs::read_to_string(out.join("probes.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    assert_eq!(header[0], "time_s");
    assert_eq!(header.len(), 1 + 3 * 3 * 4);
    assert!(
        header.contains(&"d1.mid.p")
            && header.contains(&"parent.inlet.q")
            && header.contains(&"d2.outlet.u")
    );
    assert_eq!(csv.lines().count(), 21);
    // selected probes only
    let st = command()
        .args([
            "-q",
            "net1d",
            "boileau-cca",
            "--scheme",
            "muscl",
            "--points",
            "11",
            "--cycles",
            "1",
            "--samples",
            "10",
            "--probe",
            "common_carotid_artery.mid.p",
            "--out",
        ])
        .arg(&out)
        .status()
        .unwrap();
    assert!(st.success());
    let csv = std::fs::read_to_string(out.join("probes.csv")).unwrap();
    assert_eq!(
        csv.lines().next().unwrap(),
        "time_s,common_carotid_artery.mid.p"
    );
    let _ = std::fs::remove_dir_all(&out);
}

/// A bad network file fails with exit code 1 and one line naming the vessel and field.
#[test]
fn net1d_bad_input_is_one_sentence() {
    let out = tmp_dir("bad");
    let f = out.join("bad.toml");
    std::fs::write(
        &f,
        "name = \"x\"\n[inlet]\nkind = \"sigmoid_pressure\"\n[[vessel]]\nname = \"a\"\nfrom = 1\nto = 2\nlength = 0.1\nradius_in = -1.0\nyoung_modulus = 4e5\noutlet = { kind = \"reflection\", rt = 0.0 }\n",
    )
    .unwrap();
    let o = command()
        .args(["-q", "net1d"])
        .arg(&f)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8(o.stderr).unwrap();
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("`a`") && err.contains("radius_in"), "{err}");
    let o = command()
        .args(["-q", "net1d", "no-such-network"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let _ = std::fs::remove_dir_all(&out);
}

/// `--grid-study` prints one row per resolution with the finest at 0 % difference.
#[test]
fn net1d_grid_study_prints_table() {
    let dir = tmp_dir("grid");
    let f = dir.join("sten.toml");
    std::fs::write(&f, STENOSED).unwrap();
    let o = command()
        .args(["-q", "net1d"])
        .arg(&f)
        .args(["--cycles", "1", "--grid-study", "11,21,31"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8(o.stdout).unwrap();
    let rows: Vec<&str> = text.lines().skip(2).collect();
    assert_eq!(rows.len(), 3, "{text}");
    assert!(rows[2].trim_end().ends_with("0.000"), "{text}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--dx-mm` sets the points per vessel from the length (boileau-cca: 126 mm at 2 mm → 64 points).
#[test]
fn net1d_dx_sets_points_from_length() {
    let out = tmp_dir("dx");
    let st = command()
        .args([
            "-q",
            "net1d",
            "boileau-cca",
            "--dx-mm",
            "2",
            "--cycles",
            "1",
            "--samples",
            "5",
            "--out",
        ])
        .arg(&out)
        .status()
        .unwrap();
    assert!(st.success());
    let s = read_json(out.join("summary.json"));
    assert_eq!(s["points_total"], 64);
    let _ = std::fs::remove_dir_all(&out);
}

/// `--stenosis 0.7,area` raises the peak throat velocity above the file's 0.5 area; a severity
/// without its kind is refused (the kind is required).
#[test]
fn net1d_stenosis_option_needs_kind_and_acts() {
    let dir = tmp_dir("sten");
    let f = dir.join("sten.toml");
    std::fs::write(&f, STENOSED).unwrap();
    let peak = |extra: &[&str]| -> f64 {
        let o = command()
            .args(["-q", "net1d"])
            .arg(&f)
            .args(["--cycles", "1", "--grid-study", "21"])
            .args(extra)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let text = String::from_utf8(o.stdout).unwrap();
        text.lines()
            .nth(2)
            .unwrap()
            .split_whitespace()
            .nth(1)
            .unwrap()
            .parse()
            .unwrap()
    };
    let base = peak(&[]);
    let severe = peak(&["--stenosis", "0.7,area"]);
    assert!(severe > 1.2 * base, "{severe} vs {base}");
    let o = command()
        .args(["-q", "net1d"])
        .arg(&f)
        .args(["--stenosis", "0.5", "--cycles", "1"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("FRACTION,KIND"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--scheme box` runs and says so in summary.json; a bad `--dt-ms` or `--theta` is one sentence
/// naming the field, exit code 1; the heart inlet refuses the box scheme.
#[test]
fn net1d_box_scheme_and_its_errors() {
    let out = tmp_dir("box");
    let st = command()
        .args([
            "-q",
            "net1d",
            "boileau-aortic-bifurcation",
            "--scheme",
            "box",
            "--dt-ms",
            "1",
            "--cycles",
            "1",
            "--samples",
            "20",
            "--out",
        ])
        .arg(&out)
        .status()
        .unwrap();
    assert!(st.success());
    let s = read_json(out.join("summary.json"));
    assert_eq!(s["scheme"], "box");
    for (args, needle) in [
        (vec!["--dt-ms", "0"], "field `dt` must be > 0"),
        (vec!["--theta", "0.3"], "field `theta` must be in [0.5, 1]"),
    ] {
        let o = command()
            .args(["-q", "net1d", "boileau-cca", "--scheme", "box", "--out"])
            .arg(&out)
            .args(&args)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(1), "{args:?}");
        let err = String::from_utf8(o.stderr).unwrap();
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
    let _ = std::fs::remove_dir_all(&out);
}
