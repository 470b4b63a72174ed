//! The `hemocosim` command line: parse, call the library, print. No physics lives here.

use anyhow::Result;
use clap::{Parser, Subcommand};
use std::process::ExitCode;

mod cosim;
mod ensemble;
mod heart;
mod local2d;
mod net1d;
mod patient;
mod replay;
mod schema;
mod study;

/// Coupled 1D arterial network / 2D lesion model for FFR and iFR of stenosed coronary arteries.
///
/// All quantities are SI inside (m, s, Pa, m³/s); input files say their units in the key names
/// (`radius_mm`, `flow_ml_s`, …) and printed tables use mmHg where clinicians expect it.
#[derive(Debug, Parser)]
#[command(name = "hemocosim", version, about, long_about = None, propagate_version = true)]
struct Cli {
    /// More log output (-v: debug, -vv: trace). RUST_LOG overrides.
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    verbose: u8,

    /// Only errors on stderr.
    #[arg(short, long, global = true, conflicts_with = "verbose")]
    quiet: bool,

    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Print or write the JSON Schemas of the wire messages (for writing your own participant).
    Schema(schema::Args),
    /// Run an ensemble (uncertainty and sensitivity of FFR / iFR) locally or on Slurm.
    Ensemble(ensemble::Args),
    /// Run the lumped heart (elastance ventricle, valves) against a Windkessel to periodic state,
    /// or (--couple RUN_ID) as the heart participant of a coupled run.
    Heart(heart::Args),
    /// Solve the 2D axisymmetric lesion model for one case file and write summary.json.
    Local2d(local2d::Args),
    /// Run the 1D arterial network solver (built-in network or TOML/openBF file).
    Net1d(net1d::Args),
    /// FFR and iFR per lesion of a patient's coronary centerline tree (.vtp or .csv), with a
    /// report.
    Patient(patient::Args),
    /// Replay an MCAP recording on the bus, print its summary (--info) or export it as CSV.
    Replay(replay::Args),
    /// Run the coupled 1D network / 2D lesion co-simulation (two supervised processes, three
    /// with --heart-process).
    Run(cosim::RunArgs),
    /// Run the FFR / iFR / pressure-drop study (severities × rheologies × smooth/irregular).
    Study(study::Args),
}

fn init_logging(verbose: u8, quiet: bool) {
    use tracing_subscriber::EnvFilter;
    let default = match (quiet, verbose) {
        (true, _) => "error",
        (false, 0) => "info",
        (false, 1) => "debug",
        (false, _) => "trace",
    };
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new(default));
    tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_target(false)
        .init();
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Schema(args) => schema::run(args),
        Command::Ensemble(args) => ensemble::run(args),
        Command::Heart(args) => heart::run(args),
        Command::Local2d(args) => local2d::run(args),
        Command::Net1d(args) => net1d::run(args),
        Command::Patient(args) => patient::run(args),
        Command::Replay(args) => replay::run(args),
        Command::Run(args) => cosim::run(args),
        Command::Study(args) => study::run(args),
    }
}

fn main() -> ExitCode {
    // clap exits with status 2 on usage errors by itself.
    let cli = Cli::parse();
    init_logging(cli.verbose, cli.quiet);
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            // One sentence: the chain of causes joined, outermost first.
            eprintln!("error: {err:#}");
            ExitCode::from(1)
        }
    }
}
