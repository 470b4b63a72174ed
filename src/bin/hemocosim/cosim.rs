//! The co-simulation on the command line: `hemocosim run` (the supervisor) and the
//! `--couple RUN_ID` mode of `hemocosim net1d`, `hemocosim local2d` and `hemocosim heart` (the
//! participants).

use anyhow::{bail, Context, Result};
use hemocosim::cosim::{
    self, InletKind, Net1dOptions, Scenario, SchemeName, Summary, TransportKind,
};
use hemocosim::msgs::{Participant, RunId};
use hemocosim::transport::{Link, LinkOptions};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::{Duration, Instant};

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
    #[arg(long, value_parser = ["iceoryx2", "zenoh"], requires = "couple")]
    pub transport: Option<String>,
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
    let s = match path {
        Some(p) => Scenario::load(p)?,
        None => Scenario::default(),
    };
    Ok(s)
}

fn participant_scenario(c: &CoupleArgs) -> Result<(RunId, Scenario)> {
    let id = c.couple.as_deref().unwrap_or_default();
    let run_id = RunId::new(id).map_err(|e| anyhow::anyhow!("--couple {id:?}: {e}"))?;
    let mut s = load_scenario(c.scenario.as_deref())?;
    if let Some(t) = &c.transport {
        s.transport.kind = TransportKind::parse(t).expect("clap checked the name");
    }
    if !c.zenoh_listen.is_empty() {
        s.transport.zenoh_listen = c.zenoh_listen.clone();
    }
    if !c.zenoh_connect.is_empty() {
        s.transport.zenoh_connect = c.zenoh_connect.clone();
    }
    s.validate()?;
    Ok((run_id, s))
}

/// Opens a participant's links over one transport (none without the transport features).
#[cfg_attr(not(any(feature = "iceoryx2", feature = "zenoh")), allow(dead_code))]
trait Opener {
    /// The link type.
    type Link: Link;
    /// Opens the link of `options`; `endpoints`: with the scenario's zenoh endpoints (the
    /// 1D–2D link) rather than the loopback default (the heart link).
    fn open(s: &Scenario, options: LinkOptions, endpoints: bool) -> Result<Self::Link>;
}

#[cfg(feature = "iceoryx2")]
struct Iceoryx2;

#[cfg(feature = "iceoryx2")]
impl Opener for Iceoryx2 {
    type Link = hemocosim::transport::iceoryx2::Iceoryx2Link;
    fn open(_: &Scenario, options: LinkOptions, _: bool) -> Result<Self::Link> {
        Ok(hemocosim::transport::iceoryx2::Iceoryx2Link::open(options)?)
    }
}

#[cfg(feature = "zenoh")]
struct Zenoh;

#[cfg(feature = "zenoh")]
impl Opener for Zenoh {
    type Link = hemocosim::transport::zenoh::ZenohLink;
    fn open(s: &Scenario, options: LinkOptions, endpoints: bool) -> Result<Self::Link> {
        let z = if endpoints {
            cosim::zenoh_options(s, &options.run_id, options.local)?
        } else {
            hemocosim::transport::zenoh::ZenohOptions::loopback(&options.run_id, options.local)
        };
        Ok(hemocosim::transport::zenoh::ZenohLink::open(options, &z)?)
    }
}

/// A participant's loop, generic over the transport.
#[cfg_attr(not(any(feature = "iceoryx2", feature = "zenoh")), allow(dead_code))]
trait Role {
    fn run<O: Opener>(self, s: &Scenario, run_id: RunId) -> Result<()>;
}

/// Runs `role` over the scenario's transport.
#[cfg_attr(
    not(any(feature = "iceoryx2", feature = "zenoh")),
    allow(unused_variables)
)]
fn dispatch<R: Role>(role: R, s: &Scenario, run_id: RunId) -> Result<()> {
    match s.transport.kind {
        #[cfg(feature = "iceoryx2")]
        TransportKind::Iceoryx2 => role.run::<Iceoryx2>(s, run_id),
        #[cfg(feature = "zenoh")]
        TransportKind::Zenoh => role.run::<Zenoh>(s, run_id),
        other => bail!(
            "transport {} is not available to a participant process (in-process runs only \
             inside `hemocosim run`; iceoryx2 and zenoh need their cargo features)",
            other.as_str()
        ),
    }
}

struct Net1dRole<'a>(&'a Path);

impl Role for Net1dRole<'_> {
    fn run<O: Opener>(self, s: &Scenario, run_id: RunId) -> Result<()> {
        let mut opts = Net1dOptions::new(self.0);
        opts.stop = stop_flag();
        let link = O::open(s, cosim::link_options(run_id, Participant::Net1d), true)?;
        let heart = match s.inlet.process {
            true => Some(O::open(
                s,
                cosim::heart_link_options(&run_id, Participant::Net1d)?,
                false,
            )?),
            false => None,
        };
        let summary = cosim::run_net1d_with_heart(link, heart, s, &opts).context("net1d")?;
        println!("{}", summary.table());
        Ok(())
    }
}

struct Local2dRole;

impl Role for Local2dRole {
    fn run<O: Opener>(self, s: &Scenario, run_id: RunId) -> Result<()> {
        let link = O::open(s, cosim::link_options(run_id, Participant::Local2d), true)?;
        let report = cosim::run_local2d(link, s, &stop_flag()).context("local2d")?;
        tracing::info!(
            "local2d: {} exchanges, {} 2D steps, {} restores, {} dofs",
            report.exchanges,
            report.solver_steps,
            report.restores,
            report.dofs
        );
        Ok(())
    }
}

struct HeartRole;

impl Role for HeartRole {
    fn run<O: Opener>(self, s: &Scenario, run_id: RunId) -> Result<()> {
        let options = cosim::heart_link_options(&run_id, Participant::Heart)?;
        let link = O::open(s, options, false)?;
        let report = cosim::run_heart(link, s, &stop_flag()).context("heart")?;
        tracing::info!(
            "heart: {} loads, {} commits, {} restores",
            report.loads,
            report.commits,
            report.restores
        );
        Ok(())
    }
}

/// `hemocosim net1d --couple RUN_ID`: the 1D side; writes `out/run.mcap`, `out/summary.json`.
pub fn net1d(c: &CoupleArgs, out: &Path) -> Result<()> {
    let (run_id, s) = participant_scenario(c)?;
    dispatch(Net1dRole(out), &s, run_id)
}

/// `hemocosim local2d --couple RUN_ID`: the 2D side.
pub fn local2d(c: &CoupleArgs) -> Result<()> {
    let (run_id, s) = participant_scenario(c)?;
    dispatch(Local2dRole, &s, run_id)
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
    let (run_id, s) = participant_scenario(c)?;
    if !s.inlet.process {
        bail!(
            "the scenario's heart is not a participant of its own: set [inlet] kind = \"heart\" \
             and process = true (hemocosim run --inlet heart --heart-process)"
        );
    }
    dispatch(HeartRole, &s, run_id)
}

/// Run the coupled 1D network / 2D lesion co-simulation: start `hemocosim net1d --couple` and
/// `hemocosim local2d --couple` as child processes (or two threads with
/// `--transport in-process`), supervise them, and print the results.
///
/// Writes DIR/run.mcap (every message of the run), DIR/summary.json (ffr, ifr, dp_mean_pa,
/// exchanges, rtt_median_us, rtt_p99_us, wall_time_s, transport, coupling, …) and
/// DIR/scenario.toml (the resolved scenario both participants ran). The default scenario is
/// arterial61 with a 70 % area lesion in the proximal LAD, Carreau–Yasuda blood, explicit
/// coupling over iceoryx2. With `--inlet heart --heart-process` the heart is a third child,
/// `hemocosim heart --couple`. If a participant dies, the others are stopped and the run
/// fails naming it.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// Scenario file (TOML: [network] [lesion] [coupling] [run] [transport]; every key
    /// optional, see docs/cosim.md).
    scenario: Option<PathBuf>,
    /// Transport between the participants.
    #[arg(long, value_parser = ["iceoryx2", "zenoh", "in-process"])]
    transport: Option<String>,
    /// Coupling scheme.
    #[arg(long, value_parser = ["explicit", "implicit"])]
    coupling: Option<String>,
    /// One-way coupling: the 1D network keeps its Young–Tsai lesion and only drives the 2D model.
    #[arg(long)]
    one_way: bool,
    /// Hyperaemia: divide the coronary microvascular resistances by FACTOR (> 1; about 3–5 at
    /// maximal hyperaemia), so that `ffr` is a hyperaemic FFR (scenario key
    /// `network.hyperaemia_factor`; default: rest).
    #[arg(long, value_name = "FACTOR")]
    hyperaemia: Option<f64>,
    /// Coupled cardiac cycles (after the scenario's warm-up cycles).
    #[arg(long)]
    cycles: Option<u32>,
    /// What drives the 1D inlet (overrides the scenario's `[inlet] kind`): `network` (its own
    /// inlet condition) or `heart` (the lumped left ventricle and aortic valve, coupled to the
    /// inlet every 1D step; the cardiac period is the heart's, and summary.json then has
    /// aortic_systolic_mmhg, aortic_diastolic_mmhg, cardiac_output_l_min, stroke_volume_ml
    /// over the last coupled beat).
    #[arg(long, value_parser = ["network", "heart"])]
    inlet: Option<String>,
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
    let mut s = load_scenario(args.scenario.as_deref())?;
    if let Some(t) = &args.transport {
        s.transport.kind = TransportKind::parse(t).expect("clap checked the name");
    }
    if let Some(c) = &args.coupling {
        s.coupling.scheme = if c == "implicit" {
            SchemeName::Implicit
        } else {
            SchemeName::Explicit
        };
    }
    if let Some(f) = args.hyperaemia {
        s.network.hyperaemia_factor = Some(f);
    }
    if args.one_way {
        s.coupling.one_way = true;
    }
    if let Some(n) = args.cycles {
        s.run.cycles = n;
    }
    if let Some(i) = &args.inlet {
        s.inlet.kind = if i == "heart" {
            InletKind::Heart
        } else {
            InletKind::Network
        };
    }
    if let Some(p) = &args.heart {
        if s.inlet.kind != InletKind::Heart {
            bail!("--heart needs --inlet heart (or [inlet] kind = \"heart\" in the scenario)");
        }
        let text = std::fs::read_to_string(p)
            .with_context(|| format!("cannot read the heart file {}", p.display()))?;
        let file: hemocosim::heart::HeartInletFile = toml::from_str(&text)
            .map_err(|e| anyhow::anyhow!("{}: {}", p.display(), e.message()))?;
        file.validate()
            .with_context(|| format!("heart file {}", p.display()))?;
        s.inlet.heart = file.heart;
        s.inlet.coupling = file.inlet;
    }
    if args.heart_process {
        if s.inlet.kind != InletKind::Heart {
            bail!(
                "--heart-process needs --inlet heart (or [inlet] kind = \"heart\" in the scenario)"
            );
        }
        s.inlet.process = true;
    }
    s.validate()?;
    let id = args.run_id.clone().unwrap_or_else(|| {
        let t = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_millis() % 100_000_000)
            .unwrap_or(0);
        format!("run-{}-{t}", std::process::id())
    });
    let run_id = RunId::new(&id).map_err(|e| anyhow::anyhow!("--run-id {id:?}: {e}"))?;
    #[cfg(feature = "zenoh")]
    if s.transport.kind == TransportKind::Zenoh {
        // Both participants run here: refuse settings either could not open with, before
        // starting them.
        for who in [Participant::Net1d, Participant::Local2d] {
            cosim::zenoh_options(&s, &run_id, who)?
                .validate()
                .with_context(|| format!("the scenario's [transport] for {who}"))?;
        }
    }
    if s.inlet.process {
        run_id
            .heart_link()
            .map_err(|e| anyhow::anyhow!("--run-id {id:?}: {e}"))?;
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let scenario_path = args.out.join("scenario.toml");
    std::fs::write(&scenario_path, s.to_toml())
        .with_context(|| format!("cannot write {}", scenario_path.display()))?;
    if s.transport.kind == TransportKind::InProcess {
        let mut opts = Net1dOptions::new(&args.out);
        opts.stop = stop_flag();
        let summary = cosim::run_in_process(&s, run_id, &opts)?.0;
        println!("{}", summary.table());
    } else {
        // The net1d child prints the table.
        supervise(&id, &scenario_path, &args.out, s.inlet.process)?;
    }
    println!("-> {}", args.out.join("summary.json").display());
    Ok(())
}

fn describe(status: ExitStatus) -> String {
    use std::os::unix::process::ExitStatusExt;
    match (status.code(), status.signal()) {
        (Some(c), _) => format!("exited with status {c}"),
        (None, Some(9)) => "was killed (signal 9, SIGKILL)".into(),
        (None, Some(sig)) => format!("was killed by signal {sig}"),
        _ => "ended".into(),
    }
}

struct Kid {
    who: Participant,
    child: Child,
    status: Option<ExitStatus>,
}

fn spawn(who: Participant, id: &str, scenario: &Path, out: &Path) -> Result<Kid> {
    let exe = std::env::current_exe().context("cannot find the hemocosim executable")?;
    let mut cmd = Command::new(exe);
    cmd.arg(who.name())
        .arg("--couple")
        .arg(id)
        .arg("--scenario")
        .arg(scenario);
    if who == Participant::Net1d {
        cmd.arg("--out").arg(out);
    }
    let child = cmd
        .spawn()
        .with_context(|| format!("cannot start {}", who.name()))?;
    tracing::info!("started {} (pid {})", who.name(), child.id());
    Ok(Kid {
        who,
        child,
        status: None,
    })
}

/// Starts the participants (net1d, local2d, and the heart when it is a participant of its
/// own) and waits for them. The first one that fails is reported at once (polled every
/// 20 ms); the others get a grace period to notice the loss themselves (net1d then finalises
/// its recording), after which they are killed.
fn supervise(id: &str, scenario: &Path, out: &Path, heart: bool) -> Result<Summary> {
    let stop = stop_flag();
    let mut kids = vec![
        spawn(Participant::Net1d, id, scenario, out)?,
        spawn(Participant::Local2d, id, scenario, out)?,
    ];
    if heart {
        kids.push(spawn(Participant::Heart, id, scenario, out)?);
    }
    let grace = Duration::from_secs(3);
    let mut failed: Option<(Participant, String, Instant)> = None;
    let mut interrupted: Option<Instant> = None;
    loop {
        for k in kids.iter_mut().filter(|k| k.status.is_none()) {
            if let Some(st) = k.child.try_wait()? {
                k.status = Some(st);
                if !st.success() && failed.is_none() {
                    let what = describe(st);
                    eprintln!(
                        "error: the participant {} (pid {}) {what}; stopping the run",
                        k.who,
                        k.child.id()
                    );
                    failed = Some((k.who, what, Instant::now()));
                }
            }
        }
        if kids.iter().all(|k| k.status.is_some()) {
            break;
        }
        if stop.load(Ordering::Relaxed) && interrupted.is_none() {
            interrupted = Some(Instant::now());
        }
        let since = failed.as_ref().map(|f| f.2).or(interrupted);
        if since.is_some_and(|t| t.elapsed() > grace) {
            for k in kids.iter_mut().filter(|k| k.status.is_none()) {
                let _ = k.child.kill();
                k.status = k.child.wait().ok();
                eprintln!("stopped {} (pid {})", k.who, k.child.id());
            }
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    if let Some((who, what, _)) = failed {
        bail!(
            "the participant {who} {what}; the run failed (recording {} holds the steps up to \
             the loss)",
            out.join("run.mcap").display()
        );
    }
    if interrupted.is_some() {
        bail!("interrupted");
    }
    Summary::read(&out.join("summary.json")).map_err(Into::into)
}
