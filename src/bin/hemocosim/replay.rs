//! `hemocosim replay`: print a recording's summary, export it as CSV, or republish it on the bus
//! with the recorded timing (`ros2 bag play`'s habits).

use anyhow::{bail, Context, Result};
use hemocosim::cosim::drive::{DriveOptions, Driven};
use hemocosim::msgs::{Participant, RunId, Topic};
use hemocosim::record::replay::{self, Rate, ReplayOptions, ReplayPlan};
use hemocosim::record::RecordedRun;
use hemocosim::transport::LinkOptions;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// The bus to republish on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Transport {
    /// Shared memory between processes on this host.
    #[cfg(feature = "iceoryx2")]
    Iceoryx2,
    /// Peer-to-peer TCP (loopback by default; see --listen / --connect).
    #[cfg(feature = "zenoh")]
    Zenoh,
}

/// The participant `--drive` runs live.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum DriveSide {
    /// The 2D lesion model.
    Local2d,
    /// The 1D network.
    Net1d,
}

/// Arguments of `hemocosim replay`.
#[derive(Debug, clap::Args)]
#[command(after_long_help = "\
Without --info or --export-csv the recorded channels are republished on the bus: each message on \
its topic hemocosim/<run id>/<topic>, at its recorded log time (counted from the start of the \
window) divided by --rate. The replayer announces itself as participant `replay`; a live \
subscriber opens its link with `replay` as its partner. A damaged or truncated file is replayed \
(or exported) up to the damage, then the command says where it stopped and exits with status 1. \
A file of another wire schema version is refused.")]
pub struct Args {
    /// The recording (one MCAP file of a run). Give it before --topics / --exclude, which take
    /// several values.
    #[arg(value_name = "RUN.mcap")]
    file: PathBuf,

    /// Print the summary: run id, schema version, metadata keys, channels with schemas, message
    /// counts and time ranges, and the damage if any; exits 0 even for a damaged file.
    #[arg(long, conflicts_with_all = ["export_csv", "transport", "looping", "rate"])]
    info: bool,

    /// Write one CSV per selected channel into DIR instead of publishing (`interface.csv`, …;
    /// columns log_time_ns, publish_time_ns, then the message fields with their units).
    #[arg(long, value_name = "DIR", conflicts_with_all = ["transport", "looping", "rate"])]
    export_csv: Option<PathBuf>,

    /// Run this participant live from the partner's recorded messages instead of publishing:
    /// `local2d` is fed the recorded interface states, `net1d` the recorded lesion responses as
    /// the 2D side's answers. Writes DIR/run.mcap and DIR/summary.json with `max_abs_diff`
    /// between the new outputs and the recorded ones (0 for an unchanged solver). Needs --out.
    #[arg(long, value_name = "SIDE", value_enum, requires = "out",
          conflicts_with_all = ["info", "export_csv", "transport", "looping", "rate", "start", "end", "topics", "exclude"])]
    drive: Option<DriveSide>,

    /// Output folder of --drive.
    #[arg(long, value_name = "DIR", requires = "drive")]
    out: Option<PathBuf>,

    /// With --drive: run the live participant with this scenario instead of the recorded one
    /// (a changed model; keep the recorded coupling windows and scheme).
    #[arg(long, value_name = "SCENARIO.toml", requires = "drive")]
    scenario: Option<PathBuf>,

    /// The bus to republish on [default: iceoryx2].
    #[arg(long, value_enum)]
    transport: Option<Transport>,

    /// Speed: a factor on the recorded timing (1 real time, 2 twice as fast) or `max`.
    #[arg(long, value_name = "X|max", default_value = "1")]
    rate: Rate,

    /// Start over after the last message, until Ctrl-C.
    #[arg(long = "loop", id = "looping")]
    looping: bool,

    /// Start of the window [s after the first message of the file].
    #[arg(long, value_name = "T")]
    start: Option<f64>,

    /// End of the window, inclusive [s after the first message of the file].
    #[arg(long, value_name = "T")]
    end: Option<f64>,

    /// Keep only these channels: globs on the topic (`*`, `?`), full name or last part, e.g.
    /// `interface` `'*response'`.
    #[arg(long, value_name = "GLOB", num_args = 1..)]
    topics: Vec<String>,

    /// Drop these channels (same globs), after --topics.
    #[arg(long, value_name = "GLOB", num_args = 1..)]
    exclude: Vec<String>,

    /// Run id to publish under (default: the recorded one).
    #[arg(long, value_name = "ID")]
    run_id: Option<RunId>,

    /// The participant the replay addresses: its wake-up event is notified (iceoryx2), and with
    /// --wait-subscriber its run header is awaited.
    #[arg(long, value_name = "NAME", default_value = "net1d", value_parser = participant)]
    subscriber: Participant,

    /// Wait at most S seconds for the subscriber's run header (a handshake) before the first
    /// message, so that it misses none.
    #[arg(long, value_name = "S")]
    wait_subscriber: Option<f64>,

    /// After the last message, keep the link open up to S seconds (less if the subscriber
    /// leaves) so that subscribers can take the last messages.
    #[arg(long, value_name = "S", default_value = "1")]
    linger: f64,

    /// zenoh: endpoints to listen on (default: listen on the run's loopback port unless the
    /// subscriber is net1d, which listens there itself).
    #[arg(long, value_name = "ENDPOINT")]
    listen: Vec<String>,

    /// zenoh: endpoints to connect to (default: the run's loopback port when the subscriber is
    /// net1d).
    #[arg(long, value_name = "ENDPOINT")]
    connect: Vec<String>,
}

fn participant(s: &str) -> Result<Participant, String> {
    let all = [
        Participant::Net1d,
        Participant::Local2d,
        Participant::Heart,
        Participant::Supervisor,
        Participant::Recorder,
    ];
    all.into_iter().find(|p| p.name() == s).ok_or_else(|| {
        let names: Vec<_> = all.iter().map(|p| p.name()).collect();
        format!("must be one of {}, got {s:?}", names.join(", "))
    })
}

fn options(args: &Args) -> Result<ReplayOptions> {
    let handshake = match args.wait_subscriber {
        None => None,
        Some(s) if s.is_finite() && s > 0.0 => Some(Duration::from_secs_f64(s)),
        Some(s) => bail!("replay option wait-subscriber: must be a time > 0 s, got {s}"),
    };
    if !(args.linger.is_finite() && args.linger >= 0.0) {
        bail!(
            "replay option linger: must be a time >= 0 s, got {}",
            args.linger
        );
    }
    let o = ReplayOptions {
        linger: Duration::from_secs_f64(args.linger.min(1e6)),
        rate: args.rate,
        start_s: args.start,
        end_s: args.end,
        topics: args.topics.clone(),
        exclude: args.exclude.clone(),
        looping: args.looping,
        handshake,
    };
    o.validate()?;
    Ok(o)
}

fn ns_to_s(ns: u64) -> f64 {
    ns as f64 * 1e-9
}

fn print_info(run: &RecordedRun) {
    let info = run.info();
    print!("{info}");
    println!("metadata keys:");
    for (name, keys) in &run.metadata {
        let keys: Vec<_> = keys.keys().map(String::as_str).collect();
        println!("  {name}: {}", keys.join(", "));
    }
    let first = info.time_range_ns.map_or(0, |r| r.0);
    println!("channel time ranges [s after the first message]:");
    for c in &info.channels {
        match c.time_range_ns {
            Some((a, b)) => println!(
                "  {:<40} {:.6} – {:.6}",
                c.topic,
                ns_to_s(a - first),
                ns_to_s(b - first)
            ),
            None => println!("  {:<40} -", c.topic),
        }
    }
}

/// The damage as the one-sentence error of a command that used the readable part.
fn damaged(plan: &ReplayPlan, did: &str) -> Result<()> {
    match &plan.damage {
        None => Ok(()),
        Some(d) => bail!(
            "{} is damaged: {did} only the {} messages before byte {} ({}), the rest is lost",
            plan.path.display(),
            d.messages_before,
            d.offset,
            d.reason
        ),
    }
}

/// `--drive`: prints the comparison; exits non-zero when the drive stopped early.
fn drive(args: &Args, side: DriveSide, out: &std::path::Path) -> Result<()> {
    let scenario = args
        .scenario
        .as_deref()
        .map(hemocosim::cosim::Scenario::load)
        .transpose()?;
    let opts = DriveOptions {
        driven: match side {
            DriveSide::Local2d => Driven::Local2d,
            DriveSide::Net1d => Driven::Net1d,
        },
        out_dir: out.to_path_buf(),
        scenario,
    };
    let r = hemocosim::cosim::drive::drive(&args.file, &opts)?;
    println!(
        "drove {} live: {} messages compared, max_abs_diff {:e}{}",
        r.driven.name(),
        r.compared,
        r.max_abs_diff,
        if r.sequence_mismatches > 0 || r.unmatched > 0 {
            format!(
                " ({} out of sequence, {} beyond the recording)",
                r.sequence_mismatches, r.unmatched
            )
        } else {
            String::new()
        }
    );
    for (field, d) in &r.max_abs_diff_by_field {
        println!("  {field:<36} {:e}", d.max_abs_diff);
    }
    println!(
        "wrote {} and {}",
        r.new_recording.display(),
        out.join("summary.json").display()
    );
    match &r.stopped {
        None => Ok(()),
        Some(why) => bail!(
            "the drive stopped early, after {} compared messages: {why}",
            r.compared
        ),
    }
}

/// Runs the subcommand.
#[cfg_attr(
    not(any(feature = "iceoryx2", feature = "zenoh")),
    allow(unreachable_code, unused_variables)
)]
pub fn run(args: Args) -> Result<()> {
    if args.info {
        let run = RecordedRun::open_any_version(&args.file)?;
        print_info(&run);
        return Ok(());
    }
    if let (Some(side), Some(out)) = (args.drive, &args.out) {
        return drive(&args, side, out);
    }
    let opts = options(&args)?;
    let run = RecordedRun::open(&args.file)?;
    let plan = ReplayPlan::new(&run, &opts)?;
    for (name, why) in &plan.skipped {
        tracing::info!("channel {name}: {why}");
    }
    if let Some(dir) = &args.export_csv {
        let files = replay::export_csv(&run, &plan, dir)?;
        for f in &files {
            println!("{} rows  {}  ({})", f.rows, f.path.display(), f.channel);
        }
        return damaged(&plan, "exported");
    }

    let recorded_id = run.run_id().map(RunId::new).transpose().ok().flatten();
    let Some(run_id) = args.run_id.or(recorded_id) else {
        bail!(
            "{} has no valid run id in its metadata; give one with --run-id",
            args.file.display()
        );
    };
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        ctrlc::set_handler(move || stop.store(true, Ordering::Relaxed))
            .context("installing the Ctrl-C handler")?;
    }
    let link_options = LinkOptions::new(run_id, Participant::Replay, args.subscriber);
    #[allow(unreachable_patterns)]
    let transport = match args.transport {
        Some(t) => t,
        #[cfg(feature = "iceoryx2")]
        None => Transport::Iceoryx2,
        #[cfg(all(feature = "zenoh", not(feature = "iceoryx2")))]
        None => Transport::Zenoh,
        #[cfg(not(any(feature = "zenoh", feature = "iceoryx2")))]
        None => bail!("this build has no transport (features iceoryx2, zenoh)"),
    };
    let report: replay::ReplayReport = match transport {
        #[cfg(feature = "iceoryx2")]
        Transport::Iceoryx2 => {
            let mut link = hemocosim::transport::iceoryx2::Iceoryx2Link::open(link_options)?;
            let r = replay::replay(&mut link, &plan, &opts, &stop);
            hemocosim::transport::Link::close(link)?;
            r?
        }
        #[cfg(feature = "zenoh")]
        Transport::Zenoh => {
            use hemocosim::transport::zenoh::{loopback_port, ZenohLink, ZenohOptions};
            let mut z = ZenohOptions::loopback(&run_id, Participant::Replay);
            let endpoint = format!("tcp/127.0.0.1:{}", loopback_port(&run_id));
            if args.subscriber != Participant::Net1d {
                // Nobody else listens on the run's port: the replay stands in for net1d there.
                z.listen = vec![endpoint];
                z.connect.clear();
            }
            if !args.listen.is_empty() || !args.connect.is_empty() {
                z.listen = args.listen.clone();
                z.connect = args.connect.clone();
            }
            let mut link = ZenohLink::open(link_options, &z)?;
            let r = replay::replay(&mut link, &plan, &opts, &stop);
            hemocosim::transport::Link::close(link)?;
            r?
        }
    };
    let counts: Vec<String> = Topic::ALL
        .iter()
        .zip(report.per_topic)
        .filter(|(_, n)| *n > 0)
        .map(|(t, n)| format!("{} {n}", t.name()))
        .collect();
    println!(
        "replayed {} messages ({}) in {} pass(es) of {:.6} s recorded time at rate {}; \
         last pass {:.6} s, latest message {:.3} ms behind its due time{}",
        report.published,
        if counts.is_empty() {
            "none".to_string()
        } else {
            counts.join(", ")
        },
        report.passes,
        ns_to_s(plan.span_ns()),
        opts.rate,
        report.last_pass.as_secs_f64(),
        report.max_late.as_secs_f64() * 1e3,
        if report.stopped {
            "; stopped by Ctrl-C"
        } else {
            ""
        }
    );
    damaged(&plan, "replayed")
}
