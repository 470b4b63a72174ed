//! Faults of a coupled run with real processes: a participant killed with SIGKILL, a restart
//! after the crash, two runs at once, a partner that never appears, a partner of another
//! wire-schema version. Every wait has a time-out; loss-detection times are measured and
//! printed, not asserted (benchmarks measure speed).

use crate::common::cosim::*;
use crate::common::tmp_dir;
use hemocosim::cosim::Summary;
use hemocosim::msgs::{InterfaceState, LesionResponse, Participant, RunHeader, RunId};
use hemocosim::record::RecordedRun;
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

const LIMIT: Duration = Duration::from_secs(240);

/// Starts `hemocosim run` of a long fast scenario (20 coupled cycles) and waits until both
/// participants run and the recording holds 300 coupled windows. Returns the supervisor.
fn start_long_run(transport: &str, id: &str, dir: &Path) -> std::process::Child {
    let mut s = fast_scenario();
    s.run.cycles = 20;
    s.run.periodic_tol_mmhg = 0.0;
    let scenario = write_scenario(dir, &s);
    let sup = spawn(&[
        "run",
        "--state",
        "rest",
        scenario.to_str().unwrap(),
        "--transport",
        transport,
        "--run-id",
        id,
        "--out",
        dir.to_str().unwrap(),
    ]);
    let mut sup = sup;
    let start = Instant::now();
    let mcap = dir.join("run.mcap");
    // Until both participants run and the recording (flushed every second) holds a few
    // hundred coupled windows.
    loop {
        if start.elapsed() > Duration::from_secs(120) || sup.try_wait().unwrap().is_some() {
            let _ = sup.kill();
            let out = sup.wait_with_output().unwrap();
            panic!("coupling did not get going:\n{}", text(&out));
        }
        std::thread::sleep(Duration::from_millis(250));
        if children(sup.id()).len() < 2 {
            continue;
        }
        if RecordedRun::open(&mcap).is_ok_and(|r| messages::<InterfaceState>(&r).len() >= 300) {
            return sup;
        }
    }
}

fn child_named(sup: u32, word: &str) -> u32 {
    children(sup)
        .into_iter()
        .find(|p| cmdline(*p).split(' ').any(|a| a == word))
        .unwrap_or_else(|| panic!("no child {word} of {sup}"))
}

fn kill9(pid: u32) {
    let st = Command::new("kill").args(["-9", &pid.to_string()]).status();
    assert!(st.unwrap().success());
}

/// The steps in a recording are contiguous from 0 and every state but possibly the last one
/// has its answer: the recording holds every step up to the loss.
fn check_recording_up_to_the_loss(path: &Path) -> usize {
    let run = RecordedRun::open(path).expect("the recording stays readable");
    let states: Vec<InterfaceState> = messages(&run);
    let responses: Vec<LesionResponse> = messages(&run);
    assert!(states.len() >= 300, "{} states recorded", states.len());
    for (k, s) in states.iter().enumerate() {
        assert_eq!(s.step, k as u64, "explicit steps are contiguous");
    }
    assert!(responses.len() + 1 >= states.len() && responses.len() <= states.len());
    states.len()
}

fn kill_and_report(transport: &str, victim: Participant) {
    let dir = tmp_dir(&format!("kill-{transport}-{victim}"));
    let id = run_id(&format!("k{}", &victim.name()[..2]));
    let sup = start_long_run(transport, &id, &dir);
    let pid = child_named(sup.id(), victim.name());
    kill9(pid);
    let killed = Instant::now();
    let out = wait_with_timeout(sup, Duration::from_secs(60));
    let took = killed.elapsed();
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(!out.status.success(), "{}", text(&out));
    let survivor = if victim == Participant::Net1d {
        Participant::Local2d
    } else {
        Participant::Net1d
    };
    // The supervisor names the dead participant ...
    let sentence = format!("the participant {victim} (pid {pid}) was killed");
    assert!(err.contains(&sentence), "{}", text(&out));
    // ... and the survivor reports the lost partner by name.
    let lost = format!("the partner {victim} was lost");
    assert!(
        err.contains(&lost),
        "{survivor} did not report the loss:\n{}",
        text(&out)
    );
    eprintln!("{transport}: {victim} killed; run ended {took:?} later");
    let n = check_recording_up_to_the_loss(&dir.join("run.mcap"));
    eprintln!("{transport}: {n} states recorded up to the loss");
}

/// kill -9 of the 2D process over iceoryx2: the supervisor names it, the 1D process reports
/// the lost partner and finalises the recording, which holds every step up to the loss.
#[cfg(feature = "iceoryx2")]
#[test]
fn killing_local2d_is_reported_over_iceoryx2() {
    kill_and_report("iceoryx2", Participant::Local2d);
}

/// The same over zenoh (liveliness tokens).
#[cfg(feature = "zenoh")]
#[test]
fn killing_local2d_is_reported_over_zenoh() {
    kill_and_report("zenoh", Participant::Local2d);
}

/// kill -9 of the 1D process (the recorder) over iceoryx2: the supervisor names it, the 2D
/// process reports the lost partner; the unfinished recording reads up to the last flushed
/// chunk (at most about a second is lost). A new run with the same run id then works: the
/// killed node's stale iceoryx2 resources are cleaned at start-up.
#[cfg(feature = "iceoryx2")]
#[test]
fn killing_net1d_is_reported_and_a_restart_works() {
    let dir = tmp_dir("kill-net1d");
    let id = run_id("kne");
    let sup = start_long_run("iceoryx2", &id, &dir);
    let pid = child_named(sup.id(), "net1d");
    kill9(pid);
    let killed = Instant::now();
    let out = wait_with_timeout(sup, Duration::from_secs(60));
    eprintln!("net1d killed; run ended {:?} later", killed.elapsed());
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(&format!("the participant net1d (pid {pid}) was killed")),
        "{}",
        text(&out)
    );
    assert!(err.contains("the partner net1d was lost"), "{}", text(&out));
    let rec = RecordedRun::open(dir.join("run.mcap")).expect("readable up to the damage");
    let states: Vec<InterfaceState> = messages(&rec);
    eprintln!(
        "unfinished recording: {} states, damage: {:?}",
        states.len(),
        rec.damage()
    );
    assert!(states.len() >= 300, "{} states", states.len());
    assert!(states.iter().enumerate().all(|(k, s)| s.step == k as u64));

    // Restart with the same run id.
    let dir2 = tmp_dir("restart");
    let scenario = write_scenario(&dir2, &fast_scenario());
    let out = run(
        &[
            "run",
            "--state",
            "rest",
            scenario.to_str().unwrap(),
            "--run-id",
            &id,
            "--out",
            dir2.to_str().unwrap(),
        ],
        LIMIT,
    );
    assert!(out.status.success(), "restart failed:\n{}", text(&out));
    assert_eq!(
        Summary::read(&dir2.join("summary.json")).unwrap().exchanges,
        1001
    );
}

/// Two runs at once on one host (iceoryx2, different run ids) never cross-talk: both finish
/// with 1001 exchanges each and the same numbers bit for bit (the same inputs).
#[cfg(feature = "iceoryx2")]
#[test]
fn two_runs_at_once_do_not_cross_talk() {
    let dirs = [tmp_dir("twin-a"), tmp_dir("twin-b")];
    let kids: Vec<_> = dirs
        .iter()
        .map(|d| {
            let scenario = write_scenario(d, &fast_scenario());
            spawn(&[
                "run",
                "--state",
                "rest",
                scenario.to_str().unwrap(),
                "--run-id",
                &run_id("twin"),
                "--out",
                d.to_str().unwrap(),
            ])
        })
        .collect();
    let outs: Vec<_> = kids
        .into_iter()
        .map(|k| wait_with_timeout(k, LIMIT))
        .collect();
    for o in &outs {
        assert!(o.status.success(), "{}", text(o));
    }
    let a = Summary::read(&dirs[0].join("summary.json")).unwrap();
    let b = Summary::read(&dirs[1].join("summary.json")).unwrap();
    assert_eq!((a.exchanges, b.exchanges), (1001, 1001));
    assert_eq!(a.ffr.to_bits(), b.ffr.to_bits());
    let (sa, ra) = exchanges(&dirs[0].join("run.mcap"));
    let (sb, rb) = exchanges(&dirs[1].join("run.mcap"));
    assert!(sa == sb && ra == rb);
}

/// A partner that never appears: the 1D process alone fails after its handshake time-out with
/// a sentence naming the awaited partner.
#[cfg(feature = "iceoryx2")]
#[test]
fn partner_that_never_appears_times_out() {
    let dir = tmp_dir("alone");
    let mut s = fast_scenario();
    s.transport.handshake_timeout_s = 1.0;
    let scenario = write_scenario(&dir, &s);
    let out = run(
        &[
            "net1d",
            "--couple",
            &run_id("alone"),
            "--scenario",
            scenario.to_str().unwrap(),
            "--out",
            dir.to_str().unwrap(),
        ],
        Duration::from_secs(60),
    );
    assert_eq!(out.status.code(), Some(1), "{}", text(&out));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("timed out") && err.contains("run header of local2d"),
        "{}",
        text(&out)
    );
}

/// A partner with another wire-schema version is refused: the test plays the 1D side through
/// the library and announces version 99; the 2D process exits non-zero naming both versions.
#[cfg(feature = "iceoryx2")]
#[test]
fn partner_with_another_schema_version_is_refused() {
    use hemocosim::transport::iceoryx2::Iceoryx2Link;
    let dir = tmp_dir("schema");
    let scenario = write_scenario(&dir, &fast_scenario());
    let id = run_id("schema");
    let mut link = Iceoryx2Link::open(hemocosim::cosim::link_options(
        RunId::new(&id).unwrap(),
        Participant::Net1d,
    ))
    .unwrap();
    let child = spawn(&[
        "local2d",
        "--couple",
        &id,
        "--scenario",
        scenario.to_str().unwrap(),
    ]);
    let header = RunHeader::now(RunId::new(&id).unwrap(), Participant::Net1d, 0);
    assert_refuses_schema(&mut link, header, child);
}

/// Ctrl-C (SIGINT) to the 1D process: it stops at the next window and finalises the
/// recording (no damage), the 2D process sees it leave, the run fails saying so.
#[cfg(feature = "iceoryx2")]
#[test]
fn ctrl_c_finalises_the_recording() {
    let dir = tmp_dir("sigint");
    let sup = start_long_run("iceoryx2", &run_id("int"), &dir);
    let pid = child_named(sup.id(), "net1d");
    let st = Command::new("kill")
        .args(["-INT", &pid.to_string()])
        .status();
    assert!(st.unwrap().success());
    let out = wait_with_timeout(sup, Duration::from_secs(60));
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("interrupted; the recording was finalised"),
        "{}",
        text(&out)
    );
    let rec = RecordedRun::open(dir.join("run.mcap")).unwrap();
    assert!(rec.damage().is_none(), "{:?}", rec.damage());
    assert!(messages::<InterfaceState>(&rec).len() >= 300);
}
