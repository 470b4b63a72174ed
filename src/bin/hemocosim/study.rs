//! `hemocosim study`: the seed's FFR / iFR / pressure-drop study, one-way 1D → 2D (or two-way
//! through the co-simulation with `--coupled`).

use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use hemocosim::study::output::{summary_table, table1_text};
use hemocosim::study::{run_study, StateResult, Study, StudyEvent};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// Run the FFR / iFR / pressure-drop study: per severity the 1D network `arterial61` at rest and
/// in hyperaemia gives the lesion's inlet flow and outlet pressure, then the pulsatile 2D lesion
/// model runs every rheology and geometry on them (one-way, as in the seed).
///
/// Without STUDY.toml: the seed's 24 cases (40/50/70 % area × Newtonian, power-law,
/// Carreau–Yasuda, Casson × smooth, irregular). Hyperaemia divides the coronary Windkessel
/// resistances by `hyperaemia_factor` (default 4). Each finished run is saved under DIR
/// (`network1d/`, `cases/`); rerunning into the same DIR skips runs whose inputs are unchanged.
/// Writes study.csv, table1.csv and fig5/fig8/fig9/fig10 (.svg, .png) into DIR.
///
/// With --coupled, each case runs instead as a two-way co-simulation (the 2D lesion model
/// replacing the stenosed LAD of `arterial61-coronary-wk`, in this process), at rest and in
/// hyperaemia; saves go to `cases-coupled/`, each run's recording to `coupled/<case>-<state>/`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Study file (TOML): severities, severity_kind, rheologies, geometries,
    /// hyperaemia_factor, [network1d], [lesion2d], [coupled]; every key optional.
    study: Option<PathBuf>,

    /// Run the 2D stage two-way through the co-simulation (sets `coupled.enabled`; settings in
    /// the study file's [coupled], [coupled.run] and [coupled.coupling] tables).
    #[arg(long)]
    coupled: bool,

    /// Output folder (created if missing; holds the saves a rerun resumes from).
    #[arg(long, value_name = "DIR", default_value = "study-out")]
    out: PathBuf,

    /// Cases run at the same time, one per thread (default: the available cores).
    #[arg(long, value_name = "N")]
    jobs: Option<usize>,
}

/// Runs the subcommand.
pub fn run(args: Args) -> Result<()> {
    let mut study = match &args.study {
        Some(p) => Study::load(p).with_context(|| format!("study {}", p.display()))?,
        None => Study::default(),
    };
    if args.coupled {
        study.coupled.enabled = true;
        study.validate().context("study --coupled")?;
    }
    let jobs = match args.jobs {
        Some(0) => anyhow::bail!("--jobs must be at least 1"),
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let bar = ProgressBar::new(0);
    if !std::io::stderr().is_terminal() {
        bar.set_draw_target(ProgressDrawTarget::hidden());
    }
    bar.set_style(
        ProgressStyle::with_template("{prefix:>9} [{bar:30}] {pos}/{len} {msg} ({elapsed})")
            .expect("valid template")
            .progress_chars("=> "),
    );
    let t0 = Instant::now();
    let report = run_study(&study, &args.out, jobs, |ev| match ev {
        StudyEvent::Planned {
            network1d_runs,
            network1d_resumed,
            cases,
            cases_resumed,
        } => {
            tracing::info!(
                "{network1d_runs} 1D runs and {cases} cases to run, {network1d_resumed} 1D runs \
                 and {cases_resumed} cases resumed from {}",
                args.out.display()
            );
            bar.set_length((network1d_runs + cases) as u64);
            bar.set_prefix("study");
        }
        StudyEvent::Network1dDone { id, wall_s } => {
            bar.inc(1);
            bar.set_message(format!("1D {id} {wall_s:.1} s"));
        }
        StudyEvent::CaseDone { id, wall_s } => {
            bar.inc(1);
            bar.set_message(format!("{id} {wall_s:.1} s"));
        }
    })
    .context("study")?;
    bar.finish_and_clear();
    println!("{}", table1_text(&report.table1));
    print!("{}", summary_table(&report.cases));
    let ids: Vec<String> = study.cases()?.iter().map(|c| c.id()).collect();
    let walls: Vec<f64> = report
        .cases
        .iter()
        .zip(&ids)
        .filter(|(_, id)| report.cases_ran.contains(id))
        .map(|(r, _)| r.wall_s)
        .collect();
    let walls_1d: Vec<f64> = report
        .network1d
        .iter()
        .filter(|r| report.network1d_ran.contains(&r.inputs.id()))
        .map(|r| r.wall_s)
        .collect();
    let where_pd = if study.coupled.enabled {
        "two-way co-simulation: P_a, P_d the 1D pressures 1 D before and 6 D past the lesion"
            .to_owned()
    } else {
        format!("P_d {} D past the lesion centre", study.lesion2d.probe_d)
    };
    println!(
        "hyperaemia: coronary Windkessel resistances / {}; severity kind: {}; {where_pd}",
        study.hyperaemia_factor,
        report.cases[0].severity_kind.name(),
    );
    // "<case> (<state>): <figure>" for each 2D run that `show` picks out
    let runs = |show: &dyn Fn(&StateResult) -> Option<String>| -> Vec<String> {
        report
            .records
            .iter()
            .flat_map(|r| {
                [("rest", &r.rest), ("hyperaemia", &r.hyperaemia)]
                    .into_iter()
                    .filter_map(|(name, s)| {
                        show(s).map(|f| format!("{} ({name}): {f}", r.inputs.case.id()))
                    })
            })
            .collect()
    };
    let refined = runs(&|s| {
        (s.steps_per_cycle != study.lesion2d.steps_per_cycle).then(|| s.steps_per_cycle.to_string())
    });
    if !refined.is_empty() {
        println!(
            "2D steps per cycle raised from {} after a divergence: {}",
            study.lesion2d.steps_per_cycle,
            refined.join(", ")
        );
    }
    let partial = runs(&|s| {
        (s.steady_start_fraction < 1.0).then(|| format!("{:.1} %", 100.0 * s.steady_start_fraction))
    });
    if !partial.is_empty() {
        println!(
            "2D runs started from the steady flow at a fraction of the waveform's (no steady flow found at the full flow): {}",
            partial.join(", ")
        );
    }
    println!(
        "time: total {:.1} s on {jobs} threads = 1D stage {:.1} s + 2D stage {:.1} s + outputs {:.1} s",
        t0.elapsed().as_secs_f64(),
        report.wall_1d_s,
        report.wall_2d_s,
        report.wall_output_s,
    );
    println!(
        "      1D runs: {} done ({}), {} resumed; 2D cases: {} done ({}), {} resumed",
        walls_1d.len(),
        spread(&walls_1d),
        report.network1d.len() - walls_1d.len(),
        walls.len(),
        spread(&walls),
        report.cases_resumed.len(),
    );
    let runs: Vec<_> = report
        .records
        .iter()
        .filter(|r| report.cases_ran.contains(&r.inputs.case.id()))
        .flat_map(|r| [&r.rest, &r.hyperaemia])
        .collect();
    if !runs.is_empty() {
        let mut times = hemocosim::study::SolverTimes::default();
        for r in &runs {
            times += r.solver_times_s;
        }
        let dofs: Vec<usize> = runs.iter().map(|r| r.dofs).collect();
        println!(
            "      2D solver, {} runs done: {}–{} dofs, {} Newton iterations, {} factorisations; assembly {:.1} s, numeric LU {:.1} s, solves {:.1} s",
            runs.len(),
            dofs.iter().min().unwrap_or(&0),
            dofs.iter().max().unwrap_or(&0),
            runs.iter().map(|r| r.newton_iterations).sum::<u64>(),
            runs.iter().map(|r| r.factorizations).sum::<u64>(),
            times.assembly,
            times.factor,
            times.solve,
        );
    }
    println!(
        "wrote {} files to {}",
        report.outputs.len(),
        args.out.display()
    );
    Ok(())
}

/// `min / mean / max s each` of job wall times.
fn spread(w: &[f64]) -> String {
    if w.is_empty() {
        return "-".into();
    }
    let min = w.iter().copied().fold(f64::INFINITY, f64::min);
    let max = w.iter().copied().fold(0.0, f64::max);
    let mean = w.iter().sum::<f64>() / w.len() as f64;
    format!("{min:.1} / {mean:.1} / {max:.1} s each")
}
