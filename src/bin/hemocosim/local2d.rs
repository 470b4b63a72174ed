//! `hemocosim local2d CASE.toml [--out DIR] [--grid-study]`: solve one 2D lesion case and write
//! `summary.json` (plus `solution.vtu`, `wall.csv` and, for waveforms, `series.csv`).

use anyhow::{Context, Result};
use hemocosim::stenosis2d::output;
use hemocosim::stenosis2d::CaseFile;
use hemocosim::stenosis2d::MeshSpec;
use std::path::PathBuf;

/// Arguments of `hemocosim local2d`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The case file (TOML; sections [vessel] [lesion] [blood] [flow] [mesh] [solver] [output],
    /// every key optional with documented defaults).
    #[arg(required_unless_present = "couple", conflicts_with = "couple")]
    case: Option<PathBuf>,
    /// Output folder (created if missing).
    #[arg(long, value_name = "DIR", default_value = "local2d-out")]
    out: PathBuf,
    /// Solve the case at mesh levels 0 up to the case's level and print the peak velocity per
    /// level with its difference to the finest (the seed's Fig. 6); writes grid_study.csv.
    #[arg(long)]
    grid_study: bool,
    /// Coupled mode (`--couple RUN_ID`): answer the 1D network process of that run.
    #[command(flatten)]
    couple: crate::cosim::CoupleArgs,
}

/// Runs the subcommand.
pub fn run(args: Args) -> Result<()> {
    let Some(case_path) = args.case else {
        return crate::cosim::local2d(&args.couple);
    };
    let case =
        CaseFile::load(&case_path).with_context(|| format!("case {}", case_path.display()))?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    if args.grid_study {
        let top = case.input.mesh.level;
        let mut rows = Vec::new();
        for level in 0..=top {
            let mut spec = MeshSpec::level(level);
            if level == top {
                spec = case.spec.mesh;
            }
            tracing::info!("grid study: level {level}");
            let r = case.run_at(&spec)?;
            rows.push((
                level,
                r.summary.cells,
                r.summary.dofs,
                r.summary.u_max_m_s,
                r.summary.dp_pa,
                r.summary.wall_time_s,
            ));
        }
        let finest = rows.last().map_or(1.0, |r| r.3);
        let mut csv =
            String::from("level,cells,dofs,v_peak_m_s,error_vs_finest_pct,dp_pa,wall_time_s\n");
        println!(
            "{:>5} {:>8} {:>8} {:>12} {:>10} {:>10}",
            "level", "cells", "dofs", "V_peak m/s", "error %", "dp Pa"
        );
        for (l, c, d, v, dp, w) in &rows {
            let e = 100.0 * (v - finest) / finest;
            println!("{l:>5} {c:>8} {d:>8} {v:>12.5} {e:>10.3} {dp:>10.3}");
            csv.push_str(&format!("{l},{c},{d},{v},{e},{dp},{w}\n"));
        }
        std::fs::write(args.out.join("grid_study.csv"), csv)?;
        return Ok(());
    }
    let r = case.run()?;
    output::write_summary(&args.out.join("summary.json"), &r.summary)?;
    output::write_wall(&args.out.join("wall.csv"), &r.model, &r.state.x)?;
    if !r.series.is_empty() {
        output::write_series(&args.out.join("series.csv"), &r.series)?;
    }
    if case.input.output.vtk {
        output::write_vtu(&args.out.join("solution.vtu"), &r.model, &r.state.x)?;
    }
    let s = &r.summary;
    println!(
        "dp = {:.3} Pa ({:.3} mmHg), wss_max = {:.3} Pa, reattachment z/D = {}, {} cells, {} dofs, {:.2} s -> {}",
        s.dp_pa,
        hemocosim::units::pa_to_mmhg(s.dp_pa),
        s.wss_max_pa,
        s.reattachment_z_over_d.map_or("none".to_string(), |z| format!("{z:.3}")),
        s.cells,
        s.dofs,
        s.wall_time_s,
        args.out.join("summary.json").display()
    );
    Ok(())
}
