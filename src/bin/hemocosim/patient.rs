//! `hemocosim patient TREE --out DIR`: FFR and iFR per lesion of a patient's coronary tree.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context, Result};
use hemocosim::clinical::{FFR_CUTOFF, IFR_CUTOFF};
use hemocosim::cosim::Scenario;
use hemocosim::patient::centerline::{parse_csv, Centerline};
use hemocosim::patient::outcome::PatientSummary;
use hemocosim::patient::outputs::write_outputs;
use hemocosim::patient::run::run_patient;
use hemocosim::patient::vtp::parse_vtp;

/// FFR and iFR per lesion of a coronary centerline tree: the tree (VMTK or SimVascular `.vtp`,
/// or a CSV `branch,parent,s,x,y,z,r` in mm) is graded QCA-like, becomes the left coronary
/// tree of the 1D network, and each lesion runs two-way through the co-simulation (the 2D
/// model replacing the lesion's stretch) at rest and in hyperaemia, one after another.
/// Writes lesions.csv, summary.json, tree.png, pressure_<lesion>.png, report.html (one
/// self-contained page) and each run's recording under runs/.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The tree: `.vtp` (VMTK, SimVascular) or `.csv`.
    tree: PathBuf,
    /// Output folder (created if missing).
    #[arg(long, value_name = "DIR", default_value = "patient-out")]
    out: PathBuf,
    /// A scenario file whose [lesion], [coupling], [run] and [sensors] settings every lesion's
    /// runs take (its network, vessel and span are the tree's); default: the default scenario.
    #[arg(long, value_name = "SCENARIO.toml")]
    scenario: Option<PathBuf>,
    /// Hyperaemia: the microvascular resistances are divided by this (> 1).
    #[arg(long, value_name = "F", default_value_t = 4.0)]
    hyperaemia: f64,
}

fn load_tree(path: &Path) -> Result<(Centerline, &'static str)> {
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
    let text =
        || std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()));
    match ext {
        "vtp" => Ok((
            parse_vtp(&text()?).with_context(|| format!("{}", path.display()))?,
            "vtp",
        )),
        "csv" => Ok((
            parse_csv(&text()?).with_context(|| format!("{}", path.display()))?,
            "csv",
        )),
        "in" => bail!(
            "{}: an svOneDSolver model has no centerline radius profile to grade; run it with \
             `hemocosim net1d {}`, or give its centerlines (.vtp or .csv)",
            path.display(),
            path.display()
        ),
        _ => bail!("{}: a tree is a .vtp or a .csv file", path.display()),
    }
}

/// Runs the subcommand.
pub fn run(args: Args) -> Result<()> {
    if !(args.hyperaemia > 1.0 && args.hyperaemia <= 10.0) {
        bail!("--hyperaemia must be in (1, 10], got {}", args.hyperaemia);
    }
    let (tree, format) = load_tree(&args.tree)?;
    let base = match &args.scenario {
        Some(p) => Scenario::load(p).with_context(|| format!("scenario {}", p.display()))?,
        None => Scenario::default(),
    };
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let t0 = Instant::now();
    let run = run_patient(&tree, &base, args.hyperaemia, &args.out, |l| {
        match (l.ffr, &l.error) {
            (Some(f), _) => tracing::info!(
                "{} on {} ({:.1} % DS, {:.1} mm): FFR {f:.3}, iFR {}",
                l.id,
                l.vessel,
                100.0 * l.ds,
                l.length_mm,
                l.ifr.map_or("-".into(), |v| format!("{v:.3}"))
            ),
            (None, e) => tracing::warn!("{} failed: {}", l.id, e.as_deref().unwrap_or("")),
        }
    })?;
    let summary = PatientSummary {
        input: args.tree.display().to_string(),
        format: format.into(),
        branches: tree.branches.len(),
        lesions: run.lesions.clone(),
        settings: run.settings.clone(),
        ffr_cutoff: FFR_CUTOFF,
        ifr_cutoff: IFR_CUTOFF,
        wall_s: t0.elapsed().as_secs_f64(),
    };
    let files = write_outputs(&args.out, &tree, &run, &summary)?;
    println!(
        "{} branches, {} lesions",
        summary.branches,
        summary.lesions.len()
    );
    for l in &summary.lesions {
        let v = |x: Option<f64>| x.map_or("-".to_owned(), |v| format!("{v:.3}"));
        println!(
            "  {} on {}: {:.1} % DS, {:.1} mm at {:.1} mm; FFR {} iFR {}{}",
            l.id,
            l.vessel,
            100.0 * l.ds,
            l.length_mm,
            l.mld_position_mm,
            v(l.ffr),
            v(l.ifr),
            l.error
                .as_ref()
                .map(|e| format!(" ({e})"))
                .unwrap_or_default()
        );
    }
    for f in files {
        println!("wrote {}", f.display());
    }
    let failed: Vec<&str> = summary
        .lesions
        .iter()
        .filter(|l| l.ffr.is_none())
        .map(|l| l.id.as_str())
        .collect();
    if !failed.is_empty() {
        bail!(
            "no FFR for lesion(s) {} (see summary.json)",
            failed.join(" ")
        );
    }
    Ok(())
}
