//! Wall time per cardiac cycle as a multiple of real time (simulated seconds per wall second) for
//! `arterial61` at 100 points per segment with each scheme, and for ADAN56 at openBF's resolution.
//! One core, one cycle each after a warm-up fraction. Run with `cargo bench --bench net1d`
//! (set `NET1D_BENCH_POINTS` to change the arterial61 resolution).

use std::time::Instant;

use hemocosim::network1d::solver::StepStats;
use hemocosim::network1d::{builtin, SchemeKind, Simulation, SolverOptions};

fn peak_rss_kb() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

fn bench(label: &str, name: &str, scheme: SchemeKind, points: Option<usize>) {
    let net = builtin::by_name(name).expect("built-in network");
    let mut sim = Simulation::new(
        net,
        &SolverOptions {
            scheme,
            points,
            ..Default::default()
        },
    )
    .expect("options");
    let period = sim.period();
    let mut acc = StepStats::default();
    let start = Instant::now();
    let steps = sim.advance_to(period, &mut acc).expect("one cycle");
    let wall = start.elapsed().as_secs_f64();
    println!(
        "{label:<34} {:>6} points {:>8} steps  {wall:>9.3} s per {period:.2} s cycle  = {:>7.3} x real time",
        sim.solver.total_points(),
        steps,
        period / wall
    );
}

fn main() {
    let points: usize = std::env::var("NET1D_BENCH_POINTS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(100);
    bench(
        &format!("arterial61 lcg, {points}/segment"),
        "arterial61",
        SchemeKind::Lcg,
        Some(points),
    );
    bench(
        &format!("arterial61 muscl, {points}/segment"),
        "arterial61",
        SchemeKind::Muscl,
        Some(points),
    );
    bench("adan56 lcg, openBF M", "adan56", SchemeKind::Lcg, None);
    bench("adan56 muscl, openBF M", "adan56", SchemeKind::Muscl, None);
    if let Some(kb) = peak_rss_kb() {
        println!("peak resident memory: {:.1} MiB", kb as f64 / 1024.0);
    }
}
