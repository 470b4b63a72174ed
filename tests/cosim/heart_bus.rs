//! The lumped heart as a third participant on the bus (`[inlet] process = true`,
//! `hemocosim run --inlet heart --heart-process`): the 1D side exchanges a `HeartLoad` /
//! `HeartOutput` pair per heart trial step with it, and the run gives the numbers of the
//! in-process heart bit for bit.

use crate::common::cosim::*;
use crate::common::tmp_dir;
use hemocosim::cosim::drive::Driven;
use hemocosim::cosim::{run_in_process, InletKind, Net1dOptions, Scenario, SchemeName, Summary};
use hemocosim::msgs::{
    flags, HeartLoad, HeartOutput, InterfaceState, Participant, RunHeader, RunId,
};
use hemocosim::record::RecordedRun;
use std::path::Path;
use std::time::{Duration, Instant};

/// The arguments of `hemocosim run SCENARIO --inlet heart --heart-process --transport T
/// --run-id ID --out DIR`: the heart as a third process.
fn heart_process_run<'a>(
    scenario: &'a str,
    transport: &'a str,
    id: &'a str,
    out: &'a str,
) -> [&'a str; 13] {
    [
        "run",
        "--state",
        "rest",
        scenario,
        "--inlet",
        "heart",
        "--heart-process",
        "--transport",
        transport,
        "--run-id",
        id,
        "--out",
        out,
    ]
}

/// The cheap heart-driven coupled scenario: 10 ms windows and 2D steps (80 per 0.8 s beat), one
/// warm-up and one coupled beat.
fn heart_scenario() -> Scenario {
    let mut s = fast_scenario();
    s.coupling.window_s = 10e-3;
    s.lesion.dt_s = 10e-3;
    s.inlet.kind = InletKind::Heart;
    s
}

/// The summary's numbers that the heart and the lesion decide, as bits.
fn key_bits(s: &Summary) -> Vec<(&'static str, u64)> {
    let mut v = vec![
        ("ffr", s.ffr.to_bits()),
        ("dp_mean_pa", s.dp_mean_pa.to_bits()),
        ("dp_peak_pa", s.dp_peak_pa.to_bits()),
        ("p_a_mean_mmhg", s.p_a_mean_mmhg.to_bits()),
    ];
    for (k, x) in [
        ("aortic_systolic_mmhg", s.aortic_systolic_mmhg),
        ("aortic_diastolic_mmhg", s.aortic_diastolic_mmhg),
        ("stroke_volume_ml", s.stroke_volume_ml),
        ("cardiac_output_l_min", s.cardiac_output_l_min),
    ] {
        v.push((
            k,
            x.expect("a heart-driven summary has the heart's keys")
                .to_bits(),
        ));
    }
    v
}

/// The recorded 1D ↔ 2D exchanges must be the same message for message.
fn assert_same_exchanges(a: &Path, b: &Path) {
    let (sa, ra) = exchanges(a);
    let (sb, rb) = exchanges(b);
    assert!(!sa.is_empty());
    assert_eq!(sa, sb, "interface states differ");
    assert_eq!(ra, rb, "lesion responses differ");
}

/// The heart channels of a recording: every load answered by one output of the same step and
/// iteration, in order; steps consecutive from 0, iterations from 0 within a step (a
/// restored window repeats its steps); the last load FINAL. Returns the number of loads.
fn check_heart_channels(mcap: &Path) -> usize {
    let run = RecordedRun::open(mcap).unwrap();
    let loads: Vec<HeartLoad> = messages(&run);
    let outputs: Vec<HeartOutput> = messages(&run);
    assert!(loads.len() > 100, "{} loads", loads.len());
    assert_eq!(loads.len(), outputs.len(), "one output per load");
    for (l, o) in loads.iter().zip(&outputs) {
        assert_eq!((l.step, l.iteration), (o.step, o.iteration));
    }
    assert_eq!(
        (loads[0].step, loads[0].iteration, loads[0].flags),
        (0, 0, 0)
    );
    for w in loads.windows(2) {
        let (a, b) = (w[0], w[1]);
        if b.iteration > 0 {
            assert_eq!(
                (b.step, b.iteration),
                (a.step, a.iteration + 1),
                "{a:?} {b:?}"
            );
        } else if b.flags & flags::RESTORED != 0 {
            assert!(b.step <= a.step, "{a:?} {b:?}");
        } else {
            assert_eq!(b.step, a.step + 1, "{a:?} {b:?}");
            assert!(b.flags & flags::COMMIT != 0, "{a:?} {b:?}");
        }
    }
    let last = loads.last().unwrap();
    assert!(last.flags & flags::FINAL != 0);
    assert!(outputs.last().unwrap().flags & flags::FINAL != 0);
    loads.len()
}

/// In process, explicit and implicit coupling: the heart as a third thread on the in-process
/// bus gives the in-process heart's summary and every 1D ↔ 2D message bit for bit; implicit
/// coupling repeats windows, so the heart's checkpoint and restore are exercised (the
/// recording shows RESTORED loads); `replay --drive net1d` of the run is exact.

#[test]
fn heart_participant_in_process_is_bit_identical() {
    for scheme in [SchemeName::Explicit, SchemeName::Implicit] {
        let mut s = heart_scenario();
        s.coupling.scheme = scheme;
        s.transport.kind = hemocosim::cosim::TransportKind::InProcess;
        let tag = scheme.as_str();
        let dir_local = tmp_dir(&format!("bus-{tag}-local"));
        let (local, _) = run_in_process(
            &s,
            RunId::new(&run_id("hb")).unwrap(),
            &Net1dOptions::new(&dir_local),
        )
        .unwrap();
        s.inlet.process = true;
        let dir_bus = tmp_dir(&format!("bus-{tag}-bus"));
        let (bus, _) = run_in_process(
            &s,
            RunId::new(&run_id("hb")).unwrap(),
            &Net1dOptions::new(&dir_bus),
        )
        .unwrap();
        assert_eq!(key_bits(&local), key_bits(&bus), "{tag}");
        assert_same_exchanges(&dir_local.join("run.mcap"), &dir_bus.join("run.mcap"));
        let loads = check_heart_channels(&dir_bus.join("run.mcap"));
        assert_eq!(bus.mcap_counts["heart_load"], loads as u64);
        assert_eq!(bus.mcap_counts["heart_output"], loads as u64);
        assert_eq!(local.mcap_counts["heart_load"], 0);
        let restored = {
            let run = RecordedRun::open(dir_bus.join("run.mcap")).unwrap();
            messages::<HeartLoad>(&run)
                .iter()
                .filter(|l| l.flags & flags::RESTORED != 0)
                .count()
        };
        assert_eq!(
            restored > 0,
            scheme == SchemeName::Implicit,
            "{tag}: {restored}"
        );
        // `replay --drive net1d` of the heart-participant run runs the heart inside the driven
        // 1D side and meets every recorded state exactly.
        let r = drive_from(
            &dir_bus.join("run.mcap"),
            Driven::Net1d,
            dir_bus.join("drive"),
            None,
        );
        assert!(r.complete, "{r:?}");
        assert!(r.compared > 0);
        assert_eq!(r.max_abs_diff, 0.0, "{tag}: {r:?}");
        eprintln!(
            "{tag}: bit-identical, {loads} heart loads, {restored} restored, FFR {:.5}",
            bus.ffr
        );
    }
}

/// `hemocosim run S.toml --inlet heart --heart-process --transport T`: three processes (net1d,
/// local2d, heart). Returns the output folder and the summary.
fn three_processes(transport: &str, s: &Scenario) -> (std::path::PathBuf, Summary) {
    let dir = tmp_dir(&format!("bus-3p-{transport}"));
    let scenario = write_scenario(&dir, s);
    let out = dir.join("out");
    let id = run_id("h3");
    let o = run(
        &heart_process_run(
            scenario.to_str().unwrap(),
            transport,
            &id,
            out.to_str().unwrap(),
        ),
        Duration::from_secs(600),
    );
    assert!(o.status.success(), "{}", text(&o));
    let sum = Summary::read(&out.join("summary.json")).unwrap();
    (out, sum)
}

/// The in-process heart's reference run of `s` (1D heart inside the 1D side).
fn in_process_reference(s: &Scenario, tag: &str) -> (std::path::PathBuf, Summary) {
    let dir = tmp_dir(&format!("bus-ref-{tag}"));
    let mut s = s.clone();
    s.inlet.process = false;
    let (sum, _) = run_in_process(
        &s,
        RunId::new(&run_id("hr")).unwrap(),
        &Net1dOptions::new(&dir),
    )
    .unwrap();
    (dir, sum)
}

fn three_processes_match_in_process(transport: &str) {
    let s = heart_scenario();
    let (ref_dir, reference) = in_process_reference(&s, transport);
    let (out, sum) = three_processes(transport, &s);
    assert_eq!(key_bits(&reference), key_bits(&sum), "{transport}");
    assert_eq!(sum.transport, transport);
    assert_eq!(sum.inlet, "heart");
    assert_same_exchanges(&ref_dir.join("run.mcap"), &out.join("run.mcap"));
    let loads = check_heart_channels(&out.join("run.mcap"));
    assert_eq!(sum.mcap_counts["heart_load"], loads as u64);
    assert_eq!(sum.mcap_counts["heart_output"], loads as u64);
    // The heart ran as a process of its own: its run header is in the recording, with a pid
    // that is neither the 1D nor the 2D side's.
    let run = RecordedRun::open(out.join("run.mcap")).unwrap();
    let headers: Vec<RunHeader> = messages(&run);
    let pid_of = |p: Participant| {
        headers
            .iter()
            .find(|h| h.participant == p)
            .unwrap_or_else(|| panic!("no header of {p}"))
            .pid
    };
    let (h, n) = (pid_of(Participant::Heart), pid_of(Participant::Net1d));
    assert_ne!(h, n);
    assert_ne!(h, std::process::id());
    // `replay --info` lists the heart channels with their counts.
    let o = run_cmd_info(&out.join("run.mcap"));
    for name in ["heart_load", "heart_output", "hemocosim::HeartLoad"] {
        assert!(o.contains(name), "{name} not in:\n{o}");
    }
    assert!(o.contains(&format!("{loads}")), "{o}");
    eprintln!(
        "{transport}: three processes = in process bit for bit ({loads} heart loads; {:.3}/{:.3} \
         mmHg, SV {:.3} mL, CO {:.4} L/min, FFR {:.5})",
        sum.aortic_systolic_mmhg.unwrap(),
        sum.aortic_diastolic_mmhg.unwrap(),
        sum.stroke_volume_ml.unwrap(),
        sum.cardiac_output_l_min.unwrap(),
        sum.ffr
    );
}

fn run_cmd_info(mcap: &Path) -> String {
    let o = run(
        &["replay", mcap.to_str().unwrap(), "--info"],
        Duration::from_secs(60),
    );
    assert!(o.status.success(), "{}", text(&o));
    String::from_utf8_lossy(&o.stdout).to_string()
}

/// Three processes over iceoryx2 give the in-process heart's numbers and messages bit for bit;
/// the recording has the heart channels, one output per load.
#[cfg(feature = "iceoryx2")]
#[test]
fn three_processes_over_iceoryx2_match_in_process() {
    three_processes_match_in_process("iceoryx2");
}

/// The same over zenoh (loopback; the heart link has its own port, from `<run id>-heart`).
#[cfg(feature = "zenoh")]
#[test]
fn three_processes_over_zenoh_match_in_process() {
    three_processes_match_in_process("zenoh");
}

/// kill -9 of the heart process over iceoryx2: the supervisor names it, the 1D process reports
/// the lost partner heart, the run fails, and the recording is readable up to the loss
/// (finalised). The time from the kill to the end of the run is printed.
#[cfg(feature = "iceoryx2")]
#[test]
fn killing_the_heart_is_reported() {
    kill_the_heart("iceoryx2");
}

/// The same over zenoh (liveliness token and beacon of the heart link).
#[cfg(feature = "zenoh")]
#[test]
fn killing_the_heart_is_reported_over_zenoh() {
    kill_the_heart("zenoh");
}

fn kill_the_heart(transport: &str) {
    let mut s = heart_scenario();
    s.run.cycles = 30;
    s.run.periodic_tol_mmhg = 0.0;
    let dir = tmp_dir(&format!("bus-kill-{transport}"));
    let scenario = write_scenario(&dir, &s);
    let id = run_id("hk");
    let mut sup = spawn(&heart_process_run(
        scenario.to_str().unwrap(),
        transport,
        &id,
        dir.to_str().unwrap(),
    ));
    let mcap = dir.join("run.mcap");
    let start = Instant::now();
    let heart = loop {
        if start.elapsed() > Duration::from_secs(120) || sup.try_wait().unwrap().is_some() {
            let _ = sup.kill();
            let out = sup.wait_with_output().unwrap();
            panic!("the run did not get going:\n{}", text(&out));
        }
        std::thread::sleep(Duration::from_millis(250));
        let kids = children(sup.id());
        let Some(h) = kids
            .iter()
            .copied()
            .find(|p| cmdline(*p).split(' ').any(|a| a == "heart"))
        else {
            continue;
        };
        // Coupling under way: the recording (flushed every second) holds coupled windows.
        if RecordedRun::open(&mcap).is_ok_and(|r| messages::<InterfaceState>(&r).len() >= 30) {
            break h;
        }
    };
    let st = std::process::Command::new("kill")
        .args(["-9", &heart.to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    let killed = Instant::now();
    let out = wait_with_timeout(sup, Duration::from_secs(60));
    let took = killed.elapsed();
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(!out.status.success(), "{}", text(&out));
    assert!(
        err.contains(&format!("the participant heart (pid {heart}) was killed")),
        "{}",
        text(&out)
    );
    assert!(err.contains("the partner heart was lost"), "{}", text(&out));
    let run = RecordedRun::open(&mcap).expect("the recording stays readable");
    assert!(run.damage().is_none(), "finalised: {:?}", run.damage());
    let loads: Vec<HeartLoad> = messages(&run);
    let outputs: Vec<HeartOutput> = messages(&run);
    assert!(loads.len() >= outputs.len() && outputs.len() + 1 >= loads.len());
    eprintln!(
        "{transport}: heart killed; run ended {took:?} later, {} heart loads recorded",
        loads.len()
    );
}

/// The heart participant refuses a 1D side of another wire schema version (exit 1, both
/// versions named), and a heart whose 1D side never appears times out naming it.
#[cfg(feature = "iceoryx2")]
#[test]
fn heart_participant_refuses_another_schema_and_times_out() {
    use hemocosim::cosim::heart_link_options;
    use hemocosim::transport::iceoryx2::Iceoryx2Link;
    let dir = tmp_dir("bus-schema");
    let mut s = heart_scenario();
    s.inlet.process = true;
    s.transport.handshake_timeout_s = 1.0;
    let scenario = write_scenario(&dir, &s);
    let id = run_id("hs");
    let run = RunId::new(&id).unwrap();
    let mut link =
        Iceoryx2Link::open(heart_link_options(&run, Participant::Net1d).unwrap()).unwrap();
    let child = spawn(&[
        "heart",
        "--couple",
        &id,
        "--scenario",
        scenario.to_str().unwrap(),
    ]);
    let header = RunHeader::now(run.heart_link().unwrap(), Participant::Net1d, 0);
    assert_refuses_schema(&mut link, header, child);
    drop(link);

    let o = run_cmd(&[
        "heart",
        "--couple",
        &run_id("ht"),
        "--scenario",
        scenario.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("timed out") && err.contains("run header of net1d"),
        "{err}"
    );
}

fn run_cmd(args: &[&str]) -> std::process::Output {
    run(args, Duration::from_secs(60))
}

/// Bad input, one sentence naming the option or field, exit 1: `--heart-process` without the
/// heart inlet, `[inlet] process` without `kind = "heart"`, a run id too long for the heart
/// link, `hemocosim heart --couple` on a scenario whose heart is not a participant.
#[test]
fn heart_process_bad_input_is_refused() {
    let dir = tmp_dir("bus-bad");
    let mut s = heart_scenario();
    s.inlet.kind = InletKind::Network;
    let scenario = write_scenario(&dir, &s);
    let sc = scenario.to_str().unwrap();
    let o = run_cmd(&[
        "run",
        "--state",
        "rest",
        sc,
        "--heart-process",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("--heart-process needs --inlet heart"),
        "{}",
        text(&o)
    );
    let long = "x".repeat(27);
    let o = run_cmd(&[
        "run",
        "--state",
        "rest",
        sc,
        "--inlet",
        "heart",
        "--heart-process",
        "--run-id",
        &long,
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("--run-id") && err.contains("at most 26"),
        "{err}"
    );
    let o = run_cmd(&["heart", "--couple", "h1", "--scenario", sc]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("process = true"),
        "{}",
        text(&o)
    );
    let e = Scenario::parse("[inlet]\nprocess = true\n")
        .unwrap()
        .validate()
        .unwrap_err()
        .to_string();
    assert!(e.contains("inlet.process"), "{e}");
}

/// A heart model of one's own in place of the built-in one, written against the documented
/// protocol only (docs/heart-protocol.md; `msgs` and a `transport::Link`, no `cosim` code): a
/// flow-source "heart" that ejects Q(t) = Q_max·sin(πt'/T_s) for the first T_s of every beat
/// (t' the time since the beat's start) and nothing after, whatever the load, and answers
/// P_ao = p0 + z·Q. The coupled run (in process) completes, the 1D side's stroke volume is
/// the waveform's 2·Q_max·T_s/π = 76.39 mL within 0.1 % (measured 76.396 mL), the aortic
/// pressure is physiological, and every load got its answer.
#[test]
fn a_users_own_heart_takes_the_place_of_the_built_in_one() {
    use hemocosim::cosim::run_net1d_with_heart;
    use hemocosim::transport::Link;
    use std::f64::consts::PI;
    const Q_MAX: f64 = 400e-6; // m³/s
    const T_S: f64 = 0.3; // s
    let mut s = heart_scenario();
    s.inlet.process = true;
    s.transport.kind = hemocosim::cosim::TransportKind::InProcess;
    let period = s.inlet.heart.period;
    let (heart_link, net_heart, link1d, lesion) = with_own_heart(&s, "hu");
    // The user's heart: handshake, then answer every load until FINAL.
    let heart = std::thread::spawn(move || -> u64 {
        let mut link = heart_link;
        link.handshake(Duration::from_secs(30)).unwrap();
        let mut answered = 0;
        loop {
            let load: HeartLoad = link.recv(Duration::from_secs(60)).unwrap();
            let t = load.time_s % period;
            let q = if load.flags & flags::FINAL != 0 || t >= T_S {
                0.0
            } else {
                Q_MAX * (PI * t / T_S).sin()
            };
            let out = HeartOutput {
                step: load.step,
                time_s: load.time_s,
                q_av_m3_s: q,
                p_ao_pa: load.p0_pa + load.z_pa_s_m3 * q,
                p_lv_pa: load.p0_pa + load.z_pa_s_m3 * q,
                iteration: load.iteration,
                flags: load.flags & flags::FINAL,
                ..Default::default()
            };
            link.send(&out).unwrap();
            answered += 1;
            if load.flags & flags::FINAL != 0 {
                link.close().unwrap();
                return answered;
            }
        }
    });
    let dir = tmp_dir("bus-user-heart");
    let sum = run_net1d_with_heart(link1d, Some(net_heart), &s, &Net1dOptions::new(&dir)).unwrap();
    lesion.join().unwrap().unwrap();
    let answered = heart.join().unwrap();
    let sv = sum.stroke_volume_ml.unwrap();
    let expect = 2.0 * Q_MAX * T_S / PI * 1e6;
    assert!(
        (sv / expect - 1.0).abs() < 1e-3,
        "SV {sv} mL vs {expect} mL"
    );
    let (sys, dia) = (
        sum.aortic_systolic_mmhg.unwrap(),
        sum.aortic_diastolic_mmhg.unwrap(),
    );
    assert!(
        (80.0..200.0).contains(&sys) && (20.0..sys).contains(&dia),
        "{sys}/{dia}"
    );
    assert_eq!(sum.mcap_counts["heart_load"], answered);
    assert_eq!(sum.mcap_counts["heart_output"], answered);
    eprintln!("user heart: SV {sv:.3} mL (waveform {expect:.3}), {sys:.1}/{dia:.1} mmHg, {answered} loads");
}

/// A heart that meets the 1D side and then never answers: the 1D side's run fails after
/// `[transport] exchange_timeout_s` with a time-out naming the awaited HeartOutput, the heart
/// and the step; the recording is finalised.
#[test]
fn a_silent_heart_is_a_time_out_naming_it() {
    use hemocosim::cosim::run_net1d_with_heart;
    use hemocosim::transport::Link;
    let mut s = heart_scenario();
    s.inlet.process = true;
    s.transport.kind = hemocosim::cosim::TransportKind::InProcess;
    s.transport.exchange_timeout_s = 1.0;
    let (mut silent, net_heart, link1d, lesion) = with_own_heart(&s, "hq");
    let heart = std::thread::spawn(move || {
        silent.handshake(Duration::from_secs(30)).unwrap();
        // Hold the link open (alive, silent) until the 1D side has given up.
        let start = Instant::now();
        while silent.check_partner().is_ok() && start.elapsed() < Duration::from_secs(60) {
            std::thread::sleep(Duration::from_millis(20));
        }
    });
    let dir = tmp_dir("bus-silent");
    let err = run_net1d_with_heart(link1d, Some(net_heart), &s, &Net1dOptions::new(&dir))
        .unwrap_err()
        .to_string();
    heart.join().unwrap();
    assert!(
        lesion.join().unwrap().is_err(),
        "the 2D side sees the 1D side leave"
    );
    assert!(
        err.contains("timed out") && err.contains("the HeartOutput of heart to step 0 iteration 0"),
        "{err}"
    );
    let rec = RecordedRun::open(dir.join("run.mcap")).unwrap();
    assert!(rec.damage().is_none(), "{:?}", rec.damage());
    assert_eq!(messages::<HeartLoad>(&rec).len(), 1);
}

/// The links of an in-process run whose heart is the test's own: (heart's link, the 1D side's
/// heart link, the 1D side's 2D link), with the 2D side already running on a thread.
type OwnHeartRun = (
    hemocosim::transport::inproc::InProcLink,
    hemocosim::transport::inproc::InProcLink,
    hemocosim::transport::inproc::InProcLink,
    std::thread::JoinHandle<Result<hemocosim::cosim::Local2dReport, hemocosim::cosim::CosimError>>,
);

fn with_own_heart(s: &Scenario, tag: &str) -> OwnHeartRun {
    use hemocosim::cosim::{link_options, run_local2d};
    use hemocosim::transport::LinkOptions;
    let run = RunId::new(&run_id(tag)).unwrap();
    let bus = hemocosim::transport::inproc::Bus::new();
    let heart_options =
        |local, partner| LinkOptions::new(run.heart_link().unwrap(), local, partner);
    let heart = bus
        .open(heart_options(Participant::Heart, Participant::Net1d))
        .unwrap();
    let net_heart = bus
        .open(heart_options(Participant::Net1d, Participant::Heart))
        .unwrap();
    let link2d = bus.open(link_options(run, Participant::Local2d)).unwrap();
    let link1d = bus.open(link_options(run, Participant::Net1d)).unwrap();
    let s2 = s.clone();
    let stop = std::sync::atomic::AtomicBool::new(false);
    let lesion = std::thread::spawn(move || run_local2d(link2d, &s2, &stop));
    (heart, net_heart, link1d, lesion)
}
