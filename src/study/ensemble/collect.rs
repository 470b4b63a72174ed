//! Collecting an ensemble: every task's saved result merged into `samples.csv` (inputs and
//! outputs per task), `summary.json` (statistics, the probabilities of a positive index,
//! Sobol indices) and the figures `sobol.png` and `ffr_distribution.png`; the tasks that failed
//! or are missing are listed (and can be resubmitted).
//!
//! Statistics are over every finished task, except with a Saltelli design, where they are over
//! its blocks A and B (2N independent rows; the AB_i rows reuse their columns). Sobol indices
//! need every run of the design: with a task failed or missing they are not computed, and the
//! summary says why.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::charts::{distribution_chart, percentile, sobol_chart};
use super::distribution::normal_quantile;
use super::indices::sobol_indices;
use super::plan::Plan;
use super::spec::{EnsembleError, Input};
use super::task::{load_record, TaskOutputs, TaskRecord};
use crate::clinical::{FFR_CUTOFF, IFR_CUTOFF};

/// How an output is read from a task's outputs.
pub type Output = fn(&TaskOutputs) -> f64;

/// The outputs summarised, by their `samples.csv` column.
pub const OUTPUTS: [(&str, Output); 7] = [
    ("ffr", |o| o.ffr),
    ("ifr", |o| o.ifr),
    ("dp_mean_mmhg", |o| o.dp_mean_mmhg),
    ("dp_rest_mmhg", |o| o.dp_rest_mmhg),
    ("cfr", |o| o.cfr),
    ("pa_mean_mmhg", |o| o.pa_mean_mmhg),
    ("pd_mean_mmhg", |o| o.pd_mean_mmhg),
];

/// The state of every task of a plan in its directory.
#[derive(Debug, Clone)]
pub struct Progress {
    /// Per task: its saved record, when it has one that belongs to the plan.
    pub records: Vec<Option<TaskRecord>>,
}

impl Progress {
    /// Reads every task's record.
    pub fn read(dir: &Path, plan: &Plan) -> Progress {
        Progress {
            records: plan
                .tasks
                .iter()
                .map(|t| load_record(dir, plan, t))
                .collect(),
        }
    }

    /// Indices of the tasks with no result (never run, killed, or run with other inputs).
    pub fn missing(&self) -> Vec<usize> {
        (0..self.records.len())
            .filter(|&i| self.records[i].is_none())
            .collect()
    }

    /// Indices of the tasks that failed.
    pub fn failed(&self) -> Vec<usize> {
        (0..self.records.len())
            .filter(|&i| matches!(&self.records[i], Some(r) if r.error.is_some()))
            .collect()
    }

    /// Indices of the tasks not finished: failed or missing, in task order.
    pub fn unfinished(&self) -> Vec<usize> {
        (0..self.records.len())
            .filter(|&i| self.records[i].as_ref().is_none_or(|r| r.outputs.is_none()))
            .collect()
    }
}

/// One output's statistics.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Stats {
    /// Samples.
    pub n: usize,
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation (n − 1).
    pub sd: f64,
    /// 5th percentile (linear interpolation between order statistics).
    pub p5: f64,
    /// Median.
    pub p50: f64,
    /// 95th percentile.
    pub p95: f64,
}

impl Stats {
    fn of(values: &[f64]) -> Option<Stats> {
        if values.is_empty() {
            return None;
        }
        let n = values.len();
        let mean = values.iter().sum::<f64>() / n as f64;
        let var = if n > 1 {
            values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64
        } else {
            0.0
        };
        let mut s = values.to_vec();
        s.sort_by(f64::total_cmp);
        Some(Stats {
            n,
            mean,
            sd: var.sqrt(),
            p5: percentile(&s, 0.05),
            p50: percentile(&s, 0.5),
            p95: percentile(&s, 0.95),
        })
    }
}

/// One input's Sobol indices of one output, with the half-widths of their intervals.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct InputIndices {
    /// The input.
    pub input: String,
    /// First-order index.
    pub s1: f64,
    /// Its half-width at the plan's confidence.
    pub s1_conf: f64,
    /// Total-order index.
    pub st: f64,
    /// Its half-width.
    pub st_conf: f64,
}

/// `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// Tasks in the plan.
    pub tasks: usize,
    /// Tasks finished.
    pub finished: usize,
    /// Ids of the tasks that failed, with their errors.
    pub failed: Vec<(String, String)>,
    /// Ids of the tasks with no result.
    pub missing: Vec<String>,
    /// Rows the statistics are over (`all finished`, or `A and B blocks`).
    pub statistics_over: String,
    /// Per output: its statistics.
    pub statistics: Vec<(String, Stats)>,
    /// P(FFR ≤ 0.80).
    pub p_ffr_positive: Option<f64>,
    /// P(iFR ≤ 0.89).
    pub p_ifr_positive: Option<f64>,
    /// The confidence level of the index intervals.
    pub confidence: Option<f64>,
    /// Per output: the Sobol indices of every varied input (Saltelli plans with every task
    /// finished).
    pub sobol: Vec<(String, Vec<InputIndices>)>,
    /// Why there are no indices, if there are none.
    pub sobol_unavailable: Option<String>,
    /// Sum of the tasks' pipeline wall times [s].
    pub task_wall_s_total: f64,
    /// Mean pipeline wall time per finished task [s].
    pub task_wall_s_mean: Option<f64>,
}

/// What [`collect`] wrote and found.
#[derive(Debug, Clone)]
pub struct Collected {
    /// The summary.
    pub summary: Summary,
    /// Files written.
    pub files: Vec<PathBuf>,
    /// Indices of the tasks not finished.
    pub unfinished: Vec<usize>,
}

/// Merges every saved result of `plan` in `dir` and writes the outputs.
pub fn collect(dir: &Path, plan: &Plan) -> Result<Collected, EnsembleError> {
    let progress = Progress::read(dir, plan);
    let rows: Vec<Option<&TaskOutputs>> = progress
        .records
        .iter()
        .map(|r| r.as_ref().and_then(|r| r.outputs.as_ref()))
        .collect();
    let mut files = vec![write(dir, "samples.csv", samples_csv(plan, &progress))?];
    let in_stats = |i: usize| {
        plan.tasks[i]
            .block
            .as_deref()
            .is_none_or(|b| b == "A" || b == "B")
    };
    let column = |f: Output| -> Vec<f64> {
        (0..rows.len())
            .filter(|&i| in_stats(i))
            .filter_map(|i| rows[i].map(f))
            .collect()
    };
    let statistics: Vec<(String, Stats)> = OUTPUTS
        .iter()
        .filter_map(|(name, f)| Stats::of(&column(*f)).map(|s| (name.to_string(), s)))
        .collect();
    let prob = |values: Vec<f64>, cutoff: f64| {
        (!values.is_empty())
            .then(|| values.iter().filter(|&&v| v <= cutoff).count() as f64 / values.len() as f64)
    };
    let ffr = column(|o| o.ffr);
    let ifr = column(|o| o.ifr);
    let sampling = plan.file.sampling.as_ref();
    let unfinished = progress.unfinished();
    let (sobol, sobol_unavailable) = match (plan.saltelli_design(), sampling) {
        (Some(design), Some(s)) if unfinished.is_empty() => {
            let z = normal_quantile(0.5 + 0.5 * s.confidence);
            let per_output = OUTPUTS
                .iter()
                .map(|(name, f)| {
                    let y: Vec<f64> = rows.iter().map(|o| f(o.expect("all finished"))).collect();
                    let idx = sobol_indices(&y, &design, s.bootstrap, z, s.seed);
                    let list = plan
                        .varied
                        .iter()
                        .zip(idx)
                        .map(|(i, x)| InputIndices {
                            input: i.name().to_owned(),
                            s1: x.first,
                            s1_conf: x.first_conf,
                            st: x.total,
                            st_conf: x.total_conf,
                        })
                        .collect();
                    (name.to_string(), list)
                })
                .collect();
            (per_output, None)
        }
        (Some(_), _) => (
            Vec::new(),
            Some(format!(
                "the Saltelli design needs every run: {} of {} unfinished",
                unfinished.len(),
                plan.tasks.len()
            )),
        ),
        (None, _) => (
            Vec::new(),
            Some("indices need `[sampling] method = \"saltelli\"`".to_owned()),
        ),
    };
    let walls: Vec<f64> = progress
        .records
        .iter()
        .flatten()
        .filter(|r| r.outputs.is_some())
        .map(|r| r.wall_s)
        .collect();
    let summary = Summary {
        tasks: plan.tasks.len(),
        finished: plan.tasks.len() - unfinished.len(),
        failed: progress
            .failed()
            .into_iter()
            .map(|i| {
                let r = progress.records[i]
                    .as_ref()
                    .expect("a failed task has a record");
                (r.id.clone(), r.error.clone().unwrap_or_default())
            })
            .collect(),
        missing: progress
            .missing()
            .into_iter()
            .map(|i| plan.tasks[i].id.clone())
            .collect(),
        statistics_over: if plan.saltelli_base.is_some() {
            "the A and B blocks of the Saltelli design".into()
        } else {
            "every finished task".into()
        },
        statistics,
        p_ffr_positive: prob(ffr.clone(), FFR_CUTOFF),
        p_ifr_positive: prob(ifr.clone(), IFR_CUTOFF),
        confidence: sampling
            .filter(|_| plan.saltelli_base.is_some())
            .map(|s| s.confidence),
        sobol,
        sobol_unavailable,
        task_wall_s_total: walls.iter().sum(),
        task_wall_s_mean: (!walls.is_empty())
            .then(|| walls.iter().sum::<f64>() / walls.len() as f64),
    };
    let json = serde_json::to_string_pretty(&summary).expect("the summary serialises");
    files.push(write(dir, "summary.json", json)?);
    if !ffr.is_empty() {
        let fig = distribution_chart(
            "ffr_distribution",
            &format!("FFR over {} samples", ffr.len()),
            "FFR [–]",
            &ffr,
            Some((FFR_CUTOFF, "FFR")),
        )?;
        files.extend(fig.write(dir)?);
        let fig = distribution_chart(
            "ifr_distribution",
            &format!("iFR over {} samples", ifr.len()),
            "iFR [–]",
            &ifr,
            Some((IFR_CUTOFF, "iFR")),
        )?;
        files.extend(fig.write(dir)?);
    }
    if let Some((_, list)) = summary.sobol.iter().find(|(n, _)| n == "ffr") {
        let idx: Vec<super::indices::Index> = list
            .iter()
            .map(|x| super::indices::Index {
                first: x.s1,
                first_conf: x.s1_conf,
                total: x.st,
                total_conf: x.st_conf,
            })
            .collect();
        let names: Vec<String> = list.iter().map(|x| x.input.clone()).collect();
        let conf = summary.confidence.unwrap_or(0.95) * 100.0;
        let fig = sobol_chart(
            "sobol",
            &format!(
                "Sobol indices of FFR ({conf} % intervals, N = {})",
                plan.saltelli_base.unwrap_or(0)
            ),
            &names,
            &idx,
        )?;
        files.extend(fig.write(dir)?);
    }
    Ok(Collected {
        summary,
        files,
        unfinished,
    })
}

fn write(dir: &Path, name: &str, text: String) -> Result<PathBuf, EnsembleError> {
    let path = dir.join(name);
    std::fs::write(&path, text).map_err(|e| EnsembleError::Io {
        path: path.clone(),
        reason: e.to_string(),
    })?;
    Ok(path)
}

/// `samples.csv`: a row per task: id, label, Saltelli block, every input, every output (empty
/// when unfinished), status (`done`, `failed`, `missing`), the wall time. Numbers are written
/// in the shortest form that reads back to the same double.
fn samples_csv(plan: &Plan, progress: &Progress) -> String {
    let mut out = String::from("task,label,block");
    for i in Input::ALL {
        write!(out, ",{}", i.name()).unwrap();
    }
    for (name, _) in OUTPUTS {
        write!(out, ",{name}").unwrap();
    }
    out.push_str(",q_rest_ml_s,q_hyperaemia_ml_s,status,wall_s\n");
    for (t, rec) in plan.tasks.iter().zip(&progress.records) {
        write!(
            out,
            "{},{},{}",
            t.id,
            t.label.as_deref().unwrap_or(""),
            t.block.as_deref().unwrap_or("")
        )
        .unwrap();
        for i in Input::ALL {
            write!(out, ",{}", t.values[&i]).unwrap();
        }
        let outputs = rec.as_ref().and_then(|r| r.outputs.as_ref());
        for (_, f) in OUTPUTS {
            match outputs {
                Some(o) => write!(out, ",{}", f(o)).unwrap(),
                None => out.push(','),
            }
        }
        match outputs {
            Some(o) => write!(out, ",{},{}", o.q_rest_ml_s, o.q_hyperaemia_ml_s).unwrap(),
            None => out.push_str(",,"),
        }
        let status = match rec {
            None => "missing",
            Some(r) if r.error.is_some() => "failed",
            Some(_) => "done",
        };
        let wall = rec
            .as_ref()
            .map(|r| format!("{:.3}", r.wall_s))
            .unwrap_or_default();
        writeln!(out, ",{status},{wall}").unwrap();
    }
    out
}
