//! The coupled run over every transport: two real processes over iceoryx2, zenoh, zenoh over
//! TLS and zenoh over QUIC give the numbers of the in-process run (two threads, the same participant code) bit
//! for bit, with 1001 exchanges each; the recording reads back with the Rust reader and the
//! Python `mcap` reader.
//!
//! The reference is the in-process run (an independent execution of the same inputs: a
//! different transport, a different process layout); equality is exact, so any message lost,
//! duplicated, reordered or altered on the wire fails the test.

use crate::common::cosim::*;
#[cfg(feature = "zenoh")]
use crate::common::tls::{cert_dir, Pki};
use crate::common::{check_mcap_with_python, python, tmp_dir};
use hemocosim::cosim::{run_in_process, Net1dOptions, Scenario, Summary};
use hemocosim::msgs::{InterfaceState, LesionResponse, RunId, Topic};
use hemocosim::record::RecordedRun;
use std::path::PathBuf;
use std::sync::OnceLock;
use std::time::Duration;

const LIMIT: Duration = Duration::from_secs(240);

struct Reference {
    dir: PathBuf,
    summary: Summary,
    states: Vec<InterfaceState>,
    responses: Vec<LesionResponse>,
}

/// The in-process run of the fast scenario, computed once per test binary.
fn reference() -> &'static Reference {
    static R: OnceLock<Reference> = OnceLock::new();
    R.get_or_init(|| {
        let dir = tmp_dir("reference");
        let id = RunId::new(&run_id("ref")).unwrap();
        let (summary, report) =
            run_in_process(&fast_scenario(), id, &Net1dOptions::new(&dir)).unwrap();
        assert_eq!(report.exchanges, 1001);
        let (states, responses) = exchanges(&dir.join("run.mcap"));
        Reference {
            dir,
            summary,
            states,
            responses,
        }
    })
}

/// Runs `s` (the fast scenario, perhaps with other transport settings) as two processes over
/// `transport` in a folder and run id tagged `tag`, and compares with the reference.
fn two_processes_match_in_process(transport: &str, tag: &str, s: &Scenario) {
    let r = reference();
    let dir = tmp_dir(tag);
    let scenario = write_scenario(&dir, s);
    let id = run_id(tag);
    let out = run(
        &[
            "run",
            "--state",
            "rest",
            scenario.to_str().unwrap(),
            "--transport",
            transport,
            "--run-id",
            &id,
            "--out",
            dir.to_str().unwrap(),
        ],
        LIMIT,
    );
    assert!(out.status.success(), "{}", text(&out));
    let s = Summary::read(&dir.join("summary.json")).unwrap();
    eprintln!(
        "{tag}: {} exchanges, rtt median {:.1} µs, wall {:.2} s (in-process {:.2} s)",
        s.exchanges, s.rtt_median_us, s.wall_time_s, r.summary.wall_time_s
    );
    assert_eq!(s.transport, transport);
    assert!(s.exchanges >= 1000, "{}", s.exchanges);
    assert_eq!(s.exchanges, r.summary.exchanges);
    assert_eq!(s.ffr.to_bits(), r.summary.ffr.to_bits(), "ffr");
    assert_eq!(
        s.ifr.map(f64::to_bits),
        r.summary.ifr.map(f64::to_bits),
        "ifr"
    );
    assert_eq!(s.dp_mean_pa.to_bits(), r.summary.dp_mean_pa.to_bits());
    let (states, responses) = exchanges(&dir.join("run.mcap"));
    assert_eq!(states.len() as u64, s.exchanges);
    assert_eq!(responses.len() as u64, s.exchanges);
    assert!(
        states == r.states,
        "interface states differ from the in-process run"
    );
    // Everything but the wall-clock-free fields is equal; responses carry no clock at all.
    assert!(
        responses == r.responses,
        "lesion responses differ from the in-process run"
    );
}

/// iceoryx2: two processes, 1001 exchanges, bit-identical to the in-process run.
#[cfg(feature = "iceoryx2")]
#[test]
fn iceoryx2_processes_match_in_process_bit_for_bit() {
    two_processes_match_in_process("iceoryx2", "iceoryx2", &fast_scenario());
}

/// zenoh over loopback: two processes, 1001 exchanges, bit-identical to the in-process run.
#[cfg(feature = "zenoh")]
#[test]
fn zenoh_processes_match_in_process_bit_for_bit() {
    two_processes_match_in_process("zenoh", "zenoh", &fast_scenario());
}

/// zenoh over TLS on loopback (`[transport.zenoh_tls]` with a CA and certificates the test
/// makes; the loopback default endpoint is then `tls/127.0.0.1:<port>`): two processes, 1001
/// exchanges, bit-identical to the in-process run.
#[cfg(feature = "zenoh")]
#[test]
#[ignore = "zenoh 1.10 TLS links race reads against writes (eclipse-zenoh/zenoh#2557) and now and then drop under load"]
fn zenoh_tls_processes_match_in_process_bit_for_bit() {
    let pki = Pki::generate(&cert_dir("run"), "run");
    let mut s = fast_scenario();
    s.transport.zenoh_tls = Some(pki.scenario_input(false));
    two_processes_match_in_process("zenoh", "zenoh-tls", &s);
}

/// zenoh over QUIC on loopback (`[transport.zenoh_tls]` with `loopback_protocol = "quic"` and
/// a CA and certificates the test makes; the loopback default endpoint is then
/// `quic/127.0.0.1:<port>`): two processes, 1001 exchanges, bit-identical to the in-process run.
#[cfg(feature = "zenoh")]
#[test]
fn zenoh_quic_processes_match_in_process_bit_for_bit() {
    let pki = Pki::generate(&cert_dir("quic-run"), "quic-run");
    let mut s = fast_scenario();
    s.transport.zenoh_tls = Some(hemocosim::cosim::ZenohTlsInput {
        loopback_protocol: hemocosim::cosim::SecureLink::Quic,
        ..pki.scenario_input(false)
    });
    two_processes_match_in_process("zenoh", "zenoh-quic", &s);
}

/// `hemocosim run` refuses TLS settings it cannot use before starting anyone, naming the
/// field: a certificate file that is not there, a tcp/ endpoint with TLS settings, a quic/
/// endpoint without them.
#[cfg(feature = "zenoh")]
#[test]
fn zenoh_tls_bad_settings_are_refused_naming_the_field() {
    let pki = Pki::generate(&cert_dir("bad"), "bad");
    let dir = tmp_dir("zenoh-tls-bad");
    let mut s = fast_scenario();
    let mut tls = pki.scenario_input(false);
    tls.listen_certificate = Some(dir.join("missing.pem"));
    s.transport.zenoh_tls = Some(tls);
    let mut tcp = s.clone();
    tcp.transport.zenoh_tls = Some(pki.scenario_input(false));
    tcp.transport.zenoh_listen = vec!["tcp/127.0.0.1:7447".into()];
    let mut quic = fast_scenario();
    quic.transport.zenoh_listen = vec!["quic/127.0.0.1:7447".into()];
    for (s, field) in [
        (s, "transport.zenoh_tls.listen_certificate"),
        (tcp, "transport.zenoh_listen/zenoh_connect"),
        (quic, "transport.zenoh_tls"),
    ] {
        let scenario = write_scenario(&dir, &s);
        let out = run(
            &[
                "run",
                "--state",
                "rest",
                scenario.to_str().unwrap(),
                "--transport",
                "zenoh",
                "--run-id",
                &run_id("tlsbad"),
                "--out",
                dir.to_str().unwrap(),
            ],
            LIMIT,
        );
        assert!(!out.status.success(), "{}", text(&out));
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(field), "{field} not named: {}", text(&out));
        assert!(
            !err.contains("participant"),
            "a participant was started: {err}"
        );
    }
}

/// The Rust reader: one channel per topic with a `jsonschema` schema that parses as JSON,
/// interface and response counts equal to the exchanges, one timing per window from each
/// side, the run configuration stored as metadata.
#[test]
fn recording_reads_back_with_the_rust_reader() {
    let r = reference();
    let run = RecordedRun::open(r.dir.join("run.mcap")).unwrap();
    assert!(run.damage().is_none());
    let info = run.info();
    assert_eq!(info.channels.len(), Topic::ALL.len());
    for t in Topic::ALL {
        let c = run
            .channel_of(t)
            .unwrap_or_else(|| panic!("no channel {t:?}"));
        assert!(c.topic.ends_with(t.name()), "{}", c.topic);
        assert_eq!(c.encoding, "json");
        assert_eq!(c.schema_encoding, "jsonschema");
    }
    let count = |t: Topic| {
        info.channels
            .iter()
            .find(|c| c.topic.ends_with(t.name()))
            .unwrap()
            .count
    };
    let n = r.summary.exchanges;
    assert_eq!(count(Topic::Interface), n);
    assert_eq!(count(Topic::Response), n);
    assert_eq!(count(Topic::Timing), 2 * r.summary.windows);
    assert!(count(Topic::Header) >= 2, "run headers of both sides");
    assert!(info.metadata.iter().any(|m| m == "run_config"));
    let counts = &r.summary.mcap_counts;
    assert_eq!(counts["interface"], n);
    assert_eq!(counts["response"], n);
}

/// The Python `mcap` reader with `jsonschema` (tests/python/check_mcap.py): a channel per
/// topic, every schema valid JSON Schema, every message valid against it, counts equal to the
/// exchanges. Runs when `HEMOCOSIM_PYTHON` names a Python with those packages.
#[test]
fn recording_reads_back_with_the_python_reader() {
    let Some(python) = python("the Python mcap check") else {
        return;
    };
    let r = reference();
    check_mcap_with_python(&python, &r.dir.join("run.mcap"), r.summary.exchanges);
}
