//! MCAP replay (`hemocosim replay`, library `record::replay`): `--info`, CSV export bit for bit,
//! republishing over in-process, iceoryx2 and zenoh, topic filters and time windows, pacing,
//! `--loop`, damaged files and schema-version refusal.
//!
//! Every recording is made here with the [`Recorder`], with log times chosen by the test, so
//! the expected counts, windows and spans follow from the construction (analytic); the values
//! replayed or exported are compared with the same file read back through the typed reader
//! (`RecordedRun::messages`), an independent decoding path.

use crate::common;
use crate::common::transport::{respond, state, Backend, InProc, Run};
use crate::common::{command, tmp_path};
use crate::write_foreign_schema_mcap;
use hemocosim::msgs::{
    self, CouplingIteration, InterfaceState, LesionResponse, Participant, RunHeader, RunId,
    StepTiming, SCHEMA_VERSION,
};
use hemocosim::record::replay::{self, Rate, ReplayOptions, ReplayPlan};
use hemocosim::record::{RecordedRun, Recorder, RecorderOptions};
use hemocosim::transport::{Link, PartnerStatus};
use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Log time of the first message of every recording [ns since the Unix epoch].
const T0: u64 = 1_765_000_000_000_000_000;

/// Records a run header at `T0`, then for each step `k` < `n`, `spacing_ns` apart, an interface
/// state (+1 µs), its response (+2 µs), an iteration (+3 µs) and a timing (+4 µs).
fn record(path: &Path, id: &RunId, n: u64, spacing_ns: u64, options: &RecorderOptions) {
    let config = BTreeMap::from([("scenario".to_string(), "[lesion]\n".to_string())]);
    let mut rec = Recorder::create(path, id, &config, options).expect("create");
    rec.record_at(&RunHeader::now(*id, Participant::Net1d, 0), T0, T0)
        .expect("header");
    for k in 0..n {
        let t = T0 + k * spacing_ns;
        let s = state(k, 0.25);
        rec.record_at(&s, t + 1_000, t + 900).expect("state");
        rec.record_at(&respond(&s), t + 2_000, t + 1_900)
            .expect("response");
        let it = CouplingIteration {
            step: k,
            time_s: s.time_s,
            residual_q: 1e-3 / (k as f64 + 3.0),
            residual_p: std::f64::consts::E * 1e-5,
            omega: 0.1 + 1.0 / (k as f64 + 7.0),
            iteration: 0,
            flags: msgs::flags::CONVERGED,
        };
        rec.record_at(&it, t + 3_000, t + 3_000).expect("iteration");
        let timing = StepTiming {
            step: k,
            solve_ns: 1_000 + 17 * k,
            exchange_ns: 5 + k,
            iterations: 1,
            participant: Participant::Local2d,
        };
        rec.record_at(&timing, t + 4_000, t + 4_000)
            .expect("timing");
    }
    rec.finish().expect("finish");
}

fn all<M: msgs::Message>(run: &RecordedRun) -> Vec<M> {
    run.messages::<M>()
        .map(|r| r.expect("decode").message)
        .collect()
}

/// Runs the CLI with stdout/stderr in files, killed after `timeout`; optionally sends SIGINT
/// after `interrupt_after`.
fn hemocosim_with(
    args: &[&str],
    timeout: Duration,
    interrupt_after: Option<Duration>,
) -> (ExitStatus, String, String) {
    static N: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
    let n = N.fetch_add(1, Ordering::Relaxed);
    let out_path = tmp_path(&format!("cli-{n}.out"));
    let err_path = tmp_path(&format!("cli-{n}.err"));
    let mut child = command()
        .args(args)
        .stdout(Stdio::from(std::fs::File::create(&out_path).expect("out")))
        .stderr(Stdio::from(std::fs::File::create(&err_path).expect("err")))
        .spawn()
        .expect("the hemocosim binary runs");
    let start = Instant::now();
    let mut interrupted = false;
    let status = loop {
        if let Some(status) = child.try_wait().expect("wait") {
            break status;
        }
        if let Some(after) = interrupt_after {
            if !interrupted && start.elapsed() >= after {
                let ok = Command::new("kill")
                    .args(["-INT", &child.id().to_string()])
                    .status()
                    .expect("kill runs");
                assert!(ok.success());
                interrupted = true;
            }
        }
        if start.elapsed() > timeout {
            let _ = child.kill();
            let _ = child.wait();
            panic!("hemocosim {args:?} did not finish within {timeout:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let read = |p: &Path| std::fs::read_to_string(p).expect("read output");
    (status, read(&out_path), read(&err_path))
}

fn hemocosim(args: &[&str]) -> (ExitStatus, String, String) {
    hemocosim_with(args, Duration::from_secs(60), None)
}

/// `--info`: run id, schema version, metadata keys, every channel with its schema and count,
/// and the time range, all known from the construction of the recording.
#[test]
fn info_lists_channels_schemas_counts_and_range() {
    let path = tmp_path("info.mcap");
    let id = RunId::new("info-run").unwrap();
    record(&path, &id, 50, 10_000_000, &RecorderOptions::default());
    let (status, out, err) = hemocosim(&["replay", path.to_str().unwrap(), "--info"]);
    assert!(status.success(), "{err}");
    assert!(out.contains("run id:         info-run"), "{out}");
    assert!(
        out.contains(&format!("schema version: {SCHEMA_VERSION}")),
        "{out}"
    );
    assert!(out.contains("messages:       201"), "{out}");
    // First message at T0 (the header), last the timing of step 49 at T0 + 49·10 ms + 4 µs.
    let last = T0 + 49 * 10_000_000 + 4_000;
    assert!(
        out.contains(&format!("time range:     {T0} – {last} ns (0.490004 s)")),
        "{out}"
    );
    for (topic, schema, n) in [
        ("interface", "hemocosim::InterfaceState", 50),
        ("response", "hemocosim::LesionResponse", 50),
        ("header", "hemocosim::RunHeader", 1),
        ("iteration", "hemocosim::CouplingIteration", 50),
        ("timing", "hemocosim::StepTiming", 50),
    ] {
        let line = out
            .lines()
            .find(|l| {
                l.trim_start()
                    .starts_with(&format!("hemocosim/info-run/{topic} "))
            })
            .unwrap_or_else(|| panic!("no line for {topic}: {out}"));
        assert!(
            line.contains(&format!(" {n} msgs  {schema} [json]")),
            "{line}"
        );
    }
    assert!(
        out.contains("  hemocosim: created_unix_ns, hemocosim_version, run_id, schema_version"),
        "{out}"
    );
    assert!(out.contains("  run_config: scenario"), "{out}");
    // Step 0's interface state is logged 1 µs after the header; step 49's 490.001 ms after.
    assert!(out.contains("0.000001 – 0.490001"), "{out}");
    assert!(out.contains("complete:       yes"), "{out}");
}

fn csv_rows(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).expect("csv");
    let mut lines = text.lines();
    let header = lines.next().expect("header").split(',').map(String::from);
    let rows = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    (header.collect(), rows)
}

fn f(cell: &str) -> u64 {
    cell.parse::<f64>().expect("a float cell").to_bits()
}

/// `--export-csv`: one file per channel, the fields with their units as columns, and every
/// float equal bit for bit to the typed reader's value.
#[test]
fn export_csv_equals_the_recording_bit_for_bit() {
    let path = tmp_path("csv.mcap");
    let id = RunId::new("csv-run").unwrap();
    record(&path, &id, 40, 1_000_000, &RecorderOptions::default());
    let dir = tmp_path("csv-out");
    let (status, out, err) = hemocosim(&[
        "replay",
        path.to_str().unwrap(),
        "--export-csv",
        dir.to_str().unwrap(),
    ]);
    assert!(status.success(), "{err}");
    assert!(out.contains("40 rows"), "{out}");
    let run = RecordedRun::open(&path).unwrap();

    let (header, rows) = csv_rows(&dir.join("interface.csv"));
    assert_eq!(
        header.join(","),
        "log_time_ns,publish_time_ns,step,time_s,dt_s,q_in_m3_s,p_proximal_pa,p_distal_pa,\
         iteration,flags"
    );
    let states = run.messages::<InterfaceState>().map(|r| r.unwrap());
    assert_eq!(rows.len(), 40);
    for (row, rec) in rows.iter().zip(states) {
        let s = rec.message;
        assert_eq!(row[0], rec.log_time_ns.to_string());
        assert_eq!(row[1], rec.publish_time_ns.to_string());
        assert_eq!(row[2], s.step.to_string());
        let floats = [
            s.time_s,
            s.dt_s,
            s.q_in_m3_s,
            s.p_proximal_pa,
            s.p_distal_pa,
        ];
        for (cell, x) in row[3..8].iter().zip(floats) {
            assert_eq!(f(cell), x.to_bits(), "{cell} vs {x:e}");
        }
        assert_eq!(row[8], s.iteration.to_string());
        assert_eq!(row[9], s.flags.to_string());
    }

    let (header, rows) = csv_rows(&dir.join("response.csv"));
    assert_eq!(
        header.join(","),
        "log_time_ns,publish_time_ns,step,time_s,iteration,flags,p_proximal_pa,dp_pa,\
         ddp_dq_pa_s_m3,p_probe_pa,wss_max_pa,residual"
    );
    let responses: Vec<LesionResponse> = all(&run);
    assert_eq!(rows.len(), responses.len());
    for (row, r) in rows.iter().zip(&responses) {
        let floats = [
            r.time_s,
            r.p_proximal_pa,
            r.dp_pa,
            r.ddp_dq_pa_s_m3,
            r.p_probe_pa,
            r.wss_max_pa,
            r.residual,
        ];
        let cells = [
            &row[3], &row[6], &row[7], &row[8], &row[9], &row[10], &row[11],
        ];
        for (cell, x) in cells.into_iter().zip(floats) {
            assert_eq!(f(cell), x.to_bits(), "{cell} vs {x:e}");
        }
    }

    let (header, rows) = csv_rows(&dir.join("iteration.csv"));
    assert_eq!(
        header[2..].join(","),
        "step,time_s,residual_q,residual_p,omega,iteration,flags"
    );
    for (row, it) in rows.iter().zip(all::<CouplingIteration>(&run)) {
        assert_eq!(f(&row[4]), it.residual_q.to_bits());
        assert_eq!(f(&row[6]), it.omega.to_bits());
    }
    let (header, rows) = csv_rows(&dir.join("timing.csv"));
    assert_eq!(
        header[2..].join(","),
        "step,solve_ns,exchange_ns,iterations,participant"
    );
    assert_eq!(rows[39][3], (1_000 + 17 * 39).to_string());
    assert_eq!(rows[39][6], "local2d");
    let (header, rows) = csv_rows(&dir.join("header.csv"));
    assert_eq!(
        header[2..].join(","),
        "wall_clock_unix_ns,beat,schema_version,pid,participant,run_id"
    );
    assert_eq!(rows.len(), 1);
    assert_eq!(rows[0][6..], ["net1d".to_string(), "csv-run".to_string()]);
}

/// What a subscriber received, per topic, in arrival order.
#[derive(Debug, Default, PartialEq)]
struct Received {
    interface: Vec<InterfaceState>,
    response: Vec<LesionResponse>,
    iteration: Vec<CouplingIteration>,
    timing: Vec<StepTiming>,
}

impl Received {
    fn len(&self) -> usize {
        self.interface.len() + self.response.len() + self.iteration.len() + self.timing.len()
    }

    /// Drains everything that arrived on `link`.
    fn drain<L: Link>(&mut self, link: &mut L) {
        while let Some(m) = link.try_recv::<InterfaceState>().expect("recv") {
            self.interface.push(m);
        }
        while let Some(m) = link.try_recv::<LesionResponse>().expect("recv") {
            self.response.push(m);
        }
        while let Some(m) = link.try_recv::<CouplingIteration>().expect("recv") {
            self.iteration.push(m);
        }
        while let Some(m) = link.try_recv::<StepTiming>().expect("recv") {
            self.timing.push(m);
        }
    }
}

/// A live subscriber as `local` with the replayer as partner: handshakes, then receives until
/// it has `expect` messages (not counting run headers) or 20 s passed. Returns the replayer's
/// header and what arrived.
fn subscribe<B: Backend>(
    backend: B,
    run: Run,
    local: Participant,
    expect: usize,
) -> std::thread::JoinHandle<(RunHeader, Received)> {
    std::thread::spawn(move || {
        let mut link = backend
            .open(&run, local, Participant::Replay)
            .expect("subscriber link");
        let theirs = link.handshake(Duration::from_secs(20)).expect("handshake");
        let mut got = Received::default();
        let deadline = Instant::now() + Duration::from_secs(20);
        while got.len() < expect && Instant::now() < deadline {
            got.drain(&mut link);
            link.wait(Duration::from_millis(20)).expect("wait");
        }
        got.drain(&mut link);
        (theirs, got)
    })
}

/// Republishing delivers every selected message, exactly and in recorded order, to a live
/// `Link` subscriber; the replayer announces itself as `replay`.
fn republish_delivers_every_message_in_order<B: Backend>(backend: B, tag: &str) {
    let run = Run::new(tag);
    let path = tmp_path(&format!("bus-{tag}.mcap"));
    // 30 steps 2 ms apart: per topic well inside every backend's queue depth.
    record(&path, &run.id, 30, 2_000_000, &RecorderOptions::default());
    let recorded = RecordedRun::open(&path).unwrap();
    // Linger until the subscriber has taken everything and left.
    let options = ReplayOptions {
        handshake: Some(Duration::from_secs(20)),
        linger: Duration::from_secs(30),
        ..Default::default()
    };
    let plan = ReplayPlan::new(&recorded, &options).unwrap();
    let sub = subscribe(backend.clone(), run.clone(), Participant::Net1d, 120);
    let mut link = backend
        .open(&run, Participant::Replay, Participant::Net1d)
        .expect("replay link");
    let stop = AtomicBool::new(false);
    let report = replay::replay(&mut link, &plan, &options, &stop).expect("replay");
    let (theirs, got) = sub.join().expect("subscriber");
    link.close().expect("close");

    assert_eq!(theirs.participant, Participant::Replay);
    assert_eq!(theirs.run_id, run.id);
    assert_eq!(
        report.published, 121,
        "30 × 4 messages and the recorded header"
    );
    assert_eq!(report.per_topic, [30, 30, 1, 30, 30, 0, 0]);
    assert_eq!(got.interface, all::<InterfaceState>(&recorded), "{tag}");
    assert_eq!(got.response, all::<LesionResponse>(&recorded), "{tag}");
    assert_eq!(got.iteration, all::<CouplingIteration>(&recorded), "{tag}");
    assert_eq!(got.timing, all::<StepTiming>(&recorded), "{tag}");
    // Bit-exact, not just `==` (which would let -0.0 pass for 0.0).
    for (a, b) in got.interface.iter().zip(all::<InterfaceState>(&recorded)) {
        assert_eq!(a.q_in_m3_s.to_bits(), b.q_in_m3_s.to_bits());
    }
}

#[test]
fn republish_in_process() {
    republish_delivers_every_message_in_order(InProc::default(), "inproc");
}

#[cfg(feature = "iceoryx2")]
#[test]
fn republish_iceoryx2() {
    republish_delivers_every_message_in_order(common::transport::Iox, "iox");
}

#[cfg(feature = "zenoh")]
#[test]
fn republish_zenoh() {
    republish_delivers_every_message_in_order(common::transport::Zen, "zenoh");
}

/// A subscriber whose partner is the recorded participant receives the recorded run header,
/// moved to the replay's run id.
#[test]
fn recorded_headers_carry_the_replay_run_id() {
    let path = tmp_path("headers.mcap");
    let recorded_id = RunId::new("old-run").unwrap();
    record(
        &path,
        &recorded_id,
        3,
        1_000_000,
        &RecorderOptions::default(),
    );
    let recorded = RecordedRun::open(&path).unwrap();
    let options = ReplayOptions {
        topics: vec!["header".into()],
        rate: Rate::Max,
        ..Default::default()
    };
    let plan = ReplayPlan::new(&recorded, &options).unwrap();
    let bus = InProc::default();
    let run = Run::new("hdr");
    // As a live local2d would listen to a replayed net1d.
    let mut sub = bus
        .open(&run, Participant::Local2d, Participant::Net1d)
        .unwrap();
    let mut link = bus
        .open(&run, Participant::Replay, Participant::Local2d)
        .unwrap();
    let report = replay::replay(&mut link, &plan, &options, &AtomicBool::new(false)).unwrap();
    assert_eq!(report.published, 1);
    let h = sub
        .recv::<RunHeader>(Duration::from_secs(5))
        .expect("header");
    let original: Vec<RunHeader> = all(&recorded);
    assert_eq!(h.run_id, run.id);
    assert_eq!(h.participant, Participant::Net1d);
    assert_eq!(h.wall_clock_unix_ns, original[0].wall_clock_unix_ns);
    assert_eq!(h.pid, original[0].pid);
}

/// `topics` / `exclude` globs and the [start, end] window select exactly the messages the
/// construction puts there, and the due offsets count from the start of the window.
#[test]
fn topic_filters_and_time_windows_select_exactly() {
    let path = tmp_path("filters.mcap");
    let id = RunId::new("filters").unwrap();
    let spacing = 10_000_000;
    record(&path, &id, 50, spacing, &RecorderOptions::default());
    let recorded = RecordedRun::open(&path).unwrap();
    let plan = |o: ReplayOptions| ReplayPlan::new(&recorded, &o).unwrap();
    let topics_of = |p: &ReplayPlan| -> Vec<&'static str> {
        p.channels.iter().map(|c| c.topic.name()).collect()
    };

    let p = plan(ReplayOptions {
        topics: vec!["interface".into(), "*/response".into()],
        ..Default::default()
    });
    assert_eq!(topics_of(&p), ["interface", "response"]);
    assert_eq!(p.counts(), [50, 50, 0, 0, 0, 0, 0]);
    let p = plan(ReplayOptions {
        topics: vec!["hemocosim/filters/*".into()],
        exclude: vec!["?esponse".into(), "t*".into()],
        ..Default::default()
    });
    assert_eq!(
        topics_of(&p),
        [
            "interface",
            "header",
            "iteration",
            "heart_load",
            "heart_output"
        ]
    );
    assert_eq!(p.skipped.len(), 2);
    let p = plan(ReplayOptions {
        topics: vec!["nothing-like-it".into()],
        ..Default::default()
    });
    assert!(p.messages.is_empty());

    // Window [0.1, 0.2] s after the header at T0: the interface state of step k is at
    // k·10 ms + 1 µs, so steps 10..=19 (step 20's is at 200.001 ms, past the end).
    let p = plan(ReplayOptions {
        topics: vec!["interface".into()],
        start_s: Some(0.1),
        end_s: Some(0.2),
        ..Default::default()
    });
    let steps: Vec<u64> = p
        .messages
        .iter()
        .map(|m| m.message.get::<InterfaceState>().unwrap().step)
        .collect();
    assert_eq!(steps, (10..20).collect::<Vec<_>>());
    assert_eq!(p.messages[0].offset_ns, 1_000);
    assert_eq!(p.span_ns(), 9 * spacing + 1_000);
    // The same selection by the independent typed reader.
    let expect: Vec<InterfaceState> = recorded
        .messages::<InterfaceState>()
        .map(|r| r.unwrap())
        .filter(|r| (T0 + 100_000_000..=T0 + 200_000_000).contains(&r.log_time_ns))
        .map(|r| r.message)
        .collect();
    let planned: Vec<InterfaceState> = p.messages.iter().filter_map(|m| m.message.get()).collect();
    assert_eq!(planned, expect);

    // Only a start: everything from 0.45 s on, all channels: steps 45..49, four each.
    let p = plan(ReplayOptions {
        start_s: Some(0.45),
        ..Default::default()
    });
    assert_eq!(p.counts(), [5, 5, 0, 5, 5, 0, 0]);

    // Delivered over the bus too.
    let bus = InProc::default();
    let run = Run::new("filt");
    let options = ReplayOptions {
        topics: vec!["interface".into(), "timing".into()],
        start_s: Some(0.1),
        end_s: Some(0.2),
        rate: Rate::Max,
        handshake: Some(Duration::from_secs(10)),
        ..Default::default()
    };
    let p = plan(options.clone());
    let sub = subscribe(bus.clone(), run.clone(), Participant::Net1d, 20);
    let mut link = bus
        .open(&run, Participant::Replay, Participant::Net1d)
        .unwrap();
    replay::replay(&mut link, &p, &options, &AtomicBool::new(false)).unwrap();
    let (_, got) = sub.join().unwrap();
    assert_eq!(got.interface, expect);
    assert_eq!(
        got.timing.iter().map(|t| t.step).collect::<Vec<_>>(),
        (10..20).collect::<Vec<_>>()
    );
    assert!(got.response.is_empty() && got.iteration.is_empty());
}

/// `--rate max` never waits for a due time; `--rate 1` and `--rate 2` take the recorded span
/// (2.000004 s by construction) divided by the rate, at least (messages are never early) and
/// within 5 % more. The machine is shared (2 cores, parallel builds and tests): a thread that the
/// scheduler leaves out for a while (0.49 s once seen) is not a pacing error, so each rate gets up
/// to three tries to meet 5 %; a systematic error fails all three, and the lower bound holds in
/// every try.
#[test]
fn rate_max_never_waits_and_rates_pace_within_5_percent() {
    let path = tmp_path("pace.mcap");
    let id = RunId::new("pace").unwrap();
    record(&path, &id, 201, 10_000_000, &RecorderOptions::default());
    let recorded = RecordedRun::open(&path).unwrap();
    let bus = InProc::default();
    let run = Run::new("pace");
    // Nobody listens: the link accepts and drops every message.
    let mut link = bus
        .open(&run, Participant::Replay, Participant::Net1d)
        .unwrap();
    let stop = AtomicBool::new(false);

    let max = ReplayOptions {
        rate: Rate::Max,
        ..Default::default()
    };
    let plan = ReplayPlan::new(&recorded, &max).unwrap();
    assert_eq!(plan.span_ns(), 2_000_004_000);
    let r = replay::replay(&mut link, &plan, &max, &stop).unwrap();
    assert_eq!(r.published, 805);
    assert_eq!(r.waited, Duration::ZERO);
    println!("rate max: {} messages in {:?}", r.published, r.last_pass);

    for rate in [1.0, 2.0] {
        let o = ReplayOptions {
            rate: Rate::Factor(rate),
            ..Default::default()
        };
        let expected = plan.span_ns() as f64 * 1e-9 / rate;
        let mut tries = Vec::new();
        for _ in 0..3 {
            let r = replay::replay(&mut link, &plan, &o, &stop).unwrap();
            let took = r.last_pass.as_secs_f64();
            println!(
                "rate {rate}: {took:.6} s for {expected:.6} s ({:+.3} %), latest {:?} late",
                (took / expected - 1.0) * 100.0,
                r.max_late
            );
            assert_eq!(r.published, 805);
            assert!(took >= expected, "rate {rate}: {took} s < {expected} s");
            tries.push(took);
            if took <= expected * 1.05 {
                break;
            }
        }
        assert!(
            tries.iter().any(|&t| t <= expected * 1.05),
            "rate {rate}: every try took more than 1.05 × {expected} s: {tries:?}"
        );
    }
}

/// `looping` starts over until the stop flag is raised: the subscriber sees the recorded
/// sequence repeated, in order, and the replay reports the passes and that it was stopped.
#[test]
fn loop_repeats_until_stopped() {
    let path = tmp_path("loop.mcap");
    let id = RunId::new("loop").unwrap();
    record(&path, &id, 10, 5_000_000, &RecorderOptions::default());
    let recorded = RecordedRun::open(&path).unwrap();
    let expect: Vec<InterfaceState> = all(&recorded);
    let options = ReplayOptions {
        topics: vec!["interface".into()],
        looping: true,
        handshake: Some(Duration::from_secs(10)),
        ..Default::default()
    };
    let plan = ReplayPlan::new(&recorded, &options).unwrap();
    let bus = InProc::default();
    let run = Run::new("loop");
    let stop = Arc::new(AtomicBool::new(false));
    let sub = {
        let (bus, run, stop) = (bus.clone(), run.clone(), stop.clone());
        std::thread::spawn(move || {
            let mut link = bus
                .open(&run, Participant::Local2d, Participant::Replay)
                .unwrap();
            link.handshake(Duration::from_secs(10)).unwrap();
            let mut got = Vec::new();
            let deadline = Instant::now() + Duration::from_secs(20);
            while Instant::now() < deadline {
                match link.recv::<InterfaceState>(Duration::from_millis(200)) {
                    Ok(m) => got.push(m),
                    Err(_) if link.partner_status() != PartnerStatus::Alive => break,
                    Err(_) => {}
                }
                if got.len() == 25 {
                    stop.store(true, Ordering::Relaxed);
                }
            }
            got
        })
    };
    let mut link = bus
        .open(&run, Participant::Replay, Participant::Local2d)
        .unwrap();
    let report = replay::replay(&mut link, &plan, &options, &stop).unwrap();
    link.close().unwrap();
    let got = sub.join().unwrap();
    assert!(report.stopped);
    assert!(report.passes >= 3, "{report:?}");
    assert_eq!(got.len() as u64, report.published);
    for (i, m) in got.iter().enumerate() {
        assert_eq!(*m, expect[i % expect.len()], "message {i}");
    }
}

/// `hemocosim replay --loop` runs until Ctrl-C, then closes its link and exits 0.
#[cfg(feature = "iceoryx2")]
#[test]
fn cli_loop_stops_on_ctrl_c() {
    let run = Run::new("cli-loop");
    let path = tmp_path("cli-loop.mcap");
    record(&path, &run.id, 10, 5_000_000, &RecorderOptions::default());
    let (status, out, err) = hemocosim_with(
        &[
            "replay",
            path.to_str().unwrap(),
            "--loop",
            "--transport",
            "iceoryx2",
        ],
        Duration::from_secs(30),
        Some(Duration::from_millis(1500)),
    );
    assert!(status.success(), "{status:?} {err}");
    assert!(out.contains("stopped by Ctrl-C"), "{out}");
    let passes: u64 = out
        .split(" pass(es)")
        .next()
        .and_then(|s| s.rsplit(' ').next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("no pass count in {out}"));
    assert!(passes >= 2, "{out}");
}

/// Offset of the `n`-th chunk record (from 0) of an MCAP file.
fn chunk_offset(bytes: &[u8], n: usize) -> usize {
    let mut pos = 8;
    let mut seen = 0;
    while pos + 9 <= bytes.len() {
        let len = u64::from_le_bytes(bytes[pos + 1..pos + 9].try_into().unwrap()) as usize;
        if bytes[pos] == 0x06 {
            if seen == n {
                return pos;
            }
            seen += 1;
        }
        pos += 9 + len;
    }
    panic!("fewer than {} chunks", n + 1);
}

/// A truncated file (cut at several offsets) and a file with a bit-flipped chunk replay and
/// export exactly the messages before the damage, say where it is, and exit with status 1.
#[test]
fn damaged_files_replay_up_to_the_damage() {
    let path = tmp_path("damaged.mcap");
    let run = Run::new("dmg");
    let small_chunks = RecorderOptions {
        chunk_size: 4096,
        ..Default::default()
    };
    // 10 µs steps: log times strictly increase in file order, so log-time order is file order.
    record(&path, &run.id, 600, 10_000, &small_chunks);
    let bytes = std::fs::read(&path).unwrap();
    let whole = RecordedRun::open(&path).unwrap();
    let max = ReplayOptions {
        rate: Rate::Max,
        ..Default::default()
    };
    let whole_plan = ReplayPlan::new(&whole, &max).unwrap();
    assert_eq!(whole_plan.messages.len(), 2401);

    let flipped_at = chunk_offset(&bytes, 2);
    let mut flipped = bytes.clone();
    // A bit three quarters into the third chunk's record: inside its compressed data, past the
    // chunk header fields.
    let len = u64::from_le_bytes(bytes[flipped_at + 1..flipped_at + 9].try_into().unwrap());
    flipped[flipped_at + 9 + (len as usize) * 3 / 4] ^= 0x10;
    let mut cases: Vec<(String, Vec<u8>)> = [bytes.len() / 3, bytes.len() / 2, bytes.len() * 2 / 3]
        .into_iter()
        .map(|cut| (format!("cut-{cut}"), bytes[..cut].to_vec()))
        .collect();
    cases.push(("flipped".into(), flipped));

    let bus = InProc::default();
    let mut link = bus
        .open(&run, Participant::Replay, Participant::Net1d)
        .unwrap();
    for (name, data) in cases {
        let p = tmp_path(&format!("damaged-{name}.mcap"));
        std::fs::write(&p, &data).unwrap();
        let damaged = RecordedRun::open(&p).expect("a damaged file opens");
        let d = damaged.damage().cloned().expect("damage reported");
        if name == "flipped" {
            assert_eq!(d.offset as usize, flipped_at, "{d}");
        } else {
            assert!(d.offset as usize <= data.len(), "{d}");
        }
        let plan = ReplayPlan::new(&damaged, &max).unwrap();
        assert!(
            d.messages_before > 0 && d.messages_before < 2401,
            "{name}: {d}"
        );
        assert_eq!(plan.messages.len(), d.messages_before, "{name}");
        assert!(
            plan.messages[..] == whole_plan.messages[..plan.messages.len()],
            "{name}: the replayed part is an exact prefix"
        );
        let r = replay::replay(&mut link, &plan, &max, &AtomicBool::new(false)).unwrap();
        assert_eq!(r.published as usize, d.messages_before);

        // --info reports the damage and exits 0.
        let (status, out, err) = hemocosim(&["replay", p.to_str().unwrap(), "--info"]);
        assert!(status.success(), "{name}: {err}");
        assert!(
            out.contains(&format!(
                "damaged:        stopped at byte {} after {} messages",
                d.offset, d.messages_before
            )),
            "{name}: {out}"
        );

        let dir = tmp_path(&format!("damaged-{name}-csv"));
        let (status, _, err) = hemocosim(&[
            "replay",
            p.to_str().unwrap(),
            "--export-csv",
            dir.to_str().unwrap(),
        ]);
        assert_eq!(status.code(), Some(1), "{name}: {err}");
        let rows: usize = ["interface", "response", "header", "iteration", "timing"]
            .iter()
            .map(|t| csv_rows(&dir.join(format!("{t}.csv"))).1.len())
            .sum();
        assert_eq!(rows, d.messages_before, "{name}");

        #[cfg(feature = "iceoryx2")]
        {
            let (status, out, err) = hemocosim(&[
                "replay",
                p.to_str().unwrap(),
                "--rate",
                "max",
                "--transport",
                "iceoryx2",
                "--linger",
                "0",
            ]);
            assert_eq!(status.code(), Some(1), "{name}: {err}");
            assert!(
                out.contains(&format!("replayed {} messages", d.messages_before)),
                "{out}"
            );
            let said = format!(
                "is damaged: replayed only the {} messages before byte {}",
                d.messages_before, d.offset
            );
            assert!(err.contains(&said), "{name}: {err}");
            // One sentence (iceoryx2 may add its own config notice to stderr).
            let errors = err.lines().filter(|l| l.starts_with("error:")).count();
            assert_eq!(errors, 1, "one sentence: {err}");
        }
    }
}

/// A recording of another wire schema version is refused by replay and export with a message
/// naming both versions; `--info` still shows it.
#[test]
fn other_schema_version_is_refused_naming_both() {
    let path = tmp_path("foreign.mcap");
    write_foreign_schema_mcap(&path, Some("foreign"));
    let p = path.to_str().unwrap();
    let dir = tmp_path("foreign-csv");
    for args in [
        vec!["replay", p, "--rate", "max"],
        vec!["replay", p, "--export-csv", dir.to_str().unwrap()],
    ] {
        let (status, _, err) = hemocosim(&args);
        assert_eq!(status.code(), Some(1), "{args:?}");
        let both = format!(
            "wire schema version {}, this build reads version {SCHEMA_VERSION}",
            SCHEMA_VERSION + 1
        );
        assert!(err.contains(&both), "{err}");
    }
    let (status, out, _) = hemocosim(&["replay", p, "--info"]);
    assert!(status.success());
    assert!(
        out.contains(&format!("schema version: {}", SCHEMA_VERSION + 1)),
        "{out}"
    );
}

/// Bad options: one sentence naming the option and the constraint, non-zero exit.
#[test]
fn bad_options_name_the_field() {
    let path = tmp_path("opts.mcap");
    record(
        &path,
        &RunId::new("opts").unwrap(),
        2,
        1_000,
        &RecorderOptions::default(),
    );
    let p = path.to_str().unwrap();
    let (status, _, err) = hemocosim(&["replay", p, "--rate", "0"]);
    assert_eq!(status.code(), Some(2), "{err}");
    assert!(err.contains("rate") && err.contains("> 0"), "{err}");
    let (status, _, err) = hemocosim(&["replay", p, "--start", "2", "--end", "1"]);
    assert_eq!(status.code(), Some(1), "{err}");
    assert!(
        err.contains("replay option end: must not be before start"),
        "{err}"
    );
    let (status, _, err) = hemocosim(&["replay", p, "--subscriber", "nobody"]);
    assert_eq!(status.code(), Some(2), "{err}");
    assert!(err.contains("must be one of net1d"), "{err}");
    let (status, _, err) = hemocosim(&["replay", &format!("{p}.missing"), "--info"]);
    assert_eq!(status.code(), Some(1));
    assert!(err.contains("could not read"), "{err}");
}

/// The command republishes to a live subscriber in another process: with `--wait-subscriber`
/// it handshakes first, so the subscriber gets every message, exactly and in order.
fn cli_republishes_to_a_live_subscriber<B: Backend>(backend: B, run: Run, extra: &[String]) {
    let path = tmp_path(&format!("cli-bus-{}.mcap", run.id));
    record(&path, &run.id, 30, 2_000_000, &RecorderOptions::default());
    let recorded = RecordedRun::open(&path).unwrap();
    let sub = subscribe(backend, run.clone(), Participant::Net1d, 120);
    let mut args: Vec<String> = [
        "replay",
        path.to_str().unwrap(),
        "--rate",
        "max",
        "--wait-subscriber",
        "20",
    ]
    .map(String::from)
    .to_vec();
    args.extend_from_slice(extra);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let (status, out, err) = hemocosim(&args);
    assert!(status.success(), "{args:?}: {err}");
    assert!(out.contains("replayed 121 messages"), "{out}");
    let (theirs, got) = sub.join().expect("subscriber");
    assert_eq!(theirs.participant, Participant::Replay);
    assert_eq!(got.interface, all::<InterfaceState>(&recorded));
    assert_eq!(got.response, all::<LesionResponse>(&recorded));
    assert_eq!(got.iteration, all::<CouplingIteration>(&recorded));
    assert_eq!(got.timing, all::<StepTiming>(&recorded));
}

#[cfg(feature = "iceoryx2")]
#[test]
fn cli_republishes_over_iceoryx2() {
    let extra = ["--transport", "iceoryx2"].map(String::from);
    cli_republishes_to_a_live_subscriber(common::transport::Iox, Run::new("cli-iox"), &extra);
}

#[cfg(feature = "zenoh")]
#[test]
fn cli_republishes_over_zenoh() {
    // The subscriber (net1d) listens on the test's free loopback port; the replay connects.
    let run = Run::new("cli-zen");
    let extra = [
        "--transport".to_string(),
        "zenoh".to_string(),
        "--connect".to_string(),
        format!("tcp/127.0.0.1:{}", run.port),
    ];
    cli_republishes_to_a_live_subscriber(common::transport::Zen, run, &extra);
}
