//! MCAP recorder and reader: round trip, damaged files, schema-version refusal, and a recorder
//! killed with SIGKILL in a child process.

use crate::common::transport::{respond, state};
use crate::common::{check_mcap_with_python, python, reinvoke, tmp_path};
use crate::write_foreign_schema_mcap;
use hemocosim::msgs::{
    self, CouplingIteration, InterfaceState, LesionResponse, Participant, RunHeader, RunId,
    StepTiming, Topic, SCHEMA_VERSION,
};
use hemocosim::record::RecordingLink;
use hemocosim::record::{ReadError, RecordedRun, Recorder, RecorderOptions, META_CONFIG, META_RUN};
use hemocosim::transport::inproc::Bus;
use hemocosim::transport::{Link, LinkOptions};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::{Duration, Instant};

fn run_id(tag: &str) -> RunId {
    RunId::new(&format!("r{}-{tag}", std::process::id())).expect("run id")
}

fn config() -> BTreeMap<String, String> {
    BTreeMap::from([
        (
            "scenario".to_string(),
            "[lesion]\narea_reduction = 0.7\n".to_string(),
        ),
        ("transport".to_string(), "in-process".to_string()),
    ])
}

/// Writes `n` steps: interface + response + iteration + timing each, and a header.
fn write_run(path: &PathBuf, id: &RunId, n: u64, options: &RecorderOptions) -> Recorder {
    let mut rec = Recorder::create(path, id, &config(), options).expect("create");
    rec.record(&RunHeader::now(*id, Participant::Net1d, 0), 1)
        .expect("header");
    for k in 0..n {
        let s = state(k, 0.0);
        rec.record_at(&s, 1_000 + k * 10, 1_000 + k * 10)
            .expect("state");
        rec.record_at(&respond(&s), 1_005 + k * 10, 1_004 + k * 10)
            .expect("response");
        rec.record_at(
            &CouplingIteration {
                step: k,
                time_s: s.time_s,
                residual_q: 1e-3 / (k as f64 + 1.0),
                residual_p: 2e-3,
                omega: 0.5,
                iteration: 0,
                flags: msgs::flags::CONVERGED,
            },
            1_006 + k * 10,
            1_006 + k * 10,
        )
        .expect("iteration");
        rec.record_at(
            &StepTiming {
                step: k,
                solve_ns: 100 + k,
                exchange_ns: 7,
                iterations: 1,
                participant: Participant::Local2d,
            },
            1_007 + k * 10,
            1_007 + k * 10,
        )
        .expect("timing");
    }
    rec
}

#[test]
fn round_trip_every_channel_exact() {
    let path = tmp_path("roundtrip.mcap");
    let id = run_id("rt");
    let rec = write_run(&path, &id, 1000, &RecorderOptions::default());
    let summary = rec.finish().expect("finish");
    assert_eq!(summary.counts, [1000, 1000, 1, 1000, 1000, 0, 0]);

    let run = RecordedRun::open(&path).expect("read back");
    assert!(run.damage().is_none(), "{:?}", run.damage());
    assert_eq!(run.schema_version(), Some(SCHEMA_VERSION));
    assert_eq!(run.run_id(), Some(id.as_str()));
    assert_eq!(run.metadata[META_CONFIG], config());
    assert!(run.metadata.contains_key(META_RUN));

    let states: Vec<_> = run
        .messages::<InterfaceState>()
        .collect::<Result<_, _>>()
        .expect("decode states");
    assert_eq!(states.len(), 1000);
    for (k, r) in states.iter().enumerate() {
        let k = k as u64;
        assert_eq!(r.message, state(k, 0.0), "state {k} bit for bit");
        assert_eq!((r.sequence, r.log_time_ns), (k as u32, 1_000 + k * 10));
    }
    let responses: Vec<_> = run
        .messages::<LesionResponse>()
        .collect::<Result<_, _>>()
        .expect("decode responses");
    for (k, r) in responses.iter().enumerate() {
        assert_eq!(r.message, respond(&state(k as u64, 0.0)));
        assert_eq!(r.publish_time_ns, 1_004 + k as u64 * 10);
    }

    // One channel per topic, named like the bus, with the type's schema.
    let topics = msgs::Topics::new(&id);
    for (type_name, topic, schema) in msgs::all_schemas() {
        let ch = run.channel_of(topic).expect("channel per topic");
        assert_eq!(ch.topic, topics.name(topic));
        assert_eq!(ch.schema_name, type_name);
        assert_eq!(ch.schema_encoding, "jsonschema");
        assert_eq!(ch.encoding, "json");
        assert!(schema.is_object());
    }

    let info = run.info();
    assert_eq!(info.messages, 4001);
    assert_eq!(info.channels.len(), Topic::ALL.len());
    let text = info.to_string();
    assert!(text.contains("hemocosim::InterfaceState"), "{text}");
    assert!(text.contains("complete:       yes"), "{text}");
}

#[test]
fn truncated_file_reads_up_to_the_damage() {
    let path = tmp_path("truncate.mcap");
    let id = run_id("tr");
    // Small chunks so that the file holds many of them.
    let options = RecorderOptions {
        chunk_size: 4096,
        ..Default::default()
    };
    write_run(&path, &id, 2000, &options)
        .finish()
        .expect("finish");
    let bytes = std::fs::read(&path).expect("read");
    let whole = RecordedRun::open(&path).expect("whole");
    let all: Vec<_> = whole
        .messages::<InterfaceState>()
        .collect::<Result<_, _>>()
        .expect("all");

    for cut in [bytes.len() / 3, bytes.len() / 2, bytes.len() * 2 / 3] {
        let cut_path = tmp_path(&format!("truncate-{cut}.mcap"));
        std::fs::write(&cut_path, &bytes[..cut]).expect("write truncated");
        let run = RecordedRun::open(&cut_path).expect("a truncated file still opens");
        let damage = run.damage().expect("damage reported");
        assert!(damage.offset as usize <= cut, "{damage}");
        assert!(damage.messages_before > 0, "{damage}");
        let some: Vec<_> = run
            .messages::<InterfaceState>()
            .collect::<Result<_, _>>()
            .expect("decode what survived");
        assert!(!some.is_empty() && some.len() < all.len());
        assert_eq!(
            &all[..some.len()],
            &some[..],
            "survivors are an exact prefix"
        );
        assert!(run.info().to_string().contains("stopped at byte"));
    }

    // Garbage in the middle of the file: reading stops there, with the reason.
    let mut bad = bytes.clone();
    let mid = bad.len() / 2;
    for b in &mut bad[mid..mid + 64] {
        *b ^= 0x5a;
    }
    let bad_path = tmp_path("garbled.mcap");
    std::fs::write(&bad_path, &bad).expect("write garbled");
    let run = RecordedRun::open(&bad_path).expect("a garbled file still opens");
    let damage = run.damage().expect("damage reported");
    assert!(damage.offset as usize <= mid + 64, "{damage}");
    assert!(run.messages.len() < whole.messages.len());

    // Not MCAP at all.
    let junk = tmp_path("junk.mcap");
    std::fs::write(&junk, b"not an mcap file").expect("write junk");
    assert!(matches!(
        RecordedRun::open(&junk),
        Err(ReadError::NotMcap { .. })
    ));
}

#[test]
fn other_schema_version_refused() {
    let path = tmp_path("foreign.mcap");
    write_foreign_schema_mcap(&path, None);
    let e = RecordedRun::open(&path).expect_err("must refuse");
    match &e {
        ReadError::SchemaVersion { file, ours, .. } => {
            assert_eq!((*file, *ours), (SCHEMA_VERSION + 1, SCHEMA_VERSION))
        }
        other => panic!("expected SchemaVersion, got {other}"),
    }
    assert!(e.to_string().contains("schema version"), "{e}");
    // --info still reads it.
    let info = RecordedRun::open_any_version(&path).expect("info").info();
    assert_eq!(info.schema_version, Some(SCHEMA_VERSION + 1));
}

#[test]
fn recording_link_logs_both_directions() {
    let path = tmp_path("link.mcap");
    let id = run_id("link");
    let bus = Bus::new();
    let b2 = bus.clone();
    let server = std::thread::spawn(move || {
        let mut l = b2
            .open(LinkOptions::new(
                id,
                Participant::Local2d,
                Participant::Net1d,
            ))
            .expect("open 2D");
        l.handshake(Duration::from_secs(10)).expect("2D handshake");
        for _ in 0..50 {
            let s = l
                .recv::<InterfaceState>(Duration::from_secs(10))
                .expect("state");
            l.send(&respond(&s)).expect("respond");
        }
    });
    let rec = Recorder::create(&path, &id, &config(), &RecorderOptions::default()).expect("rec");
    let link = bus
        .open(LinkOptions::new(
            id,
            Participant::Net1d,
            Participant::Local2d,
        ))
        .expect("open 1D");
    let mut link = RecordingLink::new(link, rec);
    link.handshake(Duration::from_secs(10)).expect("handshake");
    for k in 0..50 {
        let s = state(k, 0.0);
        assert_eq!(
            link.exchange(&s, Duration::from_secs(10)).expect("x"),
            respond(&s)
        );
    }
    server.join().expect("2D thread");
    link.close().expect("close finishes the file");
    let run = RecordedRun::open(&path).expect("read");
    assert!(run.damage().is_none());
    let counts: BTreeMap<_, _> = run
        .info()
        .channels
        .into_iter()
        .map(|c| (c.schema, c.count))
        .collect();
    assert_eq!(counts["hemocosim::InterfaceState"], 50);
    assert_eq!(counts["hemocosim::LesionResponse"], 50);
    assert!(
        counts["hemocosim::RunHeader"] >= 2,
        "ours and the partner's"
    );
    let _ = Topic::ALL;
}

const ENV_CHILD: &str = "HEMOCOSIM_TEST_RECORDER_CHILD";
const CHILD_MESSAGES: u64 = 300;

/// Child entry point: records `CHILD_MESSAGES` states, says so on stdout, then idles calling
/// `tick` until killed (at most 60 s).
#[test]
fn recorder_child() {
    let Ok(path) = std::env::var(ENV_CHILD) else {
        return;
    };
    let id = run_id("kill");
    let mut rec =
        Recorder::create(&path, &id, &config(), &RecorderOptions::default()).expect("create");
    for k in 0..CHILD_MESSAGES {
        rec.record(&state(k, 0.0), 0).expect("record");
    }
    println!("RECORDED {CHILD_MESSAGES}");
    use std::io::Write;
    std::io::stdout().flush().expect("flush stdout");
    let until = Instant::now() + Duration::from_secs(60);
    while Instant::now() < until {
        rec.tick().expect("tick");
        std::thread::sleep(Duration::from_millis(10));
    }
    // Never finishes normally: the parent kills us first.
    std::mem::forget(rec);
}

#[test]
fn killed_recorder_loses_at_most_the_flush_interval() {
    if std::env::var(ENV_CHILD).is_ok() {
        return;
    }
    use std::io::BufRead;
    let path = tmp_path("killed.mcap");
    let mut child = reinvoke(module_path!(), "recorder_child")
        .env(ENV_CHILD, &path)
        .stdout(std::process::Stdio::piped())
        .spawn()
        .expect("spawn recorder child");
    let stdout = child.stdout.take().expect("child stdout");
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in std::io::BufReader::new(stdout)
            .lines()
            .map_while(Result::ok)
        {
            if line.contains("RECORDED") {
                let _ = tx.send(());
            }
        }
    });
    rx.recv_timeout(Duration::from_secs(60))
        .expect("child recorded its messages");
    // Longer than the 1 s flush interval: everything recorded must be on disk by then.
    std::thread::sleep(Duration::from_millis(2500));
    child.kill().expect("SIGKILL the recorder");
    child.wait().expect("reap");

    let run = RecordedRun::open(&path).expect("the killed recorder's file opens");
    assert!(run.damage().is_some(), "no footer, so damage is reported");
    let states: Vec<_> = run
        .messages::<InterfaceState>()
        .collect::<Result<_, _>>()
        .expect("decode survivors");
    assert_eq!(states.len() as u64, CHILD_MESSAGES, "{}", run.info());
    for (k, r) in states.iter().enumerate() {
        assert_eq!(r.message, state(k as u64, 0.0));
    }
}

/// The reference Python reader (`mcap`, with `jsonschema`) accepts a recording: a channel per
/// topic, valid JSON Schemas, every message valid, counts equal to the exchanges. Runs when
/// `HEMOCOSIM_PYTHON` names a Python with those packages (e.g. a venv's `bin/python`).
#[test]
fn python_reader_accepts_the_recording() {
    let Some(python) = python("the Python mcap check") else {
        return;
    };
    let path = tmp_path("python.mcap");
    let id = run_id("py");
    write_run(&path, &id, 1000, &RecorderOptions::default())
        .finish()
        .expect("finish");
    check_mcap_with_python(&python, &path, 1000);
}
