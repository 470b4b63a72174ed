//! Helpers of the co-simulation tests (and of `replay --drive`'s): cheap scenarios, unique run
//! ids, running the `hemocosim` binary with a time-out, reading recordings back.

use super::EXE;
use hemocosim::cosim::drive::{drive, DriveOptions, DriveReport, Driven};
use hemocosim::cosim::{Scenario, SchemeName};
use hemocosim::coupling::AcceleratorKind;
use hemocosim::msgs::{InterfaceState, LesionResponse, Message, RunHeader, SCHEMA_VERSION};
use hemocosim::record::RecordedRun;
use hemocosim::transport::Link;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// A cheap coupled scenario: coarse 2D mesh (3 cells per diameter, 4 radial), 1 ms windows
/// and 2D steps, one warm-up and one coupled cycle of `arterial61` — 1000 windows, 1001
/// exchanges with the closing one.
pub fn fast_scenario() -> Scenario {
    let mut s = Scenario::default();
    s.lesion.cells_per_d = Some(3);
    s.lesion.radial_cells = Some(4);
    s.lesion.dt_s = 1e-3;
    s.coupling.window_s = 1e-3;
    s.run.cycles = 1;
    s.run.warmup_cycles = 1;
    s
}

/// The cheap scenario coupled implicitly: the coarse mesh of [`fast_scenario`], 20 ms windows
/// with two 10 ms 2D steps each (subcycling), IQN-ILS — 50 windows with implicit iterations and
/// checkpoint restores.
pub fn implicit_scenario() -> Scenario {
    let mut s = fast_scenario();
    s.coupling.window_s = 20e-3;
    s.lesion.dt_s = 10e-3;
    s.coupling.scheme = SchemeName::Implicit;
    s.coupling.accelerator = AcceleratorKind::IqnIls {
        omega0: 1.0,
        reuse: 2,
        filter: 1e-10,
    };
    s
}

/// A run id unique to this process and call: `<tag>-<pid>-<counter><nanos>`.
pub fn run_id(tag: &str) -> String {
    use std::sync::atomic::{AtomicU32, Ordering};
    static N: AtomicU32 = AtomicU32::new(0);
    let n = N.fetch_add(1, Ordering::Relaxed);
    let t = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .subsec_nanos()
        % 1_000_000;
    format!("{tag}-{}-{n}{t}", std::process::id())
}

/// Writes scenario `s` into `dir/scenario-in.toml` and returns the path.
pub fn write_scenario(dir: &Path, s: &Scenario) -> PathBuf {
    let p = dir.join("scenario-in.toml");
    std::fs::write(&p, s.to_toml()).unwrap();
    p
}

/// Spawns the binary with `args`, stdout and stderr piped.
pub fn spawn(args: &[&str]) -> Child {
    Command::new(EXE)
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start hemocosim")
}

/// Waits for `child` at most `limit`, killing it (and failing) if it takes longer.
pub fn wait_with_timeout(mut child: Child, limit: Duration) -> Output {
    let start = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            return child.wait_with_output().unwrap();
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let out = child.wait_with_output().unwrap();
            panic!(
                "hemocosim did not finish within {limit:?}\nstdout:\n{}\nstderr:\n{}",
                String::from_utf8_lossy(&out.stdout),
                String::from_utf8_lossy(&out.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Runs the binary with `args` to completion (at most `limit`).
pub fn run(args: &[&str], limit: Duration) -> Output {
    wait_with_timeout(spawn(args), limit)
}

/// Text of an output's stdout and stderr.
pub fn text(out: &Output) -> String {
    format!(
        "stdout:\n{}\nstderr:\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

/// Every message of type `M` in a recording.
pub fn messages<M: Message>(run: &RecordedRun) -> Vec<M> {
    run.messages::<M>().map(|m| m.unwrap().message).collect()
}

/// The interface states and lesion responses of a recording.
pub fn exchanges(path: &Path) -> (Vec<InterfaceState>, Vec<LesionResponse>) {
    let run = RecordedRun::open(path).unwrap();
    (messages(&run), messages(&run))
}

/// `replay --drive` through the library: runs the `driven` side live against the recording
/// `mcap`, with the recorded scenario or `scenario`, writing into `out`.
pub fn drive_from(
    mcap: &Path,
    driven: Driven,
    out: PathBuf,
    scenario: Option<Scenario>,
) -> DriveReport {
    drive(
        mcap,
        &DriveOptions {
            driven,
            out_dir: out,
            scenario,
        },
    )
    .unwrap()
}

/// Children of process `pid` (Linux `/proc`).
pub fn children(pid: u32) -> Vec<u32> {
    std::fs::read_to_string(format!("/proc/{pid}/task/{pid}/children"))
        .unwrap_or_default()
        .split_whitespace()
        .filter_map(|s| s.parse().ok())
        .collect()
}

/// The command line of process `pid`, arguments joined by spaces.
pub fn cmdline(pid: u32) -> String {
    std::fs::read(format!("/proc/{pid}/cmdline"))
        .map(|b| String::from_utf8_lossy(&b).replace('\0', " "))
        .unwrap_or_default()
}

/// Publishes `header` with a foreign schema version (99) on `link` every 20 ms until `child`
/// (a participant waiting for its handshake) exits, at most 60 s; asserts that it refused with
/// exit status 1, naming both versions.
pub fn assert_refuses_schema<L: Link>(link: &mut L, mut header: RunHeader, mut child: Child) {
    header.schema_version = 99;
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "the participant did not refuse"
        );
        link.send(&header).unwrap();
        std::thread::sleep(Duration::from_millis(20));
    }
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(1), "{}", text(&out));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("schema version 99")
            && err.contains(&format!("this build uses {SCHEMA_VERSION}")),
        "{}",
        text(&out)
    );
}
