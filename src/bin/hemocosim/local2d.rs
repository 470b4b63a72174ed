//! `hemocosim local2d CASE.toml [--out DIR] [--grid-study]`: solve one 2D lesion case and write
//! `summary.json` (plus `solution.vtu`, `wall.csv` and, for waveforms, `series.csv`).

use anyhow::{Context, Result};
use hemocosim::stenosis2d::output;
use hemocosim::stenosis2d::MeshSpec;
use hemocosim::stenosis2d::{grid_study, Case, CaseFile};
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
    /// Grid-convergence study; writes grid_study.csv. Graded layout (the default): the case at
    /// each of `--refinements`, its ΔP, distal pressure and reattachment extrapolated by
    /// Richardson from the three finest, and each resolution's error against that. With
    /// `mesh.level` (the uniform layout): levels 0 up to the case's, the peak velocity per level
    /// against the finest (the seed's Fig. 6).
    #[arg(long)]
    grid_study: bool,
    /// Refinements of the graded study: ≥ 3, increasing, constant ratio.
    #[arg(long, value_delimiter = ',', default_values_t = grid_study::REFINEMENTS)]
    refinements: Vec<f64>,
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
        return match case.input.mesh.level {
            Some(top) => level_study(&case, top, &args.out),
            None => refinement_study(&case, &args.refinements, &args.out),
        };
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

/// `--grid-study` of a graded case: Richardson extrapolation over the refinements.
fn refinement_study(case: &Case, refinements: &[f64], out: &std::path::Path) -> Result<()> {
    let study = grid_study::run(case, refinements)?;
    std::fs::write(out.join("grid_study.csv"), study.csv())?;
    print!(
        "{:>10} {:>8} {:>8} {:>8}",
        "refinement", "cells", "dofs", "wall s"
    );
    for n in &study.names {
        print!(" {:>22}", format!("{n} (err %)"));
    }
    println!();
    for (i, r) in study.resolutions.iter().enumerate() {
        print!(
            "{:>10} {:>8} {:>8} {:>8.2}",
            r.refinement, r.cells, r.dofs, r.wall_time_s
        );
        for k in 0..study.names.len() {
            let v = r.values[k].map_or("none".to_string(), |v| format!("{v:.4}"));
            let e = study
                .error_pct(i, k)
                .map_or(String::new(), |e| format!(" ({e:+.2})"));
            print!(" {:>22}", format!("{v}{e}"));
        }
        println!();
    }
    print!("{:>10} {:>8} {:>8} {:>8}", "limit", "", "", "");
    for e in &study.extrapolated {
        let s = e.map_or("none".to_string(), |e| {
            format!(
                "{:.4} p={:.2}{}",
                e.value,
                e.order,
                if e.observed { "" } else { "*" }
            )
        });
        print!(" {s:>22}");
    }
    println!();
    if study.extrapolated.iter().flatten().any(|e| !e.observed) {
        println!(
            "* the observed order was not trusted: the formal order {} is used",
            grid_study::FORMAL_ORDER
        );
    }
    println!("-> {}", out.join("grid_study.csv").display());
    Ok(())
}

/// `--grid-study` of a uniform-layout case: levels 0 up to `top`, the peak velocity per level.
fn level_study(case: &Case, top: u32, out: &std::path::Path) -> Result<()> {
    let mut rows = Vec::new();
    for level in 0..=top {
        let spec = if level == top {
            case.spec.mesh
        } else {
            MeshSpec::level(level)
        };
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
    std::fs::write(out.join("grid_study.csv"), csv)?;
    Ok(())
}
