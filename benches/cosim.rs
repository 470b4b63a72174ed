//! Co-simulation overheads (`cargo bench --bench cosim --profile dev`; `-- --cycles N` sets
//! the coupled cycles of the scenario, default 1; `-- --fast` uses the coarse test mesh).
//!
//! - coupling overhead: wall time of the coupled windows with the participants as two
//!   processes over iceoryx2 and over zenoh, against the in-process run (two threads, no
//!   serialisation), as a percentage of the in-process time;
//! - MCAP recording overhead: the in-process run with and without recording.
//!
//! Goals from issue #6: both overheads ≤ 5 % of the default scenario's wall time. The machine's
//! load shifts every figure; each configuration runs twice and the faster run is reported.

use hemocosim::cosim::{run_in_process, Net1dOptions, Scenario, Summary};
use hemocosim::msgs::RunId;
use std::process::Command;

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

fn in_process(s: &Scenario, record: bool, k: usize) -> Summary {
    let dir = std::env::temp_dir().join(format!("hemocosim-bench-cosim-{record}-{k}"));
    let mut o = Net1dOptions::new(&dir);
    o.record = record;
    let tag = if record { "rec" } else { "norec" };
    run_in_process(s, RunId::new(&id(tag, k)).unwrap(), &o)
        .unwrap()
        .0
}

fn processes(s: &Scenario, transport: &str, k: usize) -> Summary {
    let dir = std::env::temp_dir().join(format!("hemocosim-bench-cosim-{transport}-{k}"));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("scenario-in.toml");
    std::fs::write(&path, s.to_toml()).unwrap();
    let st = Command::new(env!("CARGO_BIN_EXE_hemocosim"))
        .args(["-q", "run"])
        .arg(&path)
        .args(["--transport", transport, "--run-id", &id(transport, k), "--out"])
        .arg(&dir)
        .stdout(std::process::Stdio::null())
        .status()
        .unwrap();
    assert!(st.success());
    Summary::read(&dir.join("summary.json")).unwrap()
}

fn best(mut f: impl FnMut(usize) -> Summary) -> Summary {
    let a = f(0);
    let b = f(1);
    if a.coupled_wall_time_s <= b.coupled_wall_time_s {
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
    let base = best(|k| in_process(&s, true, k));
    let norec = best(|k| in_process(&s, false, k));
    let pct = |x: f64, r: f64| 100.0 * (x - r) / r;
    println!(
        "scenario: default{}, {cycles} coupled cycle(s), {} exchanges",
        if fast { " (coarse mesh)" } else { "" },
        base.exchanges
    );
    println!(
        "{:<28} {:>12} {:>12} {:>14}",
        "configuration", "coupled s", "total s", "vs in-process"
    );
    let row = |name: &str, x: &Summary, r: &Summary| {
        println!(
            "{:<28} {:>12.3} {:>12.3} {:>13.2}%  (rtt median {:.1} µs)",
            name,
            x.coupled_wall_time_s,
            x.wall_time_s,
            pct(x.coupled_wall_time_s, r.coupled_wall_time_s),
            x.rtt_median_us
        )
    };
    row("in-process, recorded", &base, &base);
    row("in-process, not recorded", &norec, &base);
    #[cfg(feature = "iceoryx2")]
    {
        let x = best(|k| processes(&s, "iceoryx2", k));
        row("iceoryx2 processes", &x, &base);
    }
    #[cfg(feature = "zenoh")]
    {
        let x = best(|k| processes(&s, "zenoh", k));
        row("zenoh processes", &x, &base);
    }
    println!(
        "MCAP recording overhead: {:.2} % of the coupled wall time",
        pct(base.coupled_wall_time_s, norec.coupled_wall_time_s)
    );
}
