//! `hemocosim net1d`: run the 1D arterial network solver on a built-in network or a file.

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context, Result};
use hemocosim::cosim::InletKind;
use hemocosim::network1d::summary::RunSummary;
use hemocosim::network1d::{
    builtin, edit, grid_study, io, Network, SchemeKind, Simulation, SolverOptions, VesselId,
};
use hemocosim::network1d::{Probe, Quantity, RunConfig, Site};
use hemocosim::units::MMHG_PA;

/// Run the 1D arterial network (LCG or MUSCL) for some cardiac cycles and write
/// `DIR/summary.json` and `DIR/probes.csv` (last cycle; SI units).
///
/// NETWORK is a built-in name (arterial61, boileau-single-pulse, boileau-cca, boileau-uta,
/// boileau-aortic-bifurcation, matthys37, adan56) or a file: our TOML format, or an openBF
/// `.yaml` network (its inlet file beside it).
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Built-in network name or path of a network file (.toml, or openBF .yaml).
    #[arg(default_value = "arterial61")]
    network: String,

    /// Scheme: `box` (implicit Preissmann box scheme: its step is --dt-ms, not limited by the
    /// CFL; the default for networks without merging vessels), `lcg` (the seed's, explicit; the
    /// default for networks with merging vessels, which the box scheme cannot eliminate) or
    /// `muscl` (explicit finite volume cross-check).
    #[arg(long, value_parser = ["lcg", "muscl", "box"])]
    scheme: Option<String>,

    /// Time step of the box scheme [ms], > 0 (default 2); the explicit schemes use --cfl.
    #[arg(long)]
    dt_ms: Option<f64>,

    /// Time weight θ of the box scheme, in [0.5, 1] (default 0.5: second order; larger values damp
    /// what the step does not resolve).
    #[arg(long)]
    theta: Option<f64>,

    /// Largest number of cardiac cycles; stops earlier once periodic (see --tolerance-mmhg).
    #[arg(long, default_value_t = 10)]
    cycles: usize,

    /// Periodic-convergence tolerance: largest change of mid-vessel pressure between two
    /// consecutive cycles [mmHg].
    #[arg(long, default_value_t = 0.1)]
    tolerance_mmhg: f64,

    /// Grid points per segment for every vessel (default: each vessel's own, else 100).
    #[arg(long)]
    points: Option<usize>,

    /// Target grid spacing for every vessel [mm] (points = ⌈L/Δx⌉ + 1); ignored with --points.
    #[arg(long)]
    dx_mm: Option<f64>,

    /// Courant number of the time step, in (0, 1].
    #[arg(long, default_value_t = 0.9)]
    cfl: f64,

    /// Samples per cycle written to probes.csv.
    #[arg(long, default_value_t = 200)]
    samples: usize,

    /// Output directory.
    #[arg(long, default_value = "net1d-out")]
    out: PathBuf,

    /// Probe `<vessel>.<inlet|mid|outlet>.<p|q|a|u>` (repeatable); default: all four quantities at
    /// the inlet, middle and outlet of every vessel.
    #[arg(long)]
    probe: Vec<String>,

    /// Severity of every stenosis in the network as `FRACTION,KIND` with KIND `area` or
    /// `diameter`, e.g. `0.7,area` (arterial61's proximal LAD defaults to `0.5,area`).
    #[arg(long, value_name = "FRACTION,KIND")]
    stenosis: Option<String>,

    /// Grid study (the seed's Fig. 3): run at each of these points per segment and print the peak
    /// velocity in the middle of the stenosed vessel with relative differences to the finest.
    #[arg(long, value_delimiter = ',')]
    grid_study: Option<Vec<usize>>,

    /// What drives the network's inlet: `network` (the network's own inlet condition) or
    /// `heart` (the lumped left ventricle and aortic valve, coupled to the inlet each time step;
    /// summary.json then also has the heart's indices: aortic_systolic_mmhg,
    /// aortic_diastolic_mmhg, cardiac_output_l_min, stroke_volume_ml, ...). --cycles counts
    /// beats of the heart's period.
    #[arg(long, value_enum, default_value = "network")]
    inlet: InletKind,

    /// Heart parameters for `--inlet heart`: a TOML file with `[heart]` (as in `hemocosim heart`
    /// scenarios) and `[inlet]` (max_iterations, tolerance_pa, initial_volume); omitted tables
    /// and keys take the documented literature defaults.
    #[arg(long, value_name = "HEART.toml")]
    heart: Option<PathBuf>,

    /// Coupled mode (`--couple RUN_ID`): the scenario's network drives the 2D lesion process.
    #[command(flatten)]
    couple: crate::cosim::CoupleArgs,
}

fn load(name: &str) -> Result<Network> {
    if let Some(net) = builtin::by_name(name) {
        return Ok(net);
    }
    let path = Path::new(name);
    if !path.exists() {
        bail!(
            "`{name}` is neither a built-in network ({}) nor an existing file",
            builtin::NAMES.join(", ")
        );
    }
    io::load(path).with_context(|| format!("loading `{name}`"))
}

fn all_probes(net: &Network) -> Vec<Probe> {
    let mut v = Vec::new();
    for k in 0..net.vessels.len() {
        for site in [Site::Inlet, Site::Mid, Site::Outlet] {
            for quantity in [Quantity::P, Quantity::Q, Quantity::A, Quantity::U] {
                v.push(Probe {
                    vessel: VesselId(k as u32),
                    site,
                    quantity,
                });
            }
        }
    }
    v
}

fn progress(cycles: usize) -> indicatif::ProgressBar {
    if std::io::stderr().is_terminal() {
        let pb = indicatif::ProgressBar::new(cycles as u64);
        pb.set_style(
            indicatif::ProgressStyle::with_template("{bar:30} cycle {pos}/{len} {msg}")
                .expect("static template"),
        );
        pb
    } else {
        indicatif::ProgressBar::hidden()
    }
}

/// Sets the severity and kind of every stenosis of the network (validated again).
fn set_stenosis(net: Network, spec: &str) -> Result<Network> {
    use hemocosim::network1d::vessel::SeverityKind;
    let Some((sev, kind)) = spec.split_once(',') else {
        bail!("--stenosis `{spec}` is not `FRACTION,KIND` (e.g. `0.5,area`)");
    };
    let severity: f64 = sev
        .trim()
        .parse()
        .with_context(|| format!("--stenosis severity `{sev}`"))?;
    let kind = match kind.trim() {
        "area" => SeverityKind::Area,
        "diameter" => SeverityKind::Diameter,
        other => bail!("--stenosis kind `{other}` must be `area` or `diameter`"),
    };
    edit::set_stenosis_severity(net, severity, kind).context("--stenosis")
}

/// Runs the subcommand.
pub fn run(args: Args) -> Result<()> {
    if args.couple.couple.is_some() {
        return crate::cosim::net1d(&args.couple, &args.out);
    }
    let mut net = load(&args.network)?;
    if let Some(s) = &args.stenosis {
        net = set_stenosis(net, s)?;
    }
    let scheme: SchemeKind = match &args.scheme {
        Some(s) => s.parse().map_err(anyhow::Error::msg)?,
        None if net.merging_node().is_some() => {
            tracing::info!(
                "the network has merging vessels: scheme lcg (the box scheme needs a tree)"
            );
            SchemeKind::Lcg
        }
        None => SchemeKind::Box,
    };
    if !(args.tolerance_mmhg.is_finite() && args.tolerance_mmhg > 0.0) {
        bail!("--tolerance-mmhg must be > 0");
    }
    if args.heart.is_some() && args.inlet != InletKind::Heart {
        bail!("--heart needs --inlet heart");
    }
    if args.inlet == InletKind::Heart && args.grid_study.is_some() {
        bail!("--grid-study runs the network's own inlet: drop --inlet heart");
    }
    if let Some(list) = &args.grid_study {
        return grid_study(net, scheme, &args, list);
    }
    let probes = if args.probe.is_empty() {
        all_probes(&net)
    } else {
        args.probe
            .iter()
            .map(|p| Probe::parse(p, &net))
            .collect::<Result<Vec<_>, _>>()
            .map_err(anyhow::Error::msg)?
    };
    let names: Vec<String> = probes.iter().map(|p| p.name(&net)).collect();
    let opts = SolverOptions {
        scheme,
        cfl: args.cfl,
        points: args.points,
        dx: args.dx_mm.map(|d| d * 1e-3),
        dt: args.dt_ms.map(|d| d * 1e-3),
        theta: args.theta,
    };
    if args.inlet == InletKind::Heart {
        return heart_inlet(&args, net, &opts, probes, &names);
    }
    let mut sim = Simulation::new(net, &opts).context("solver options")?;
    let cfg = RunConfig {
        max_cycles: args.cycles,
        tolerance: Some(args.tolerance_mmhg * MMHG_PA),
        samples_per_cycle: args.samples,
        probes,
    };
    let pb = progress(args.cycles);
    let start = Instant::now();
    let report = sim
        .run(&cfg, |cycle, change| {
            pb.set_position(cycle as u64);
            if let Some(c) = change {
                pb.set_message(format!("change {:.4} mmHg", c / MMHG_PA));
                tracing::debug!(cycle, change_mmhg = c / MMHG_PA, "cycle done");
            }
        })
        .context("simulation failed")?;
    pb.finish_and_clear();
    let wall = start.elapsed().as_secs_f64();
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating `{}`", args.out.display()))?;
    let path = args.out.join("summary.json");
    RunSummary::new(&sim, &report, args.tolerance_mmhg, wall)
        .write(&path)
        .with_context(|| format!("writing `{}`", path.display()))?;
    write_probes(
        &args.out.join("probes.csv"),
        &names,
        &report.times,
        &report.samples,
    )?;
    tracing::info!(
        "{}: {} cycles ({}), {:.2} s simulated in {wall:.2} s, converged: {}",
        sim.network.name,
        report.cycles_run,
        scheme.name(),
        sim.state.t,
        report.converged
    );
    Ok(())
}

/// `--inlet heart`: the heart drives the network's inlet (`hemocosim::heart::HeartInlet`).
fn heart_inlet(
    args: &Args,
    net: Network,
    opts: &SolverOptions,
    probes: Vec<Probe>,
    names: &[String],
) -> Result<()> {
    use hemocosim::heart::{
        run_heart_driven, HeartDrivenConfig, HeartDrivenSummary, HeartInlet, HeartInletFile,
    };
    let file = match &args.heart {
        Some(p) => HeartInletFile::load(p)?,
        None => HeartInletFile::default(),
    };
    let mut heart = HeartInlet::new(file.heart, file.inlet)?;
    let mut sim = Simulation::new(net, opts).context("solver options")?;
    let cfg = HeartDrivenConfig {
        max_beats: args.cycles,
        tolerance: Some(args.tolerance_mmhg * MMHG_PA),
        samples_per_beat: args.samples,
        probes,
    };
    let pb = progress(args.cycles);
    let start = Instant::now();
    let report = run_heart_driven(&mut sim, &mut heart, &cfg, |beat, b| {
        pb.set_position(beat as u64);
        pb.set_message(format!(
            "aortic {:.1}/{:.1} mmHg",
            b.indices.p_sys / MMHG_PA,
            b.indices.p_dia / MMHG_PA
        ));
    })
    .context("heart-driven simulation failed")?;
    pb.finish_and_clear();
    let wall = start.elapsed().as_secs_f64();
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating `{}`", args.out.display()))?;
    let path = args.out.join("summary.json");
    HeartDrivenSummary::new(&sim, &report, file.heart.period, args.tolerance_mmhg, wall)
        .write(&path)
        .with_context(|| format!("writing `{}`", path.display()))?;
    write_probes(
        &args.out.join("probes.csv"),
        names,
        &report.times,
        &report.samples,
    )?;
    tracing::info!(
        "{} driven by the heart: {} beats, aortic {:.1}/{:.1} mmHg, stroke volume {:.1} mL",
        sim.network.name,
        report.beats.len(),
        report.summary.aortic_systolic_mmhg,
        report.summary.aortic_diastolic_mmhg,
        report.summary.stroke_volume_ml
    );
    Ok(())
}

/// `--grid-study`: the peak velocity at the middle of the stenosed vessel per resolution.
fn grid_study(net: Network, scheme: SchemeKind, args: &Args, list: &[usize]) -> Result<()> {
    let opts = SolverOptions {
        scheme,
        cfl: args.cfl,
        points: None,
        dx: None,
        dt: args.dt_ms.map(|d| d * 1e-3),
        theta: args.theta,
    };
    let cfg = RunConfig {
        max_cycles: args.cycles,
        tolerance: Some(args.tolerance_mmhg * MMHG_PA),
        samples_per_cycle: args.samples,
        probes: vec![],
    };
    let study = grid_study::run(&net, &opts, &cfg, list)?;
    println!(
        "grid study: peak velocity at the middle of `{}` ({})",
        net.vessels[study.vessel.0 as usize].name,
        scheme.name()
    );
    println!(
        "{:>8} {:>14} {:>14}",
        "points", "peak u [m/s]", "vs finest [%]"
    );
    for r in &study.runs {
        println!(
            "{:>8} {:>14.5} {:>14.3}",
            r.points,
            r.peak_u,
            study.percent_from_finest(r)
        );
    }
    Ok(())
}

/// Writes `probes.csv`: a `time_s` column, then one column per probe (SI).
fn write_probes(path: &Path, names: &[String], times: &[f64], samples: &[Vec<f64>]) -> Result<()> {
    let mut w = std::io::BufWriter::new(
        std::fs::File::create(path).with_context(|| format!("creating `{}`", path.display()))?,
    );
    write!(w, "time_s")?;
    for n in names {
        write!(w, ",{n}")?;
    }
    writeln!(w)?;
    for (k, t) in times.iter().enumerate() {
        write!(w, "{t:.9e}")?;
        for col in samples {
            write!(w, ",{:.9e}", col[k])?;
        }
        writeln!(w)?;
    }
    w.flush()?;
    Ok(())
}
