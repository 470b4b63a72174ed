//! `hemocosim run --inlet heart`: the coupled 1D network / 2D lesion run with the lumped heart
//! as the 1D network's inlet.

use crate::common::cosim::*;
use crate::common::{read_json, tmp_dir};
use hemocosim::cosim::drive::Driven;
use hemocosim::cosim::{run_in_process, InletKind, Net1dOptions, Scenario, Summary};
use hemocosim::heart::DEFAULT_PERIOD;
use hemocosim::msgs::RunId;
use std::time::Duration;

/// The cheap coupled scenario with the heart at the inlet: 10 ms windows and 2D steps (80 per
/// 0.8 s beat), one warm-up and one coupled beat.
fn heart_scenario() -> Scenario {
    let mut s = fast_scenario();
    s.coupling.window_s = 10e-3;
    s.lesion.dt_s = 10e-3;
    s.inlet.kind = InletKind::Heart;
    s.run.warmup_cycles = 3;
    s
}

/// A heart-driven coupled run (in process) reaches a normal resting adult at the aortic root,
/// in the documented ranges of `tests/heart/inlet.rs`
/// (`heart_driven_arterial61_is_physiological`): 100–140 / 60–90 mmHg (ESC/ESH 2018, widened
/// below to 100/60), stroke volume 50–100 mL and cardiac output 4–8 L/min (Guyton & Hall,
/// ch. 9 and 20); CO = SV × HR by definition (HR 75 /min from the heart's 0.8 s period); the
/// run is paced by the heart's period (80 windows of 10 ms in one beat); the mean aortic
/// pressure P_a lies between diastolic and systolic,
/// and the lesion still gives a pressure drop (FFR < 1). Measured: 127.8 / 80.1 mmHg, SV
/// 68.6 mL, CO 5.15 L/min (the uncoupled heart-driven arterial61 of `tests/heart/inlet.rs`, a
/// second model of the same heart and network without the 2D lesion: 126.5 / 78.6 mmHg,
/// 69.26 mL). Carreau–Yasuda blood (the scenario's default): this run is also the regression
/// test of the 2D solver at the near-zero late-diastolic LAD flow (~1e-9 m³/s) of the
/// heart-driven network, where the undamped Newton iteration cycles between two states and the
/// line-searched fallback of `LesionSolver::step` converges.
#[test]
fn heart_driven_coupled_run_is_physiological() {
    let s = heart_scenario();
    let dir = tmp_dir("heart-run");
    let id = RunId::new(&run_id("heart")).unwrap();
    let (sum, _) = run_in_process(&s, id, &Net1dOptions::new(&dir)).unwrap();
    eprintln!("{}", sum.table());
    assert_eq!(sum.inlet, "heart");
    assert_eq!(sum.windows, (DEFAULT_PERIOD / 10e-3).round() as u64);
    let sys = sum.aortic_systolic_mmhg.unwrap();
    let dia = sum.aortic_diastolic_mmhg.unwrap();
    let sv = sum.stroke_volume_ml.unwrap();
    let co = sum.cardiac_output_l_min.unwrap();
    assert!((100.0..140.0).contains(&sys), "{sum:?}");
    assert!((60.0..90.0).contains(&dia), "{sum:?}");
    assert!((50.0..100.0).contains(&sv), "{sum:?}");
    assert!((4.0..8.0).contains(&co), "{sum:?}");
    assert!((co - sv * 60.0 / DEFAULT_PERIOD / 1000.0).abs() < 1e-9);
    assert!(
        dia < sum.p_a_mean_mmhg && sum.p_a_mean_mmhg < sys,
        "{sum:?}"
    );
    assert!(sum.ffr < 1.0 && sum.ffr > 0.5, "{sum:?}");
    let json = read_json(dir.join("summary.json"));
    for key in [
        "aortic_systolic_mmhg",
        "aortic_diastolic_mmhg",
        "cardiac_output_l_min",
        "stroke_volume_ml",
    ] {
        assert!(json[key].is_f64(), "{key} in {json}");
    }
    let back = Summary::read(&dir.join("summary.json")).unwrap();
    assert_eq!(back.aortic_systolic_mmhg, Some(sys));

    // The heart-driven 1D side replays bit for bit from its own recording (the heart's state
    // is part of the recorded scenario and of the 1D side's checkpoint).
    let r = drive_from(
        &dir.join("run.mcap"),
        Driven::Net1d,
        dir.join("drive"),
        None,
    );
    assert!(r.complete, "{r:?}");
    assert_eq!(r.max_abs_diff, 0.0, "{r:?}");
    let again = Summary::read(&dir.join("drive/net1d_summary.json")).unwrap();
    assert_eq!(again.aortic_systolic_mmhg, Some(sys));
}

/// The command line: `hemocosim run --inlet heart --heart HEART.toml` with a scenario file
/// writes the heart's keys; the heart file's parameters are used (a 1.0 s period: 100
/// windows, CO = SV × 60 /min); `--heart` without the heart inlet and a bad heart
/// parameter are refused naming the option or field.
#[test]
fn cli_run_inlet_heart() {
    let mut s = heart_scenario();
    s.inlet.kind = InletKind::Network;
    s.transport.kind = hemocosim::cosim::TransportKind::InProcess;
    let dir = tmp_dir("heart-cli");
    let scenario = write_scenario(&dir, &s);
    let heart = dir.join("heart.toml");
    // The default heart at 60 /min (same activation times in seconds, a longer diastole).
    std::fs::write(&heart, "[heart]\nperiod = 1.0\n").unwrap();
    let out = dir.join("out");
    // `hemocosim run SCENARIO [extra] --heart HEART --out OUT`
    let run = |extra: &[&str], limit: u64| {
        let mut args = vec!["run", "--state", "rest", scenario.to_str().unwrap()];
        args.extend_from_slice(extra);
        args.extend([
            "--heart",
            heart.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        wait_with_timeout(spawn(&args), Duration::from_secs(limit))
    };
    let o = run(&["--inlet", "heart"], 600);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(stdout.contains("heart (aortic root)"), "{stdout}");
    let sum = Summary::read(&out.join("summary.json")).unwrap();
    assert_eq!(sum.windows, 100);
    let (sv, co) = (
        sum.stroke_volume_ml.unwrap(),
        sum.cardiac_output_l_min.unwrap(),
    );
    assert!((co - sv * 60.0 / 1000.0).abs() < 1e-9, "{sum:?}");

    let o = run(&[], 60);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--heart needs --inlet heart"));
    std::fs::write(&heart, "[heart]\nperiod = -1.0\n").unwrap();
    let o = run(&["--inlet", "heart"], 60);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        err.contains("heart.period") && err.contains("heart.toml"),
        "{err}"
    );
}

/// The scenario-file form: `[inlet] kind = "heart"` with `[inlet.heart]` and
/// `[inlet.coupling]` parses, round-trips through the TOML the participants receive, and a bad
/// heart parameter or an unknown inlet kind is refused naming it.
#[test]
fn scenario_inlet_heart_table() {
    let s = Scenario::parse(
        "[inlet]\nkind = \"heart\"\n[inlet.heart]\nperiod = 1.0\n[inlet.coupling]\nmax_iterations = 3\n",
    )
    .unwrap();
    s.validate().unwrap();
    assert_eq!(s.inlet.kind, InletKind::Heart);
    assert_eq!(s.inlet.heart.period, 1.0);
    assert_eq!(s.inlet.coupling.max_iterations, 3);
    assert_eq!(Scenario::parse(&s.to_toml()).unwrap(), s);
    let bad = Scenario::parse("[inlet]\nkind = \"heart\"\n[inlet.coupling]\nmax_iterations = 0\n")
        .unwrap()
        .validate()
        .unwrap_err()
        .to_string();
    assert!(bad.contains("inlet.coupling.max_iterations"), "{bad}");
    let e = Scenario::parse("[inlet]\nkind = \"lung\"\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("lung"), "{e}");
}
