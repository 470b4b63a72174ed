//! `hemocosim replay RUN.mcap --drive local2d|net1d`: one participant runs live against the
//! other's recorded messages and its outputs are compared with the recorded ones.
//!
//! The reference of every comparison is the recording itself: a drive of the unchanged solver
//! must reproduce the recorded messages bit for bit (the co-simulation's determinism, which
//! `tests/cosim/transports.rs` checks across transports), and a changed model must not.

use crate::common::cosim::*;
use crate::common::{read_json, tmp_dir};
use crate::write_foreign_schema_mcap;
use hemocosim::cosim::drive::{drive, DriveError, DriveOptions, DriveReport, Driven};
use hemocosim::cosim::{run_in_process, Net1dOptions, Scenario};
use hemocosim::msgs::{flags, InterfaceState, RunId, SCHEMA_VERSION};
use hemocosim::record::{ReadError, RecordedRun, RecorderOptions};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::Duration;

/// The recording every test drives from, made once per test process (small chunks, so that a
/// truncated copy keeps most of it).
fn recording() -> &'static PathBuf {
    static REC: OnceLock<PathBuf> = OnceLock::new();
    REC.get_or_init(|| {
        let dir = tmp_dir("drive-recorded");
        let mut opts = Net1dOptions::new(&dir);
        opts.recorder = RecorderOptions {
            chunk_size: 4096,
            ..Default::default()
        };
        let id = RunId::new(&run_id("drive")).unwrap();
        run_in_process(&implicit_scenario(), id, &opts).unwrap();
        dir.join("run.mcap")
    })
}

/// Drives `driven` from `path` (with the recorded scenario, or `scenario`) into a fresh folder.
fn drive_to(path: &Path, driven: Driven, name: &str, scenario: Option<Scenario>) -> DriveReport {
    drive_from(path, driven, tmp_dir(name), scenario)
}

fn read_summary(r: &DriveReport) -> serde_json::Value {
    let dir = r.new_recording.parent().unwrap();
    read_json(dir.join("summary.json"))
}

/// Driving the 2D side from the recorded interface states (implicit iterations with
/// `RESTORED` included) reproduces every recorded lesion response bit for bit:
/// `max_abs_diff` is exactly 0 in every field, in `summary.json` too, and the new recording
/// holds the same interface states.
#[test]
fn drive_local2d_is_bit_exact() {
    let rec = RecordedRun::open(recording()).unwrap();
    let states: Vec<InterfaceState> = messages(&rec);
    assert!(
        states.iter().any(|s| s.flags & flags::RESTORED != 0),
        "the recording has restored iterations"
    );
    let r = drive_to(recording(), Driven::Local2d, "drive-2d", None);
    eprintln!("{r:#?}");
    assert!(r.complete, "{:?}", r.stopped);
    assert_eq!(r.compared, states.len() as u64, "one response per state");
    assert_eq!(r.max_abs_diff, 0.0);
    assert_eq!(r.sequence_mismatches, 0);
    assert_eq!(r.unmatched, 0);
    assert!(r.max_abs_diff_by_field.contains_key("LesionResponse.dp_pa"));
    assert!(r
        .max_abs_diff_by_field
        .values()
        .all(|f| f.max_abs_diff == 0.0));
    let json = read_summary(&r);
    assert_eq!(json["max_abs_diff"].as_f64(), Some(0.0));
    assert_eq!(json["driven"], "local2d");
    let new = RecordedRun::open(&r.new_recording).unwrap();
    let new_states: Vec<InterfaceState> = messages(&new);
    assert_eq!(new_states, states);
}

/// Driving the 1D side with the recorded lesion responses as the 2D answers reproduces every
/// recorded interface state and coupling-iteration residual bit for bit.
#[test]
fn drive_net1d_is_bit_exact() {
    let rec = RecordedRun::open(recording()).unwrap();
    let states: Vec<InterfaceState> = messages(&rec);
    let r = drive_to(recording(), Driven::Net1d, "drive-1d", None);
    eprintln!("{r:#?}");
    assert!(r.complete, "{:?}", r.stopped);
    assert_eq!(r.max_abs_diff, 0.0);
    assert_eq!(r.sequence_mismatches, 0);
    assert_eq!(r.unmatched, 0);
    assert!(r.compared > states.len() as u64, "states and iterations");
    for f in ["InterfaceState.p_distal_pa", "CouplingIteration.residual_p"] {
        assert_eq!(r.max_abs_diff_by_field[f].max_abs_diff, 0.0, "{f}");
    }
    let dir = r.new_recording.parent().unwrap();
    assert!(dir.join("net1d_summary.json").exists());
    assert_eq!(read_summary(&r)["max_abs_diff"].as_f64(), Some(0.0));
}

/// A changed 2D model (Newtonian blood instead of Carreau–Yasuda) driven by the same states
/// answers differently, and the report says by how much: the pressure drop differs (the
/// shear-thinning viscosity is lower than the Newtonian 3.5 mPa·s at the lesion's shear
/// rates, so the drops cannot agree).
#[test]
fn changed_2d_model_is_reported() {
    let mut s = implicit_scenario();
    s.lesion.rheology = "newtonian".into();
    let r = drive_to(recording(), Driven::Local2d, "drive-2d-newtonian", Some(s));
    eprintln!("{r:#?}");
    assert!(!r.recorded_scenario);
    assert!(r.complete);
    assert!(r.max_abs_diff > 0.0);
    assert!(r.max_abs_diff_by_field["LesionResponse.dp_pa"].max_abs_diff > 1e-3);
    assert!(read_summary(&r)["max_abs_diff"].as_f64().unwrap() > 0.0);
}

/// A changed 1D model (a 1 mm grid instead of 2 mm) gives other interface states; where its
/// implicit iterations part from the recorded ones the drive stops and says so.
#[test]
fn changed_1d_model_is_reported() {
    let mut s = implicit_scenario();
    s.network.dx_mm = 1.0;
    let r = drive_to(recording(), Driven::Net1d, "drive-1d-cfl", Some(s));
    eprintln!("{r:#?}");
    assert!(r.compared > 0);
    assert!(r.max_abs_diff_by_field["InterfaceState.p_proximal_pa"].max_abs_diff > 0.0);
    if let Some(why) = &r.stopped {
        assert!(why.contains("left the recorded exchanges"), "{why}");
    }
}

/// A truncated recording drives either side up to the damage: every output before it is
/// still bit-exact, the report and the command say where it stopped, and the command exits
/// non-zero.
#[test]
fn damaged_recording_drives_up_to_the_damage() {
    let bytes = std::fs::read(recording()).unwrap();
    let dir = tmp_dir("drive-damaged");
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let whole: Vec<InterfaceState> = messages(&RecordedRun::open(recording()).unwrap());
    let r = drive_to(&cut, Driven::Local2d, "drive-damaged-out", None);
    eprintln!("{r:#?}");
    assert!(!r.complete);
    let why = r.stopped.as_deref().unwrap();
    assert!(why.contains("damaged"), "{why}");
    assert!(r.damage.is_some());
    assert!(r.compared > 0 && r.compared < whole.len() as u64);
    assert_eq!(r.max_abs_diff, 0.0);

    // The 1D side, from the same cut file: bit-exact until the answers run out.
    let r1 = drive_to(&cut, Driven::Net1d, "drive-damaged-1d", None);
    eprintln!("{r1:#?}");
    assert!(!r1.complete);
    let why = r1.stopped.as_deref().unwrap();
    assert!(
        why.contains("no recorded LesionResponse") && why.contains("damaged"),
        "{why}"
    );
    assert!(r1.compared > 0);
    assert_eq!(r1.max_abs_diff, 0.0);

    let out = dir.join("cli");
    let child = spawn(&[
        "replay",
        cut.to_str().unwrap(),
        "--drive",
        "local2d",
        "--out",
        out.to_str().unwrap(),
    ]);
    let o = wait_with_timeout(child, Duration::from_secs(120));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("stopped early") && err.contains("damaged"),
        "{err}"
    );
    let json = read_json(out.join("summary.json"));
    assert_eq!(json["complete"], false);
    assert_eq!(json["max_abs_diff"].as_f64(), Some(0.0));
}

/// A file of another wire schema version is refused, naming both versions.
#[test]
fn other_schema_version_is_refused() {
    let dir = tmp_dir("drive-foreign");
    let path = dir.join("foreign.mcap");
    write_foreign_schema_mcap(&path, Some("foreign"));
    let e = drive(
        &path,
        &DriveOptions {
            driven: Driven::Local2d,
            out_dir: dir.join("out"),
            scenario: None,
        },
    )
    .unwrap_err();
    assert!(
        matches!(e, DriveError::Read(ReadError::SchemaVersion { .. })),
        "{e}"
    );
    let out = dir.join("cli");
    let child = spawn(&[
        "replay",
        path.to_str().unwrap(),
        "--drive",
        "net1d",
        "--out",
        out.to_str().unwrap(),
    ]);
    let o = wait_with_timeout(child, Duration::from_secs(60));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains(&format!("wire schema version {}", SCHEMA_VERSION + 1)),
        "{err}"
    );
}
