//! hemocosim developer tools: checks and drivers that are not part of the product.
//!
//! `cargo run -p tools -- <command>`; `--help` lists the commands.

use anyhow::{bail, Result};
use clap::{Parser, Subcommand};
use std::path::{Path, PathBuf};

mod fmu;
mod provenance;

/// hemocosim developer tools.
#[derive(Debug, Parser)]
#[command(name = "tools", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Check that every data file shipped in the repository (tests/data, built-in networks) has a
    /// SOURCE.txt (or SOURCE.md) note in its folder or a parent folder: the repository must state
    /// where each reference number comes from.
    DataCheck {
        /// Repository root (default: the workspace root).
        #[arg(long)]
        root: Option<PathBuf>,
    },
    /// Build the 2D lesion model as FMI co-simulation FMUs: target/fmu/Stenosis2D-fmi2.fmu and
    /// target/fmu/Stenosis2D-fmi3.fmu (the library is built in the profile tools runs in).
    Fmu,
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::DataCheck { root } => {
            let root = root.unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join(".."));
            let report = provenance::check(&root)?;
            println!(
                "data provenance: {} data files under {} roots, {} SOURCE notes",
                report.files, report.roots, report.notes
            );
            if !report.missing.is_empty() {
                for m in &report.missing {
                    eprintln!("no SOURCE note for {}", m.display());
                }
                bail!(
                    "{} data files have no SOURCE note in their folder or above",
                    report.missing.len()
                );
            }
            Ok(())
        }
        Command::Fmu => {
            let root = Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("..")
                .canonicalize()?;
            for f in fmu::build(&root, !cfg!(debug_assertions))? {
                println!("wrote {}", f.display());
            }
            Ok(())
        }
    }
}
