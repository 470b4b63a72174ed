//! `hemocosim ensemble`: uncertainty and sensitivity of FFR / iFR over model inputs with
//! distributions or a virtual cohort; locally on a pool of threads, or on Slurm.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context, Result};
use hemocosim::study::ensemble::slurm::{self, SlurmOptions};
use hemocosim::study::ensemble::{
    collect, run_pool, Collected, Ensemble, Plan, Progress, TaskRecord,
};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// Run an ensemble: each sample one case of the study pipeline (1D network at rest and in
/// hyperaemia, pulsatile 2D lesion on each), its inputs drawn from distributions (scrambled
/// Sobol, Latin hypercube, or the Saltelli design for Sobol indices) or read from a cohort
/// table. Writes DIR/ensemble.json (the plan), DIR/tasks/<id>.json (one result per task; a
/// rerun resumes), samples.csv, summary.json, sobol.png, ffr_distribution.png and
/// ifr_distribution.png. Exits non-zero when a task failed, after writing what finished.
///
/// `hemocosim ensemble submit … --slurm` runs the same tasks as a Slurm array job;
/// `hemocosim ensemble task` runs tasks by index; `hemocosim ensemble collect` merges.
#[derive(Debug, clap::Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct Args {
    #[command(subcommand)]
    command: Option<Sub>,

    /// Ensemble file (TOML; see docs/ensembles.md).
    #[arg(required = true)]
    ensemble: Option<PathBuf>,

    /// Output folder (created if missing; holds the plan and the results a rerun resumes).
    #[arg(long, value_name = "DIR", default_value = "ensemble-out")]
    out: PathBuf,

    /// Tasks run at the same time, one per thread (default: the available cores).
    #[arg(long, value_name = "N")]
    jobs: Option<usize>,
}

#[derive(Debug, clap::Subcommand)]
enum Sub {
    /// Plan the ensemble into DIR and submit its unfinished tasks to Slurm: one array job
    /// (throttled to --max-running elements at once) and a collect job after it.
    Submit(SubmitArgs),
    /// Run tasks of the ensemble planned in DIR: task ID, or with --count C the tasks ID·C to
    /// ID·C + C − 1 (finished ones are skipped). ID defaults to $SLURM_ARRAY_TASK_ID, then
    /// $HQ_TASK_ID. Exits non-zero if one failed.
    Task(TaskArgs),
    /// Merge the results in DIR into samples.csv, summary.json and the figures; list failed
    /// and missing tasks (exit status 3 when there are some); --resubmit --slurm submits only
    /// those.
    Collect(CollectArgs),
}

#[derive(Debug, clap::Args)]
struct SlurmArgs {
    /// At most this many array elements run at once (the `%M` of `--array`).
    #[arg(long, value_name = "M", default_value_t = 16)]
    max_running: usize,
    /// Tasks per array element (default: the fewest that keep the array below Slurm's
    /// MaxArraySize of 1001).
    #[arg(long, value_name = "C")]
    tasks_per_element: Option<usize>,
    /// `--partition` of both jobs.
    #[arg(long)]
    partition: Option<String>,
    /// `--time` limit of each array element (e.g. 00:30:00).
    #[arg(long)]
    time: Option<String>,
    /// A further sbatch argument for both jobs (repeatable), e.g. --sbatch-arg=--account=cardio.
    #[arg(long = "sbatch-arg", value_name = "ARG", allow_hyphen_values = true)]
    sbatch_args: Vec<String>,
    /// Write the job scripts and print the sbatch commands; submit nothing.
    #[arg(long)]
    dry_run: bool,
}

impl SlurmArgs {
    fn options(&self) -> SlurmOptions {
        SlurmOptions {
            max_running: self.max_running,
            tasks_per_element: self.tasks_per_element,
            partition: self.partition.clone(),
            time: self.time.clone(),
            extra: self.sbatch_args.clone(),
            dry_run: self.dry_run,
        }
    }
}

#[derive(Debug, clap::Args)]
struct SubmitArgs {
    /// Ensemble file (TOML).
    ensemble: PathBuf,
    /// Output folder on a file system every node sees.
    #[arg(long, value_name = "DIR", default_value = "ensemble-out")]
    out: PathBuf,
    /// Submit to Slurm (the one scheduler supported; see docs/ensembles.md for HyperQueue).
    #[arg(long, required = true)]
    slurm: bool,
    #[command(flatten)]
    slurm_args: SlurmArgs,
}

#[derive(Debug, clap::Args)]
struct TaskArgs {
    /// The ensemble's output folder (holding ensemble.json).
    dir: PathBuf,
    /// Task index (or array element with --count).
    id: Option<String>,
    /// Tasks per index.
    #[arg(long, value_name = "C", default_value_t = 1)]
    count: usize,
}

#[derive(Debug, clap::Args)]
struct CollectArgs {
    /// The ensemble's output folder.
    dir: PathBuf,
    /// Submit the failed and missing tasks again.
    #[arg(long, requires = "slurm")]
    resubmit: bool,
    /// Resubmit to Slurm.
    #[arg(long, requires = "resubmit")]
    slurm: bool,
    #[command(flatten)]
    slurm_args: SlurmArgs,
}

/// Runs the subcommand.
pub fn run(args: Args) -> Result<()> {
    match args.command {
        Some(Sub::Submit(a)) => submit(a),
        Some(Sub::Task(a)) => task(a),
        Some(Sub::Collect(a)) => collect_cmd(a),
        None => {
            let file = args.ensemble.expect("clap requires the ensemble file");
            local(&file, &args.out, args.jobs)
        }
    }
}

fn plan_into(file: &Path, dir: &Path) -> Result<Plan> {
    let e = Ensemble::load(file).with_context(|| format!("ensemble {}", file.display()))?;
    let plan = Plan::new(&e).with_context(|| format!("ensemble {}", file.display()))?;
    plan.save_or_resume(dir)?;
    Ok(plan)
}

fn local(file: &Path, dir: &Path, jobs: Option<usize>) -> Result<()> {
    let jobs = match jobs {
        Some(0) => bail!("--jobs must be at least 1"),
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let plan = plan_into(file, dir)?;
    let progress = Progress::read(dir, &plan);
    let todo = progress.unfinished();
    tracing::info!(
        "{} tasks: {} to run, {} resumed from {}",
        plan.tasks.len(),
        todo.len(),
        plan.tasks.len() - todo.len(),
        dir.display()
    );
    let bar = ProgressBar::new(todo.len() as u64);
    if !std::io::stderr().is_terminal() {
        bar.set_draw_target(ProgressDrawTarget::hidden());
    }
    bar.set_style(
        ProgressStyle::with_template("tasks [{bar:30}] {pos}/{len} {msg} ({elapsed}, eta {eta})")
            .expect("valid template")
            .progress_chars("=> "),
    );
    let t0 = Instant::now();
    run_pool(dir, &plan, &todo, jobs, |rec| {
        bar.inc(1);
        report_task(&bar, rec);
    })?;
    bar.finish_and_clear();
    tracing::info!(
        "tasks: {:.1} s wall on {jobs} jobs",
        t0.elapsed().as_secs_f64()
    );
    finish(dir, &plan)
}

fn report_task(bar: &ProgressBar, rec: &TaskRecord) {
    match (&rec.outputs, &rec.error) {
        (Some(o), _) => bar.set_message(format!("{}: FFR {:.3} iFR {:.3}", rec.id, o.ffr, o.ifr)),
        (None, Some(e)) => bar.suspend(|| tracing::warn!("task {} failed: {e}", rec.id)),
        (None, None) => {}
    }
}

/// Collects and prints; an error when tasks did not finish.
fn finish(dir: &Path, plan: &Plan) -> Result<()> {
    let c = collect(dir, plan)?;
    print_summary(&c, plan);
    if !c.unfinished.is_empty() {
        bail!("{}", unfinished_text(&c, plan));
    }
    Ok(())
}

fn unfinished_text(c: &Collected, plan: &Plan) -> String {
    let s = &c.summary;
    let mut t = format!(
        "{} of {} tasks unfinished ({} failed, {} missing)",
        c.unfinished.len(),
        plan.tasks.len(),
        s.failed.len(),
        s.missing.len()
    );
    for (id, e) in s.failed.iter().take(5) {
        t.push_str(&format!("; task {id} failed: {e}"));
    }
    if !s.missing.is_empty() {
        let list: Vec<&str> = s.missing.iter().take(20).map(String::as_str).collect();
        t.push_str(&format!("; missing: {}", list.join(" ")));
    }
    t
}

fn print_summary(c: &Collected, plan: &Plan) {
    let s = &c.summary;
    println!(
        "{} of {} tasks finished; statistics over {}",
        s.finished, s.tasks, s.statistics_over
    );
    for (name, st) in &s.statistics {
        println!(
            "  {name:<14} mean {:>9.4}  sd {:>8.4}  5/50/95 % {:>8.4} {:>8.4} {:>8.4}  (n = {})",
            st.mean, st.sd, st.p5, st.p50, st.p95, st.n
        );
    }
    if let Some(p) = s.p_ffr_positive {
        println!("  P(FFR ≤ 0.80) = {p:.3}");
    }
    if let Some(p) = s.p_ifr_positive {
        println!("  P(iFR ≤ 0.89) = {p:.3}");
    }
    if let Some((_, list)) = s.sobol.iter().find(|(n, _)| n == "ffr") {
        println!(
            "  Sobol indices of FFR ({} % intervals):",
            s.confidence.unwrap_or(0.95) * 100.0
        );
        for x in list {
            println!(
                "    {:<32} S1 {:>7.3} ± {:.3}   ST {:>7.3} ± {:.3}",
                x.input, x.s1, x.s1_conf, x.st, x.st_conf
            );
        }
    } else if let (Some(why), Some(_)) = (&s.sobol_unavailable, plan.saltelli_base) {
        println!("  no Sobol indices: {why}");
    }
    if let Some(m) = s.task_wall_s_mean {
        println!(
            "  pipeline wall time per task: {m:.2} s (sum {:.1} s)",
            s.task_wall_s_total
        );
    }
    for f in &c.files {
        println!("wrote {}", f.display());
    }
}

fn submit(a: SubmitArgs) -> Result<()> {
    let plan = plan_into(&a.ensemble, &a.out)?;
    let todo = Progress::read(&a.out, &plan).unfinished();
    submit_todo(&a.out, &plan, &todo, &a.slurm_args)
}

fn submit_todo(dir: &Path, plan: &Plan, todo: &[usize], s: &SlurmArgs) -> Result<()> {
    let exe = std::env::current_exe().context("the path of this executable")?;
    let sub = slurm::submit(dir, plan.tasks.len(), todo, &exe, &s.options())?;
    for c in &sub.commands {
        println!("{c}");
    }
    match (&sub.array_job, &sub.collect_job) {
        (Some(a), Some(c)) => println!(
            "submitted array job {a} ({} tasks, {} per element, --array={}) and collect job {c}",
            todo.len(),
            sub.tasks_per_element,
            sub.array
        ),
        _ => println!("dry run: scripts in {}", dir.join("slurm").display()),
    }
    Ok(())
}

fn task(a: TaskArgs) -> Result<()> {
    let plan = Plan::load(&a.dir)?;
    let id = match a.id {
        Some(id) => id,
        None => std::env::var("SLURM_ARRAY_TASK_ID")
            .or_else(|_| std::env::var("HQ_TASK_ID"))
            .context("no task ID given, and neither SLURM_ARRAY_TASK_ID nor HQ_TASK_ID is set")?,
    };
    if a.count == 0 {
        bail!("--count must be at least 1");
    }
    let element: usize = id
        .parse()
        .with_context(|| format!("task ID `{id}` is not an index"))?;
    let first = element
        .checked_mul(a.count)
        .filter(|&f| f < plan.tasks.len())
        .with_context(|| {
            format!(
                "task ID {element} × --count {} is past the plan's {} tasks",
                a.count,
                plan.tasks.len()
            )
        })?;
    let last = (first + a.count).min(plan.tasks.len());
    let mut failed = Vec::new();
    for i in first..last {
        let t = &plan.tasks[i];
        if let Some(rec) = hemocosim::study::ensemble::task::load_record(&a.dir, &plan, t) {
            if rec.outputs.is_some() {
                tracing::info!("task {}: finished before, skipped", t.id);
                continue;
            }
        }
        let rec = hemocosim::study::ensemble::run_task(&plan, t);
        hemocosim::study::ensemble::save_record(&a.dir, &rec)?;
        match (&rec.outputs, &rec.error) {
            (Some(o), _) => println!(
                "task {}: FFR {} iFR {} ({:.2} s)",
                rec.id, o.ffr, o.ifr, rec.wall_s
            ),
            (None, e) => {
                eprintln!("task {} failed: {}", rec.id, e.as_deref().unwrap_or(""));
                failed.push(rec.id.clone());
            }
        }
    }
    if !failed.is_empty() {
        bail!(
            "task(s) {} failed (their errors are saved in tasks/)",
            failed.join(" ")
        );
    }
    Ok(())
}

fn collect_cmd(a: CollectArgs) -> Result<()> {
    let plan = Plan::load(&a.dir)?;
    let c = collect(&a.dir, &plan)?;
    print_summary(&c, &plan);
    if c.unfinished.is_empty() {
        return Ok(());
    }
    eprintln!("{}", unfinished_text(&c, &plan));
    if a.resubmit {
        submit_todo(&a.dir, &plan, &c.unfinished, &a.slurm_args)?;
        return Ok(());
    }
    std::process::exit(3);
}
