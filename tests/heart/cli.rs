//! `hemocosim heart` run as a user runs it: outputs, the `--beats` override, and bad input.

use crate::common::{hemocosim, read_json, tmp_dir};

/// `hemocosim heart ARGS…`, run to its end.
fn heart(args: &[&str]) -> std::process::Output {
    hemocosim(["heart"].iter().chain(args))
}

/// Default run: `summary.json` has the keys with physiological values (see
/// `tests/heart/model.rs` for the ranges' sources) and `waveforms.csv` one beat of samples.
#[test]
fn default_run_writes_summary_and_waveforms() {
    let dir = tmp_dir("default");
    let out = heart(&["--out", dir.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let s = read_json(dir.join("summary.json"));
    let get = |k: &str| {
        s[k].as_f64()
            .unwrap_or_else(|| panic!("{k} missing in {s}"))
    };
    assert!((110.0..130.0).contains(&get("aortic_systolic_mmhg")));
    assert!((70.0..85.0).contains(&get("aortic_diastolic_mmhg")));
    assert!((4.0..8.0).contains(&get("cardiac_output_l_min")));
    assert!((60.0..100.0).contains(&get("stroke_volume_ml")));
    for k in [
        "lv_pressure_min_mmhg",
        "lv_pressure_max_mmhg",
        "lv_volume_min_ml",
        "lv_volume_max_ml",
        "periodicity_change",
    ] {
        get(k);
    }
    assert_eq!(s["converged"], serde_json::Value::Bool(true));
    let csv = std::fs::read_to_string(dir.join("waveforms.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "time_s,lv_pressure_pa,aortic_pressure_pa,lv_volume_m3,aortic_flow_m3_s,mitral_flow_m3_s,elastance_pa_m3"
    );
    assert_eq!(lines.count(), 1600);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `--beats 3` caps the run: not periodic yet, and the summary says so.
#[test]
fn beats_caps_the_run() {
    let dir = tmp_dir("beats");
    let out = heart(&["--beats", "3", "--out", dir.to_str().unwrap()]);
    assert!(out.status.success());
    let s = read_json(dir.join("summary.json"));
    assert_eq!(s["beats"], 3);
    assert_eq!(s["converged"], serde_json::Value::Bool(false));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Bad input: exit 1 with one sentence naming the field (invalid value, unknown key, bad type).
#[test]
fn bad_scenarios_fail_with_one_sentence_naming_the_field() {
    let dir = tmp_dir("bad");
    for (text, field) in [
        ("[heart.ventricle]\ne_min = -1.0\n", "heart.ventricle.e_min"),
        ("[windkessel]\ncompliance = 0.0\n", "windkessel.compliance"),
        ("[heart.aortic_valve]\nr_maxx = 1.0\n", "r_maxx"),
        ("[heart]\nperiod = \"fast\"\n", "period"),
        (
            "[heart.ventricle.activation]\ntype = \"square\"\n",
            "square",
        ),
    ] {
        let f = dir.join("s.toml");
        std::fs::write(&f, text).unwrap();
        let out = heart(&[
            f.to_str().unwrap(),
            "--out",
            dir.join("o").to_str().unwrap(),
        ]);
        assert_eq!(out.status.code(), Some(1), "{text}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        assert!(err.starts_with("error: "), "{err}");
        assert!(err.contains(field), "{text}: {err}");
    }
    let out = heart(&[dir.join("missing.toml").to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot read scenario"));
    std::fs::remove_dir_all(&dir).unwrap();
}
