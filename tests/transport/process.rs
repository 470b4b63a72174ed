//! Two real OS processes over iceoryx2 and zenoh: 1000 exact exchanges, kill -9 of the partner
//! reported within 1 s, and a restart under the same run id after the crash.
//!
//! The partner is this test binary re-invoked with `HEMOCOSIM_TEST_PARTNER` set: its
//! `partner_process` test then plays the 2D side instead of returning at once.
#![cfg(any(feature = "iceoryx2", feature = "zenoh"))]

use crate::common;
use crate::common::reinvoke;
#[allow(unused_imports)]
use crate::common::transport::{respond, state, Backend, Run};
use hemocosim::msgs::{flags, InterfaceState, Participant, RunId};
#[allow(unused_imports)]
use hemocosim::transport::{Link, LinkError};
use std::process::{Child, Stdio};
#[allow(unused_imports)]
use std::time::{Duration, Instant};

const ENV_ROLE: &str = "HEMOCOSIM_TEST_PARTNER";
const ENV_RUN: &str = "HEMOCOSIM_TEST_RUN";
const ENV_PORT: &str = "HEMOCOSIM_TEST_PORT";

/// Serves until a FINAL state, or — with `linger` — keeps serving until killed (at most 60 s,
/// so a forgotten child never outlives the test run by much).
fn serve_in_child<B: Backend>(b: B, run: Run) -> Result<(), LinkError> {
    let mut link = b.open(&run, Participant::Local2d, Participant::Net1d)?;
    link.handshake(Duration::from_secs(30))?;
    let until = Instant::now() + Duration::from_secs(60);
    while Instant::now() < until {
        let s = match link.recv::<InterfaceState>(Duration::from_secs(1)) {
            Ok(s) => s,
            Err(LinkError::Timeout { .. }) => continue,
            Err(e) => return Err(e),
        };
        link.send(&respond(&s))?;
        if s.flags & flags::FINAL != 0 {
            break;
        }
    }
    link.close()
}

/// The child's entry point; a no-op in a normal test run.
#[test]
fn partner_process() {
    let Ok(role) = std::env::var(ENV_ROLE) else {
        return;
    };
    let run = Run {
        id: RunId::new(&std::env::var(ENV_RUN).expect("run id")).expect("valid run id"),
        port: std::env::var(ENV_PORT)
            .expect("port")
            .parse()
            .expect("port number"),
    };
    let result: Result<(), LinkError> = match role.as_str() {
        #[cfg(feature = "iceoryx2")]
        "iceoryx2" => serve_in_child(common::transport::Iox, run),
        #[cfg(feature = "zenoh")]
        "zenoh" => serve_in_child(common::transport::Zen, run),
        other => panic!("unknown partner backend {other}"),
    };
    if let Err(e) = result {
        eprintln!("partner: {e}");
        std::process::exit(3);
    }
}

fn spawn_partner(backend: &str, run: &Run) -> Child {
    reinvoke(module_path!(), "partner_process")
        .env(ENV_ROLE, backend)
        .env(ENV_RUN, run.id.as_str())
        .env(ENV_PORT, run.port.to_string())
        .stdout(Stdio::null())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("spawn the partner process")
}

/// Waits for `child` to exit, killing it after `limit`.
fn reap(mut child: Child, limit: Duration) -> std::process::ExitStatus {
    let until = Instant::now() + limit;
    loop {
        if let Some(status) = child.try_wait().expect("wait for the partner") {
            return status;
        }
        if Instant::now() >= until {
            let _ = child.kill();
            let status = child.wait().expect("reap the partner");
            panic!("partner did not exit within {limit:?} ({status})");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// 1000 exchanges with a partner process, exact values, clean exit on both sides.
#[allow(dead_code)]
fn two_processes<B: Backend>(b: B, name: &str) {
    let run = Run::new("proc");
    let child = spawn_partner(name, &run);
    let mut link = b
        .open(&run, Participant::Net1d, Participant::Local2d)
        .expect("open");
    let theirs = link.handshake(Duration::from_secs(30)).expect("handshake");
    assert_eq!(theirs.participant, Participant::Local2d);
    assert_ne!(theirs.pid, std::process::id(), "partner is another process");
    for k in 0..1000 {
        let mut s = state(k, 0.0);
        if k == 999 {
            s.flags |= flags::FINAL;
        }
        let r = link
            .exchange(&s, Duration::from_secs(10))
            .expect("exchange");
        assert_eq!(r, respond(&s));
    }
    let status = reap(child, Duration::from_secs(20));
    assert!(status.success(), "partner exited with {status}");
    link.close().expect("close");
}

/// kill -9 of the partner process is reported, naming it, within 1 s (the bound issue #6
/// demands); then a new partner under the same run id works (stale resources are cleaned).
#[allow(dead_code)]
fn kill_and_restart<B: Backend>(b: B, name: &str) {
    let run = Run::new("kill");
    let mut child = spawn_partner(name, &run);
    let mut link = b
        .open(&run, Participant::Net1d, Participant::Local2d)
        .expect("open");
    link.handshake(Duration::from_secs(30)).expect("handshake");
    for k in 0..10 {
        link.exchange(&state(k, 0.0), Duration::from_secs(10))
            .expect("exchange before the kill");
    }
    child.kill().expect("SIGKILL the partner");
    let killed = Instant::now();
    child.wait().expect("reap the killed partner");
    let e = link
        .exchange(&state(10, 0.0), Duration::from_secs(10))
        .expect_err("partner is dead");
    let latency = killed.elapsed();
    match &e {
        LinkError::PartnerLost { partner, .. } => assert_eq!(*partner, Participant::Local2d),
        other => panic!("expected PartnerLost, got {other}"),
    }
    assert!(e.to_string().contains("local2d"), "{e}");
    assert!(
        latency < Duration::from_secs(1),
        "loss noticed after {latency:?}"
    );
    eprintln!("{name}: kill -9 noticed after {latency:?}: {e}");
    drop(link);

    // Restart both sides under the same run id.
    let child = spawn_partner(name, &run);
    let mut link = b
        .open(&run, Participant::Net1d, Participant::Local2d)
        .expect("reopen after the crash");
    link.handshake(Duration::from_secs(30))
        .expect("handshake after restart");
    for k in 0..20 {
        let mut s = state(k, 0.0);
        if k == 19 {
            s.flags |= flags::FINAL;
        }
        assert_eq!(
            link.exchange(&s, Duration::from_secs(10))
                .expect("exchange after restart"),
            respond(&s)
        );
    }
    assert!(reap(child, Duration::from_secs(20)).success());
    link.close().expect("close");
}

#[cfg(feature = "iceoryx2")]
#[test]
fn iceoryx2_two_processes() {
    if std::env::var(ENV_ROLE).is_ok() {
        return;
    }
    two_processes(common::transport::Iox, "iceoryx2");
}

#[cfg(feature = "iceoryx2")]
#[test]
fn iceoryx2_kill_and_restart() {
    if std::env::var(ENV_ROLE).is_ok() {
        return;
    }
    kill_and_restart(common::transport::Iox, "iceoryx2");
}

#[cfg(feature = "zenoh")]
#[test]
fn zenoh_two_processes() {
    if std::env::var(ENV_ROLE).is_ok() {
        return;
    }
    two_processes(common::transport::Zen, "zenoh");
}

#[cfg(feature = "zenoh")]
#[test]
fn zenoh_kill_and_restart() {
    if std::env::var(ENV_ROLE).is_ok() {
        return;
    }
    kill_and_restart(common::transport::Zen, "zenoh");
}
