//! The co-simulation on the command line: `hemocosim run` (the supervisor) and the
//! `--couple RUN_ID` mode of `hemocosim net1d`, `hemocosim local2d` and `hemocosim heart` (the
//! participants). Parse, one library call (`hemocosim::cosim::process`), print.

use anyhow::{bail, Context, Result};
use hemocosim::checkup::{self, Checkup, State};
use hemocosim::cosim::overrides::Overrides;
use hemocosim::cosim::process::{self, Outcome};
use hemocosim::cosim::{self, InletKind, Net1dOptions, Scenario, SchemeName, TransportKind};
use hemocosim::msgs::{Participant, RunId};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};

/// A transport that connects participant processes.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum ProcessTransport {
    /// Shared memory between processes on one host.
    Iceoryx2,
    /// TCP, TLS or QUIC between processes or hosts.
    Zenoh,
}

impl From<ProcessTransport> for TransportKind {
    fn from(t: ProcessTransport) -> Self {
        match t {
            ProcessTransport::Iceoryx2 => TransportKind::Iceoryx2,
            ProcessTransport::Zenoh => TransportKind::Zenoh,
        }
    }
}

/// Options of a participant started with `--couple` (by `hemocosim run` or by hand).
#[derive(Debug, Clone, clap::Args)]
pub struct CoupleArgs {
    /// Join coupled run RUN_ID (1–32 of [A-Za-z0-9_-]) as this participant; start the other
    /// participant with the same RUN_ID, scenario and transport (see `hemocosim run`). The
    /// scenario then sets the network, lesion and solver options; of the other options only
    /// --out is used (net1d: where run.mcap and summary.json go).
    #[arg(long, value_name = "RUN_ID")]
    pub couple: Option<String>,
    /// Scenario of the coupled run (TOML; default: the built-in default scenario).
    #[arg(long, value_name = "FILE", requires = "couple")]
    pub scenario: Option<PathBuf>,
    /// Transport of the coupled run (overrides the scenario's).
    #[arg(long, value_enum, requires = "couple")]
    pub transport: Option<ProcessTransport>,
    /// zenoh endpoint to listen on, e.g. tcp/0.0.0.0:7447 (repeatable; the 1D side).
    #[arg(long, value_name = "ENDPOINT", requires = "couple")]
    pub zenoh_listen: Vec<String>,
    /// zenoh endpoint of the partner, e.g. tcp/10.0.0.1:7447 (repeatable; the 2D side).
    #[arg(long, value_name = "ENDPOINT", requires = "couple")]
    pub zenoh_connect: Vec<String>,
}

fn stop_flag() -> Arc<AtomicBool> {
    static STOP: OnceLock<Arc<AtomicBool>> = OnceLock::new();
    STOP.get_or_init(|| {
        let flag = Arc::new(AtomicBool::new(false));
        let f = flag.clone();
        // Ctrl-C: finish the current window, finalise the recording, exit non-zero.
        if let Err(e) = ctrlc::set_handler(move || f.store(true, Ordering::Relaxed)) {
            tracing::warn!("cannot install the Ctrl-C handler: {e}");
        }
        flag
    })
    .clone()
}

fn load_scenario(path: Option<&Path>) -> Result<Scenario> {
    Ok(match path {
        Some(p) => Scenario::load(p)?,
        None => Scenario::default(),
    })
}

/// Runs participant `who` of the run `--couple` names, and prints what it did.
fn participant(who: Participant, c: &CoupleArgs, out: &Path) -> Result<()> {
    let id = c.couple.as_deref().unwrap_or_default();
    let run_id = RunId::new(id).map_err(|e| anyhow::anyhow!("--couple {id:?}: {e}"))?;
    let mut s = load_scenario(c.scenario.as_deref())?;
    Overrides {
        transport: c.transport.map(Into::into),
        zenoh_listen: c.zenoh_listen.clone(),
        zenoh_connect: c.zenoh_connect.clone(),
        ..Default::default()
    }
    .apply(&mut s)?;
    s.validate()?;
    if who == Participant::Heart && !s.inlet.process {
        bail!(
            "the scenario's heart is not a participant of its own: set [inlet] kind = \"heart\" \
             and process = true (hemocosim run --inlet heart --heart-process)"
        );
    }
    match process::run_participant_process(who, &s, run_id, out, stop_flag())? {
        Outcome::Net1d(summary) => println!("{}", summary.table()),
        Outcome::Local2d(report) => tracing::info!(
            "local2d: {} exchanges, {} 2D steps, {} restores, {} dofs, longest reattachment {} (outlet {:.1} D past the lesion centre); {} Newton iterations, {} factorisations; assembly {:.1} s, numeric LU {:.1} s, solves {:.1} s",
            report.exchanges,
            report.solver_steps,
            report.restores,
            report.dofs,
            report
                .reattachment_max_d
                .map_or("none".to_string(), |r| format!("{r:.2} D")),
            report.outlet_d,
            report.newton_iterations,
            report.factorizations,
            report.time_assembly_s,
            report.time_factor_s,
            report.time_solve_s
        ),
        Outcome::Heart(report) => tracing::info!(
            "heart: {} loads, {} commits, {} restores",
            report.loads,
            report.commits,
            report.restores
        ),
    }
    Ok(())
}

/// `hemocosim net1d --couple RUN_ID`: the 1D side; writes `out/run.mcap`, `out/summary.json`.
pub fn net1d(c: &CoupleArgs, out: &Path) -> Result<()> {
    participant(Participant::Net1d, c, out)
}

/// `hemocosim local2d --couple RUN_ID`: the 2D side.
pub fn local2d(c: &CoupleArgs) -> Result<()> {
    participant(Participant::Local2d, c, Path::new("."))
}

/// `hemocosim heart --couple RUN_ID`: the heart participant of a run whose scenario has
/// `[inlet] kind = "heart"` and `process = true`.
pub fn heart(c: &CoupleArgs) -> Result<()> {
    if !(c.zenoh_listen.is_empty() && c.zenoh_connect.is_empty()) {
        bail!(
            "--zenoh-listen / --zenoh-connect set the 1D–2D link's endpoints; the heart link \
             uses the loopback default (docs/heart-protocol.md)"
        );
    }
    participant(Participant::Heart, c, Path::new("."))
}

/// Run the coupled 1D network / 2D lesion co-simulation: start `hemocosim net1d --couple` and
/// `hemocosim local2d --couple` as child processes (or two threads with
/// `--transport in-process`), supervise them, and print the results.
///
/// A clinical run: the patient at rest and in hyperaemia, two coupled runs at once. Writes
/// DIR/summary.json (FFR, iFR, resting Pd/Pa, CFR, each index against its cut-off: FFR ≤ 0.80,
/// iFR ≤ 0.89; mean and peak ΔP, Pa, Pd and lesion flow of each state), DIR/waveforms.png (Pa,
/// Pd and flow over the last beat of each state, the wave-free window shaded), and per state
/// DIR/<state>/run.mcap (every message of the run), summary.json (ffr, ifr, dp_mean_pa,
/// exchanges, rtt_median_us, wall_time_s, transport, coupling, …), waveform.csv and
/// scenario.toml (the resolved scenario both participants ran). `--state` runs one of them.
/// The default scenario is arterial61 with a 70 % area lesion in the proximal LAD,
/// Carreau–Yasuda blood, explicit coupling over iceoryx2. With `--inlet heart --heart-process` the heart is a third child,
/// `hemocosim heart --couple`. If a participant dies, the others are stopped and the run
/// fails naming it.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// Scenario file (TOML: [network] [lesion] [coupling] [run] [transport]; every key
    /// optional, see docs/cosim.md).
    scenario: Option<PathBuf>,
    /// Transport between the participants.
    #[arg(long, value_enum)]
    transport: Option<TransportKind>,
    /// Coupling scheme.
    #[arg(long, value_enum)]
    coupling: Option<SchemeName>,
    /// One-way coupling: the 1D network keeps its Young–Tsai lesion and only drives the 2D model.
    #[arg(long)]
    one_way: bool,
    /// The hyperaemic state's coronary microvascular resistances are the resting ones divided
    /// by FACTOR (> 1; about 3–5 at maximal hyperaemia; scenario key
    /// `network.hyperaemia_factor`; default 4).
    #[arg(long, value_name = "FACTOR")]
    hyperaemia: Option<f64>,
    /// Run one state only, into DIR itself (run.mcap, summary.json of the coupled run,
    /// waveform.csv, waveforms.png): `rest` (iFR, resting Pd/Pa) or `hyperaemia` (FFR). Default:
    /// both, at once, into DIR/rest/ and DIR/hyperaemia/, with the clinical DIR/summary.json.
    #[arg(long, value_enum)]
    state: Option<State>,
    /// Coupled cardiac cycles (after the scenario's warm-up cycles).
    #[arg(long)]
    cycles: Option<u32>,
    /// What drives the 1D inlet (overrides the scenario's `[inlet] kind`): `network` (its own
    /// inlet condition) or `heart` (the lumped left ventricle and aortic valve, coupled to the
    /// inlet every 1D step; the cardiac period is the heart's, and summary.json then has
    /// aortic_systolic_mmhg, aortic_diastolic_mmhg, cardiac_output_l_min, stroke_volume_ml
    /// over the last coupled beat).
    #[arg(long, value_enum)]
    inlet: Option<InletKind>,
    /// Heart parameters for `--inlet heart`: a TOML file with `[heart]` and `[inlet]` (the
    /// file of `hemocosim net1d --heart`); replaces the scenario's `[inlet.heart]` and
    /// `[inlet.coupling]`.
    #[arg(long, value_name = "HEART.toml")]
    heart: Option<PathBuf>,
    /// With `--inlet heart`: run the heart as a third participant process (`hemocosim heart
    /// --couple RUN_ID`; with `--transport in-process` a third thread), coupled to the 1D
    /// inlet every 1D step over the bus — the numbers are those of the heart inside the 1D
    /// process, bit for bit (scenario key `[inlet] process = true`; the messages are in
    /// docs/heart-protocol.md).
    #[arg(long)]
    heart_process: bool,
    /// Output folder.
    #[arg(long, value_name = "DIR", default_value = "out/run")]
    out: PathBuf,
    /// Run id (default: `run-<pid>-<time>`; two runs at once need different ids).
    #[arg(long)]
    run_id: Option<String>,
}

/// Runs `hemocosim run`.
pub fn run(args: RunArgs) -> Result<()> {
    let wall = std::time::Instant::now();
    let mut s = load_scenario(args.scenario.as_deref())?;
    Overrides {
        transport: args.transport,
        coupling: args.coupling,
        one_way: args.one_way,
        hyperaemia_factor: args.hyperaemia,
        cycles: args.cycles,
        inlet: args.inlet,
        heart_file: args.heart.clone(),
        heart_process: args.heart_process,
        ..Default::default()
    }
    .apply(&mut s)?;
    s.validate()?;
    let id = args.run_id.clone().unwrap_or_else(|| {
        let t = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_millis() % 100_000_000)
            .unwrap_or(0);
        format!("run-{}-{t}", std::process::id())
    });
    let states: Vec<State> = match args.state {
        Some(st) => vec![st],
        None => State::BOTH.to_vec(),
    };
    // Two states at once need two run ids: `<id>-r` and `<id>-h`.
    let run_id_of = |st: State| -> Result<RunId> {
        let full = match args.state {
            Some(_) => id.clone(),
            None => format!("{id}-{}", &st.name()[..1]),
        };
        RunId::new(&full).map_err(|e| anyhow::anyhow!("--run-id {id:?} (as {full:?}): {e}"))
    };
    for st in &states {
        let run_id = run_id_of(*st)?;
        check_transport(&checkup::state_scenario(&s, *st), &run_id)?;
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let runner = |sc: &Scenario, st: State, dir: &Path| run_one(sc, run_id_of(st)?, dir);
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    if let Some(st) = args.state {
        let summary = runner(&checkup::state_scenario(&s, st), st, &args.out)?;
        let check = Checkup::new(&s, &[(st, &summary)], wall.elapsed().as_secs_f64());
        let png =
            checkup::write_waveforms(&args.out, &[(st, &summary)], &check, |_| args.out.clone())?;
        if s.transport.kind == TransportKind::InProcess {
            println!("{}", summary.table());
        }
        println!("{}", check.table());
        println!("-> {}", args.out.join("summary.json").display());
        println!("-> {}", png.display());
        return Ok(());
    }
    let summaries = checkup::run_states(&s, &states, &args.out, cores, runner)?;
    let runs: Vec<(State, &cosim::Summary)> = states.iter().copied().zip(&summaries).collect();
    let check = Checkup::new(&s, &runs, wall.elapsed().as_secs_f64());
    let path = args.out.join("summary.json");
    check.write(&path)?;
    let png = checkup::write_waveforms(&args.out, &runs, &check, |st| args.out.join(st.name()))?;
    print!("{}", check.table());
    println!("-> {}", path.display());
    println!("-> {}", png.display());
    Ok(())
}

/// Refuses, before anything starts, transport settings a participant could not open with.
fn check_transport(s: &Scenario, run_id: &RunId) -> Result<()> {
    #[cfg(feature = "zenoh")]
    if s.transport.kind == TransportKind::Zenoh {
        // Both participants run here: refuse settings either could not open with, before
        // starting them.
        for who in [Participant::Net1d, Participant::Local2d] {
            cosim::zenoh_options(s, run_id, who)?
                .validate()
                .with_context(|| format!("the scenario's [transport] for {who}"))?;
        }
    }
    if s.inlet.process {
        run_id
            .heart_link()
            .map_err(|e| anyhow::anyhow!("--run-id {:?}: {e}", run_id.as_str()))?;
    }
    Ok(())
}

/// One coupled run of scenario `s` as run `run_id` into `out`: two threads (in-process) or
/// supervised participant processes.
fn run_one(s: &Scenario, run_id: RunId, out: &Path) -> Result<cosim::Summary> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let scenario_path = out.join("scenario.toml");
    std::fs::write(&scenario_path, s.to_toml())
        .with_context(|| format!("cannot write {}", scenario_path.display()))?;
    if s.transport.kind == TransportKind::InProcess {
        let mut opts = Net1dOptions::new(out);
        opts.stop = stop_flag();
        return Ok(cosim::run_in_process(s, run_id, &opts)?.0);
    }
    // The net1d child prints its run's table.
    let exe = std::env::current_exe().context("cannot find the hemocosim executable")?;
    Ok(process::supervise(
        &exe,
        run_id.as_str(),
        &scenario_path,
        out,
        s.inlet.process,
        &stop_flag(),
    )?)
}
