//! Co-simulation overheads (`cargo bench --bench cosim --profile dev`; `-- --cycles N` sets
//! the coupled cycles of the scenario, default 1; `-- --fast` uses the coarse test mesh).
//!
//! Per configuration (in-process threads, iceoryx2 processes, zenoh processes):
//! - wall time of the coupled windows, against the in-process run;
//! - coupling overhead measured inside the run: Σ over windows of the 1D side's exchange time
//!   minus the 2D side's solve time (both from the recorded `StepTiming`s) — the time the
//!   coupling itself costs — as a percentage of the coupled wall time. Unlike the wall-time
//!   difference this does not move with the load other jobs put on the machine;
//! - MCAP recording overhead: the time to record the run's own messages again with the same
//!   recorder settings, as a percentage of the coupled wall time; and the wall time of the
//!   in-process run with recording off, for comparison.
//!
//! Goals from issue #6: both overheads ≤ 5 % of the default scenario's wall time. Each
//! configuration runs twice and the faster run is reported.

use hemocosim::cosim::{run_in_process, Net1dOptions, Scenario, Summary};
use hemocosim::msgs::{
    CouplingIteration, InterfaceState, LesionResponse, Participant, RunHeader, RunId, StepTiming,
};
use hemocosim::record::{Recorded, RecordedRun, Recorder, RecorderOptions};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

/// Σ (1D exchange time − 2D solve time) over the windows of a recording [s].
fn coupling_cost_s(run: &RecordedRun) -> f64 {
    let timings: Vec<StepTiming> = run
        .messages::<StepTiming>()
        .map(|m| m.unwrap().message)
        .collect();
    let mut solve2d = BTreeMap::new();
    for t in timings
        .iter()
        .filter(|t| t.participant == Participant::Local2d)
    {
        solve2d.insert(t.step, t.solve_ns);
    }
    timings
        .iter()
        .filter(|t| t.participant == Participant::Net1d)
        .map(|t| {
            t.exchange_ns
                .saturating_sub(*solve2d.get(&t.step).unwrap_or(&0)) as f64
                * 1e-9
        })
        .sum()
}

/// Time to record every message of `run` again into a scratch file [s].
fn recording_cost_s(run: &RecordedRun, scratch: &Path) -> f64 {
    fn all<M: hemocosim::msgs::Message>(run: &RecordedRun) -> Vec<Recorded<M>> {
        run.messages::<M>().map(|m| m.unwrap()).collect()
    }
    let (a, b, c, d, e) = (
        all::<InterfaceState>(run),
        all::<LesionResponse>(run),
        all::<RunHeader>(run),
        all::<CouplingIteration>(run),
        all::<StepTiming>(run),
    );
    let id = RunId::new("bench-record").unwrap();
    let t = Instant::now();
    let mut rec =
        Recorder::create(scratch, &id, &BTreeMap::new(), &RecorderOptions::default()).unwrap();
    for m in &a {
        rec.record_at(&m.message, m.log_time_ns, m.publish_time_ns)
            .unwrap();
    }
    for m in &b {
        rec.record_at(&m.message, m.log_time_ns, m.publish_time_ns)
            .unwrap();
    }
    for m in &c {
        rec.record_at(&m.message, m.log_time_ns, m.publish_time_ns)
            .unwrap();
    }
    for m in &d {
        rec.record_at(&m.message, m.log_time_ns, m.publish_time_ns)
            .unwrap();
    }
    for m in &e {
        rec.record_at(&m.message, m.log_time_ns, m.publish_time_ns)
            .unwrap();
    }
    rec.finish().unwrap();
    t.elapsed().as_secs_f64()
}

fn scenario(cycles: u32, fast: bool) -> Scenario {
    let mut s = Scenario::default();
    s.run.cycles = cycles;
    if fast {
        s.lesion.cells_per_d = Some(3);
        s.lesion.radial_cells = Some(4);
    }
    s
}

fn id(tag: &str, k: usize) -> String {
    format!("bench-{tag}-{}-{k}", std::process::id())
}

fn in_process(s: &Scenario, record: bool, k: usize) -> (Summary, PathBuf) {
    let dir = std::env::temp_dir().join(format!("hemocosim-bench-cosim-{record}-{k}"));
    let mut o = Net1dOptions::new(&dir);
    o.record = record;
    let tag = if record { "rec" } else { "norec" };
    let sum = run_in_process(s, RunId::new(&id(tag, k)).unwrap(), &o)
        .unwrap()
        .0;
    (sum, dir)
}

fn processes(s: &Scenario, transport: &str, k: usize) -> (Summary, PathBuf) {
    let dir = std::env::temp_dir().join(format!("hemocosim-bench-cosim-{transport}-{k}"));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("scenario-in.toml");
    std::fs::write(&path, s.to_toml()).unwrap();
    let st = Command::new(env!("CARGO_BIN_EXE_hemocosim"))
        .args(["-q", "run", "--state", "rest"])
        .arg(&path)
        .args([
            "--transport",
            transport,
            "--run-id",
            &id(transport, k),
            "--out",
        ])
        .arg(&dir)
        .stdout(std::process::Stdio::null())
        .status()
        .unwrap();
    assert!(st.success());
    (Summary::read(&dir.join("summary.json")).unwrap(), dir)
}

fn best(mut f: impl FnMut(usize) -> (Summary, PathBuf)) -> (Summary, PathBuf) {
    let a = f(0);
    let b = f(1);
    if a.0.coupled_wall_time_s <= b.0.coupled_wall_time_s {
        a
    } else {
        b
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let cycles = args
        .iter()
        .position(|a| a == "--cycles")
        .and_then(|i| args.get(i + 1))
        .map_or(1, |v| v.parse().expect("--cycles N"));
    let fast = args.iter().any(|a| a == "--fast");
    let s = scenario(cycles, fast);
    let pct = |x: f64, r: f64| 100.0 * x / r;
    let (base, base_dir) = best(|k| in_process(&s, true, k));
    let (norec, _) = best(|k| in_process(&s, false, k));
    println!(
        "scenario: default{}, {cycles} coupled cycle(s), {} exchanges",
        if fast { " (coarse mesh)" } else { "" },
        base.exchanges
    );
    println!(
        "{:<26} {:>10} {:>11} {:>14} {:>14}",
        "configuration", "coupled s", "vs in-proc", "coupling cost", "recording cost"
    );
    let scratch = std::env::temp_dir().join("hemocosim-bench-cosim-rerecord.mcap");
    let row = |name: &str, x: &Summary, dir: &Path| {
        let run = RecordedRun::open(dir.join("run.mcap")).unwrap();
        let c = coupling_cost_s(&run);
        let r = recording_cost_s(&run, &scratch);
        println!(
            "{:<26} {:>10.3} {:>10.1}% {:>13.3}% {:>13.3}%   rtt median {:.1} µs, coupling {:.3} s, recording {:.4} s",
            name,
            x.coupled_wall_time_s,
            100.0 * (x.coupled_wall_time_s / base.coupled_wall_time_s - 1.0),
            pct(c, x.coupled_wall_time_s),
            pct(r, x.coupled_wall_time_s),
            x.rtt_median_us,
            c,
            r
        );
    };
    row("in-process threads", &base, &base_dir);
    #[cfg(feature = "iceoryx2")]
    {
        let (x, d) = best(|k| processes(&s, "iceoryx2", k));
        row("iceoryx2 processes", &x, &d);
    }
    #[cfg(feature = "zenoh")]
    {
        let (x, d) = best(|k| processes(&s, "zenoh", k));
        row("zenoh processes", &x, &d);
    }
    println!(
        "in-process without recording: coupled {:.3} s ({:+.1} % against recorded; wall-time \
         differences follow the machine's load)",
        norec.coupled_wall_time_s,
        100.0 * (norec.coupled_wall_time_s / base.coupled_wall_time_s - 1.0)
    );
}
