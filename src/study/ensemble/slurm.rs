//! Running an ensemble's tasks on a Slurm cluster: one array job (`sbatch --array` with a `%M`
//! throttle; each array element runs a chunk of tasks, `hemocosim ensemble task DIR ID
//! --count C`) and one collect job that depends on it (`afterany`, so that it runs, merges what
//! finished and lists what did not, whatever the tasks' fate).
//!
//! The scripts are written to `DIR/slurm/` (`array.sh`, `collect.sh`) and every element's
//! output is appended to one log per job (`DIR/slurm/<jobid>.log`), so that a large ensemble
//! adds no file per task beyond its one result. Slurm's `MaxArraySize` (1001 by default)
//! bounds the array indices: with more tasks than that, each element runs several.

use std::path::{Path, PathBuf};
use std::process::Command;

use super::spec::EnsembleError;

/// Slurm's default `MaxArraySize`: array indices 0 to 1000.
pub const DEFAULT_MAX_ARRAY_SIZE: usize = 1001;

/// How the jobs are submitted.
#[derive(Debug, Clone, PartialEq)]
pub struct SlurmOptions {
    /// At most this many array elements run at once (the `%M` throttle), ≥ 1.
    pub max_running: usize,
    /// Tasks per array element; None: the fewest that keep the indices below
    /// [`DEFAULT_MAX_ARRAY_SIZE`].
    pub tasks_per_element: Option<usize>,
    /// `--partition`.
    pub partition: Option<String>,
    /// `--time` of each array element.
    pub time: Option<String>,
    /// Further `sbatch` arguments, for both jobs (e.g. `--account=…`).
    pub extra: Vec<String>,
    /// Write the scripts and print the commands, submit nothing.
    pub dry_run: bool,
}

/// A submission.
#[derive(Debug, Clone, PartialEq)]
pub struct Submission {
    /// The array job's id (None for a dry run).
    pub array_job: Option<String>,
    /// The collect job's id.
    pub collect_job: Option<String>,
    /// The `--array` specification.
    pub array: String,
    /// Tasks per element.
    pub tasks_per_element: usize,
    /// The two `sbatch` command lines.
    pub commands: Vec<String>,
    /// The scripts written.
    pub scripts: Vec<PathBuf>,
}

/// Array indices as Slurm ranges: `0-7,9,12-15`.
pub fn array_ranges(indices: &[usize]) -> String {
    let mut out: Vec<String> = Vec::new();
    let mut i = 0;
    while i < indices.len() {
        let mut j = i;
        while j + 1 < indices.len() && indices[j + 1] == indices[j] + 1 {
            j += 1;
        }
        out.push(if i == j {
            indices[i].to_string()
        } else {
            format!("{}-{}", indices[i], indices[j])
        });
        i = j + 1;
    }
    out.join(",")
}

/// Submits the tasks `todo` (indices into a plan of `n_tasks`) of the ensemble in `dir`, run by
/// the executable `exe`.
pub fn submit(
    dir: &Path,
    n_tasks: usize,
    todo: &[usize],
    exe: &Path,
    opts: &SlurmOptions,
) -> Result<Submission, EnsembleError> {
    if todo.is_empty() {
        return Err(EnsembleError::Scheduler(
            "no task to submit: every task is finished".into(),
        ));
    }
    if opts.max_running == 0 {
        return Err(super::spec::field("--max-running", "≥ 1", 0));
    }
    let per = match opts.tasks_per_element {
        Some(0) => return Err(super::spec::field("--tasks-per-element", "≥ 1", 0)),
        Some(c) => c,
        None => n_tasks.div_ceil(DEFAULT_MAX_ARRAY_SIZE).max(1),
    };
    let mut elements: Vec<usize> = todo.iter().map(|i| i / per).collect();
    elements.dedup();
    let dir = std::path::absolute(dir).map_err(|e| EnsembleError::Io {
        path: dir.into(),
        reason: e.to_string(),
    })?;
    let sdir = dir.join("slurm");
    let io = |p: &Path, e: std::io::Error| EnsembleError::Io {
        path: p.into(),
        reason: e.to_string(),
    };
    std::fs::create_dir_all(&sdir).map_err(|e| io(&sdir, e))?;
    let q = |p: &Path| shell_quote(&p.display().to_string());
    let array_sh = sdir.join("array.sh");
    let collect_sh = sdir.join("collect.sh");
    std::fs::write(
        &array_sh,
        format!(
            "#!/bin/sh\n# One array element: tasks ID*{per} to ID*{per}+{} of the ensemble in {}\n\
             exec {} ensemble task {} \"$SLURM_ARRAY_TASK_ID\" --count {per}\n",
            per - 1,
            dir.display(),
            q(exe),
            q(&dir)
        ),
    )
    .map_err(|e| io(&array_sh, e))?;
    std::fs::write(
        &collect_sh,
        format!(
            "#!/bin/sh\n# Merges the results of the ensemble in {} once the array has ended\n\
             exec {} ensemble collect {}\n",
            dir.display(),
            q(exe),
            q(&dir)
        ),
    )
    .map_err(|e| io(&collect_sh, e))?;
    let array = format!("{}%{}", array_ranges(&elements), opts.max_running);
    let log = sdir.join("%A.log");
    let mut common: Vec<String> = vec![
        "--parsable".into(),
        format!("--output={}", log.display()),
        "--open-mode=append".into(),
    ];
    if let Some(p) = &opts.partition {
        common.push(format!("--partition={p}"));
    }
    common.extend(opts.extra.iter().cloned());
    let mut a_args = common.clone();
    a_args.push("--job-name=hemocosim-ensemble".into());
    a_args.push(format!("--array={array}"));
    if let Some(t) = &opts.time {
        a_args.push(format!("--time={t}"));
    }
    a_args.push(array_sh.display().to_string());
    let mut commands = vec![format!("sbatch {}", a_args.join(" "))];
    let mut sub = Submission {
        array_job: None,
        collect_job: None,
        array,
        tasks_per_element: per,
        commands: Vec::new(),
        scripts: vec![array_sh.clone(), collect_sh.clone()],
    };
    let c_args = |job: &str| {
        let mut c = common.clone();
        c.push("--job-name=hemocosim-collect".into());
        c.push(format!("--dependency=afterany:{job}"));
        c.push(collect_sh.display().to_string());
        c
    };
    if opts.dry_run {
        commands.push(format!("sbatch {}", c_args("<array job id>").join(" ")));
        sub.commands = commands;
        return Ok(sub);
    }
    let job = sbatch(&a_args, &dir)?;
    let c = c_args(&job);
    commands.push(format!("sbatch {}", c.join(" ")));
    let collect_job = sbatch(&c, &dir)?;
    sub.array_job = Some(job);
    sub.collect_job = Some(collect_job);
    sub.commands = commands;
    Ok(sub)
}

/// Runs `sbatch args` in `cwd`; the job id (`--parsable` prints `id` or `id;cluster`).
fn sbatch(args: &[String], cwd: &Path) -> Result<String, EnsembleError> {
    let out = Command::new("sbatch")
        .args(args)
        .current_dir(cwd)
        .output()
        .map_err(|e| {
            EnsembleError::Scheduler(format!(
                "cannot run sbatch: {e} (is Slurm installed and on PATH?)"
            ))
        })?;
    if !out.status.success() {
        return Err(EnsembleError::Scheduler(format!(
            "sbatch {} failed ({}): {}",
            args.join(" "),
            out.status,
            String::from_utf8_lossy(&out.stderr).trim()
        )));
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let id = text.trim().split(';').next().unwrap_or("").to_owned();
    if id.is_empty() || !id.chars().all(|c| c.is_ascii_digit()) {
        return Err(EnsembleError::Scheduler(format!(
            "sbatch printed no job id: `{}`",
            text.trim()
        )));
    }
    Ok(id)
}

/// `s` quoted for `sh` when it needs it.
fn shell_quote(s: &str) -> String {
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "/._-+=:,".contains(c))
    {
        s.to_owned()
    } else {
        format!("'{}'", s.replace('\'', "'\\''"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Consecutive indices become ranges; single ones stay (Slurm's `--array` syntax).
    #[test]
    fn ranges() {
        assert_eq!(array_ranges(&[0, 1, 2, 3, 5, 7, 8]), "0-3,5,7-8");
        assert_eq!(array_ranges(&[4]), "4");
        assert_eq!(shell_quote("/a b/c"), "'/a b/c'");
        assert_eq!(shell_quote("/a/b"), "/a/b");
    }

    /// A dry run writes both scripts, chunks past the array-size limit, and submits nothing.
    #[test]
    fn dry_run_writes_scripts() {
        let dir = std::env::temp_dir().join(format!("hemocosim-slurm-{}", std::process::id()));
        let opts = SlurmOptions {
            max_running: 4,
            tasks_per_element: None,
            partition: Some("debug".into()),
            time: Some("00:10:00".into()),
            extra: vec![],
            dry_run: true,
        };
        let todo: Vec<usize> = (0..2500).collect();
        let s = submit(&dir, 2500, &todo, Path::new("/opt/hemocosim"), &opts).unwrap();
        assert_eq!(s.tasks_per_element, 3);
        assert_eq!(s.array, "0-833%4");
        let a = std::fs::read_to_string(dir.join("slurm/array.sh")).unwrap();
        assert!(
            a.contains("ensemble task") && a.contains("--count 3"),
            "{a}"
        );
        assert!(
            s.commands[1].contains("--dependency=afterany:"),
            "{:?}",
            s.commands
        );
        assert!(s.array_job.is_none());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
