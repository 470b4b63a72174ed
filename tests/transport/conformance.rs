//! One conformance suite for every transport: each test is written once, generic over the
//! backend, and instantiated for in-process, iceoryx2, zenoh over TCP, zenoh over TLS and zenoh
//! over QUIC by `conformance!` below. The TLS and QUIC tests make their own CA and certificates
//! (rcgen); after the suite, the ways a TLS or QUIC link must be refused: a connector trusting
//! another CA, and with mutual TLS a connector certificate from another CA. The TLS tests that
//! exchange messages
//! are ignored by default (run them with `--ignored`): zenoh 1.10's TLS link reads and writes
//! one rustls stream from two tasks at once (eclipse-zenoh/zenoh#2557), and now and then a
//! write fails ("handshake not complete") and the link drops, in about one run in eight of
//! them on a loaded 2-core machine.
//!
//! Each participant runs in its own thread and opens its link there (iceoryx2 ports stay on their
//! thread). Every wait has a timeout; run ids are unique per test and process.

use crate::common;
#[cfg(feature = "zenoh")]
use crate::common::tls::{cert_dir, Pki};
use crate::common::transport::{respond, state, Backend, Run};
use hemocosim::msgs::{
    flags, InterfaceState, LesionResponse, Participant, RunHeader, StepTiming, SCHEMA_VERSION,
};
use hemocosim::transport::{Link, LinkError};
#[cfg(feature = "zenoh")]
use std::sync::Arc;
use std::thread;
use std::time::{Duration, Instant};

const NET: Participant = Participant::Net1d;
const LES: Participant = Participant::Local2d;
/// Generous time for a partner to appear (threads on a loaded 2-core machine).
const MEET: Duration = Duration::from_secs(20);
/// Generous time for one answer.
const ANSWER: Duration = Duration::from_secs(10);

/// The 2D side: answers every interface state and publishes a timing per step, until a state
/// flagged FINAL.
fn serve<B: Backend>(b: B, run: Run, tag: f64) -> thread::JoinHandle<Result<u64, LinkError>> {
    thread::spawn(move || {
        let mut link = b.open(&run, LES, NET)?;
        link.handshake(MEET)?;
        let mut n = 0;
        loop {
            let s = link.answer(ANSWER, |s| {
                let mut expected = state(s.step, tag);
                expected.flags |= s.flags & flags::FINAL;
                assert_eq!(*s, expected, "2D side got a state of another step or run");
                respond(s)
            })?;
            link.send(&StepTiming {
                step: s.step,
                solve_ns: s.step * 11,
                exchange_ns: s.step * 13,
                iterations: 1,
                participant: LES,
            })?;
            n += 1;
            if s.flags & flags::FINAL != 0 {
                break;
            }
        }
        link.close()?;
        Ok(n)
    })
}

/// The 1D side: `steps` exchanges, checking every response and timing exactly and in order.
fn drive<B: Backend>(b: &B, run: &Run, steps: u64, tag: f64) -> Result<(), LinkError> {
    let mut link = b.open(run, NET, LES)?;
    let theirs = link.handshake(MEET)?;
    assert_eq!(theirs.participant, LES);
    assert_eq!(theirs.run_id, run.id);
    assert_eq!(theirs.schema_version, SCHEMA_VERSION);
    for k in 0..steps {
        let mut s = state(k, tag);
        if k + 1 == steps {
            s.flags |= flags::FINAL;
        }
        let r = link.exchange(&s, ANSWER)?;
        assert_eq!(r, respond(&s), "response to step {k}");
        let t = link.recv::<StepTiming>(ANSWER)?;
        assert_eq!((t.step, t.solve_ns, t.participant), (k, k * 11, LES));
    }
    link.close()
}

fn s(tag: f64, k: u64) -> InterfaceState {
    let mut s = state(k, tag);
    s.flags |= flags::FINAL;
    s
}

// ---- the tests, written once ----------------------------------------------------------------

/// 1000 exchanges arrive in order with exactly the values sent, both ways.
pub fn exchanges_in_order_exact<B: Backend>(b: B) {
    let run = Run::new("order");
    let server = serve(b.clone(), run.clone(), 0.0);
    drive(&b, &run, 1000, 0.0).expect("1D side");
    assert_eq!(server.join().expect("2D thread").expect("2D side"), 1000);
}

/// Heartbeats arrive with increasing beats from the partner only.
pub fn heartbeat<B: Backend>(b: B) {
    let run = Run::new("beat");
    let b2 = b.clone();
    let r2 = run.clone();
    let partner = thread::spawn(move || -> Result<(), LinkError> {
        let mut link = b2.open(&r2, LES, NET)?;
        link.handshake(MEET)?;
        for beat in 1..=5 {
            link.heartbeat(beat)?;
        }
        // Stay until the 1D side has seen them all.
        let _ = link.recv::<InterfaceState>(ANSWER)?;
        link.close()
    });
    let mut link = b.open(&run, NET, LES).expect("open");
    link.handshake(MEET).expect("handshake");
    let mut beats = Vec::new();
    while beats.len() < 5 {
        let h = link.recv::<RunHeader>(ANSWER).expect("heartbeat");
        assert_eq!(h.participant, LES);
        assert_eq!(h.pid, std::process::id());
        if h.beat > 0 {
            beats.push(h.beat);
        }
    }
    assert_eq!(beats, vec![1, 2, 3, 4, 5]);
    link.send(&s(0.0, 0)).expect("release partner");
    partner.join().expect("partner thread").expect("partner");
    link.close().expect("close");
}

/// A partner announcing another schema version is refused with `SchemaMismatch`.
pub fn schema_version_refused<B: Backend>(b: B) {
    let run = Run::new("schema");
    let b2 = b.clone();
    let r2 = run.clone();
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let stop2 = stop.clone();
    let impostor = thread::spawn(move || -> Result<(), LinkError> {
        let mut link = b2.open(&r2, LES, NET)?;
        let mut h = RunHeader::now(r2.id, LES, 0);
        h.schema_version = SCHEMA_VERSION + 1;
        let until = Instant::now() + MEET;
        while !stop2.load(std::sync::atomic::Ordering::Relaxed) && Instant::now() < until {
            link.send(&h)?;
            thread::sleep(Duration::from_millis(20));
        }
        link.close()
    });
    let mut link = b.open(&run, NET, LES).expect("open");
    let e = link.handshake(MEET).expect_err("must refuse");
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    match &e {
        LinkError::SchemaMismatch { ours, theirs } => {
            assert_eq!((*ours, *theirs), (SCHEMA_VERSION, SCHEMA_VERSION + 1));
        }
        other => panic!("expected SchemaMismatch, got {other}"),
    }
    assert!(e.to_string().contains("schema version"), "{e}");
    impostor.join().expect("impostor thread").expect("impostor");
    link.close().expect("close");
}

/// A partner that never appears gives a clear time-out naming it.
pub fn timeout_without_partner<B: Backend>(b: B) {
    let run = Run::new("alone");
    let mut link = b.open(&run, NET, LES).expect("open");
    let e = link
        .handshake(Duration::from_millis(300))
        .expect_err("nobody is there");
    match &e {
        LinkError::Timeout { what, after } => {
            assert!(what.contains("local2d"), "{what}");
            assert!(*after >= Duration::from_millis(300));
        }
        other => panic!("expected Timeout, got {other}"),
    }
    let e = link
        .recv::<LesionResponse>(Duration::from_millis(100))
        .expect_err("nothing to receive");
    assert!(matches!(e, LinkError::Timeout { .. }), "{e}");
    link.close().expect("close");
}

/// Bound on partner-loss detection demanded by issue #6 (1 s). The measured figure is in the
/// benchmark; this bound is the requirement itself, not a performance goal.
const LOSS_BOUND: Duration = Duration::from_secs(1);

/// A partner that closes while we wait is reported as lost, by name, within 1 s.
pub fn partner_loss_detected<B: Backend>(b: B) {
    let run = Run::new("loss");
    let b2 = b.clone();
    let r2 = run.clone();
    let (tx, rx) = std::sync::mpsc::channel::<Instant>();
    let partner = thread::spawn(move || -> Result<(), LinkError> {
        let mut link = b2.open(&r2, LES, NET)?;
        link.handshake(MEET)?;
        let s = link.recv::<InterfaceState>(ANSWER)?;
        link.send(&respond(&s))?;
        // Leave without answering the second state.
        let _ = link.recv::<InterfaceState>(ANSWER)?;
        drop(link);
        let _ = tx.send(Instant::now());
        Ok(())
    });
    let mut link = b.open(&run, NET, LES).expect("open");
    link.handshake(MEET).expect("handshake");
    link.exchange(&state(0, 0.0), ANSWER)
        .expect("first exchange");
    let e = link
        .exchange(&state(1, 0.0), Duration::from_secs(10))
        .expect_err("partner leaves");
    let noticed = Instant::now();
    partner.join().expect("partner thread").expect("partner");
    let left = rx.recv_timeout(ANSWER).expect("partner left");
    match &e {
        LinkError::PartnerLost { partner, .. } => assert_eq!(*partner, LES),
        other => panic!("expected PartnerLost, got {other}"),
    }
    assert!(e.to_string().contains("local2d"), "{e}");
    let latency = noticed.saturating_duration_since(left);
    assert!(
        latency < LOSS_BOUND,
        "partner loss noticed after {latency:?}"
    );
}

/// Two runs with different ids on one host at once never see each other's messages.
pub fn runs_do_not_cross_talk<B: Backend>(b: B) {
    let (ra, rb) = (Run::new("xa"), Run::new("xb"));
    let sa = serve(b.clone(), ra.clone(), 1.0);
    let sb = serve(b.clone(), rb.clone(), 2.0);
    let (ba, ra2) = (b.clone(), ra.clone());
    let da = thread::spawn(move || drive(&ba, &ra2, 300, 1.0));
    drive(&b, &rb, 300, 2.0).expect("run b");
    da.join().expect("run a thread").expect("run a");
    assert_eq!(sa.join().expect("a").expect("2D a"), 300);
    assert_eq!(sb.join().expect("b").expect("2D b"), 300);
}

macro_rules! conformance {
    ($(#[$attr:meta])* $name:ident, $backend:expr) => {
        mod $name {
            use super::*;
            #[test]
            $(#[$attr])*
            fn exchanges_in_order_exact() {
                super::exchanges_in_order_exact($backend);
            }
            #[test]
            $(#[$attr])*
            fn heartbeat() {
                super::heartbeat($backend);
            }
            #[test]
            $(#[$attr])*
            fn schema_version_refused() {
                super::schema_version_refused($backend);
            }
            #[test]
            $(#[$attr])*
            fn timeout_without_partner() {
                super::timeout_without_partner($backend);
            }
            #[test]
            $(#[$attr])*
            fn partner_loss_detected() {
                super::partner_loss_detected($backend);
            }
            #[test]
            $(#[$attr])*
            fn runs_do_not_cross_talk() {
                super::runs_do_not_cross_talk($backend);
            }
        }
    };
}

conformance!(inproc, common::transport::InProc::default());
#[cfg(feature = "iceoryx2")]
conformance!(iceoryx2, common::transport::Iox);
#[cfg(feature = "zenoh")]
conformance!(zenoh, common::transport::Zen);
#[cfg(feature = "zenoh")]
conformance!(
    #[ignore = "zenoh 1.10 TLS links race reads against writes (eclipse-zenoh/zenoh#2557) and now and then drop under load"]
    zenoh_tls,
    common::transport::ZenTls::shared()
);
#[cfg(feature = "zenoh")]
conformance!(zenoh_quic, common::transport::ZenTls::shared_quic());

// ---- zenoh over TLS and QUIC: what must not connect ----------------------------------------

/// How long the refused TLS and QUIC tests wait for a partner that cannot come.
#[cfg(feature = "zenoh")]
const REFUSED: Duration = Duration::from_secs(3);

/// Both sides of `b` open, but no TLS or QUIC link comes up: each handshake ends in a time-out
/// naming the partner after `REFUSED`, and both links still close cleanly.
#[cfg(feature = "zenoh")]
fn tls_refused(b: common::transport::ZenTls) {
    let run = Run::new("tlsno");
    let (b2, r2) = (b.clone(), run.clone());
    let connector = thread::spawn(move || -> Result<LinkError, LinkError> {
        let mut link = b2.open(&r2, LES, NET)?;
        let e = link
            .handshake(REFUSED)
            .expect_err("the connector must not meet the listener");
        link.close()?;
        Ok(e)
    });
    let mut link = b.open(&run, NET, LES).expect("the listener opens");
    let e = link
        .handshake(REFUSED)
        .expect_err("the listener must not meet the connector");
    let theirs = connector
        .join()
        .expect("connector thread")
        .expect("connector");
    for (e, partner) in [(&e, "local2d"), (&theirs, "net1d")] {
        match e {
            LinkError::Timeout { what, after } => {
                assert!(what.contains(partner), "{what}");
                assert!(*after >= REFUSED, "{after:?}");
            }
            other => panic!("expected a time-out waiting for {partner}, got {other}"),
        }
    }
    link.close().expect("close");
}

/// A connector that trusts another CA refuses the listener's certificate: no link.
#[cfg(feature = "zenoh")]
fn connector_trusting_another_ca_does_not_connect(b: common::transport::ZenTls) {
    let other = Arc::new(Pki::generate(
        &cert_dir(&format!("{}-other-ca", b.protocol)),
        "other",
    ));
    tls_refused(common::transport::ZenTls {
        trusted: other,
        ..b
    });
}

/// Mutual TLS: a connector certificate signed by the listener's CA is accepted and the
/// exchanges arrive exact, in order.
#[cfg(feature = "zenoh")]
fn mtls_exchanges_in_order_exact(b: common::transport::ZenTls, tag: f64) {
    let b = common::transport::ZenTls { mtls: true, ..b };
    let run = Run::new("mtls");
    let server = serve(b.clone(), run.clone(), tag);
    drive(&b, &run, 100, tag).expect("1D side");
    assert_eq!(server.join().expect("2D thread").expect("2D side"), 100);
}

/// Mutual TLS: the listener refuses a connector certificate signed by another CA, though the
/// connector trusts the listener.
#[cfg(feature = "zenoh")]
fn mtls_connector_certificate_of_another_ca_does_not_connect(b: common::transport::ZenTls) {
    let other = Arc::new(Pki::generate(
        &cert_dir(&format!("{}-other-client", b.protocol)),
        "intruder",
    ));
    tls_refused(common::transport::ZenTls {
        shown: other,
        mtls: true,
        ..b
    });
}

#[cfg(feature = "zenoh")]
#[test]
fn zenoh_tls_connector_trusting_another_ca_does_not_connect() {
    connector_trusting_another_ca_does_not_connect(common::transport::ZenTls::shared());
}

#[cfg(feature = "zenoh")]
#[test]
#[ignore = "zenoh 1.10 TLS links race reads against writes (eclipse-zenoh/zenoh#2557) and now and then drop under load"]
fn zenoh_mtls_exchanges_in_order_exact() {
    mtls_exchanges_in_order_exact(common::transport::ZenTls::shared(), 3.0);
}

#[cfg(feature = "zenoh")]
#[test]
fn zenoh_mtls_connector_certificate_of_another_ca_does_not_connect() {
    mtls_connector_certificate_of_another_ca_does_not_connect(common::transport::ZenTls::shared());
}

// The same over QUIC: the certificates are checked in QUIC's own TLS 1.3 handshake.

#[cfg(feature = "zenoh")]
#[test]
fn zenoh_quic_connector_trusting_another_ca_does_not_connect() {
    connector_trusting_another_ca_does_not_connect(common::transport::ZenTls::shared_quic());
}

#[cfg(feature = "zenoh")]
#[test]
fn zenoh_quic_mtls_exchanges_in_order_exact() {
    mtls_exchanges_in_order_exact(common::transport::ZenTls::shared_quic(), 3.5);
}

#[cfg(feature = "zenoh")]
#[test]
fn zenoh_quic_mtls_connector_certificate_of_another_ca_does_not_connect() {
    mtls_connector_certificate_of_another_ca_does_not_connect(
        common::transport::ZenTls::shared_quic(),
    );
}
