//! Wall time per cardiac cycle as a multiple of real time (simulated seconds per wall second) for
//! `arterial61` at 100 points per segment with each scheme, and for ADAN56 at openBF's resolution.
//! One core. Local time stepping (the default) runs one full cycle; global stepping, for
//! comparison, runs the first 0.1 s (the rate is the same figure: simulated over wall seconds).
//! First, the budget that local time stepping works with: per vessel the stable step and the
//! point updates per simulated second, n/Δt_v, against N/Δt_min of one global step.
//! The implicit box scheme (`SchemeKind::Box`) at Δt = 1 ms (the default) and 2 ms on both.
//! Run with `cargo bench --bench net1d` (set `NET1D_BENCH_POINTS` to change the arterial61
//! resolution, `NET1D_BENCH_GLOBAL=0` to skip the global-step runs).

use std::time::Instant;

use hemocosim::network1d::{builtin, SchemeKind, Simulation, SolverOptions, VesselId};
use hemocosim::network1d::{StepStats, TimeStepping};

/// User + system CPU time of this process [s] (from /proc, 10 ms resolution): the one-core
/// figure, not inflated when other processes share the core.
fn cpu_time_s() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let rest = s.rsplit(')').next().unwrap_or("");
    let f: Vec<&str> = rest.split_whitespace().collect();
    let tick = |k: usize| f.get(k).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    // fields 14 and 15 (utime, stime) are 12 and 13 after the command name
    (tick(11) + tick(12)) / 100.0
}

fn peak_rss_kb() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// Per-vessel stable steps of a network at rest (initial state) and the update rates.
fn budget(name: &str, points: Option<usize>) {
    let net = builtin::by_name(name).expect("built-in network");
    let mut sim = Simulation::new(
        net,
        &SolverOptions {
            points,
            ..Default::default()
        },
    )
    .expect("options");
    let mut rows: Vec<(String, usize, f64, f64)> = (0..sim.network.vessels.len())
        .map(|v| {
            let id = VesselId(v as u32);
            let g = sim.solver.grid(id);
            let dt = sim.solver.vessel_stable_dt(&sim.network, &sim.state, id);
            (sim.network.vessels[v].name.clone(), g.n, g.profile.dx, dt)
        })
        .collect();
    rows.sort_by(|a, b| a.3.total_cmp(&b.3));
    let dt_min = rows[0].3;
    let dt_max = rows.last().expect("vessels").3;
    let total: usize = rows.iter().map(|r| r.1).sum();
    let global = total as f64 / dt_min;
    // with the solver's choice of step and power-of-two sub-steps
    let dt = sim.solver.stable_dt(&sim.network, &sim.state);
    let net = sim.network.clone();
    let state = sim.state.clone();
    let m = sim.solver.substeps(&net, &state, dt);
    let pow2: f64 = (0..m.len())
        .map(|v| sim.solver.grid(VesselId(v as u32)).n as f64 * m[v] as f64 / dt)
        .sum();
    let ideal: f64 = rows.iter().map(|r| r.1 as f64 / r.3).sum();
    println!("{name}: {total} points, stable steps at rest (CFL 0.9), the 8 smallest:");
    for r in rows.iter().take(8) {
        println!(
            "  {:<28} n {:>4}  dx {:>7.3} mm  dt {:>7.2} us  n/dt {:>9.3e} /s",
            r.0,
            r.1,
            r.2 * 1e3,
            r.3 * 1e6,
            r.1 as f64 / r.3
        );
    }
    println!(
        "  largest dt {:.1} us, step {:.1} us; point updates per simulated second: global {global:.3e}, local (2^k) {pow2:.3e}, local (ideal) {ideal:.3e}; gain {:.1}x",
        dt_max * 1e6,
        dt * 1e6,
        global / pow2
    );
}

fn bench(label: &str, name: &str, opts: SolverOptions, stepping: TimeStepping) {
    let net = builtin::by_name(name).expect("built-in network");
    let mut sim = Simulation::new(net, &opts).expect("options");
    sim.solver.set_time_stepping(stepping);
    let period = sim.period();
    let t_end = match stepping {
        TimeStepping::Local => period,
        TimeStepping::Global => 0.1 * period,
    };
    let mut acc = StepStats::default();
    let start = Instant::now();
    let cpu0 = cpu_time_s();
    let steps = sim.advance_to(t_end, &mut acc).expect("run");
    let wall = start.elapsed().as_secs_f64();
    let cpu = cpu_time_s() - cpu0;
    println!(
        "{label:<40} {:>6} points {:>7} steps  {:>8.3} s per {period:.2} s cycle  = {:>7.3} x real time (CPU {:.3} s per cycle = {:.3} x)",
        sim.solver.total_points(),
        steps,
        wall * period / t_end,
        t_end / wall,
        cpu * period / t_end,
        t_end / cpu
    );
}

fn main() {
    let points: usize = std::env::var("NET1D_BENCH_POINTS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(100);
    let global = std::env::var("NET1D_BENCH_GLOBAL").map_or(true, |v| v != "0");
    budget("arterial61", Some(points));
    budget("adan56", None);
    let opts = |scheme, points, dt| SolverOptions {
        scheme,
        points,
        dt,
        ..Default::default()
    };
    for (scheme, s) in [(SchemeKind::Lcg, "lcg"), (SchemeKind::Muscl, "muscl")] {
        bench(
            &format!("arterial61 {s}, {points}/segment, local"),
            "arterial61",
            opts(scheme, Some(points), None),
            TimeStepping::Local,
        );
        if global {
            bench(
                &format!("arterial61 {s}, {points}/segment, global"),
                "arterial61",
                opts(scheme, Some(points), None),
                TimeStepping::Global,
            );
        }
        bench(
            &format!("adan56 {s}, openBF M, local"),
            "adan56",
            opts(scheme, None, None),
            TimeStepping::Local,
        );
    }
    // the implicit box scheme: its step is set, not limited by the CFL
    for (dt, s) in [(1e-3, "1 ms"), (2e-3, "2 ms")] {
        bench(
            &format!("arterial61 box dt {s}, {points}/segment"),
            "arterial61",
            opts(SchemeKind::Box, Some(points), Some(dt)),
            TimeStepping::Local,
        );
        bench(
            &format!("adan56 box dt {s}, openBF M"),
            "adan56",
            opts(SchemeKind::Box, None, Some(dt)),
            TimeStepping::Local,
        );
    }
    if let Some(kb) = peak_rss_kb() {
        println!("peak resident memory: {:.1} MiB", kb as f64 / 1024.0);
    }
}
