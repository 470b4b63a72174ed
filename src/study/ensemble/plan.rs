//! The plan of an ensemble: every task's input values, drawn once from the design (or read
//! from the cohort table) and saved as `DIR/ensemble.json`, so that every process that runs a
//! task — a local worker, a Slurm array element, a HyperQueue task — reads the same values,
//! and a rerun into the same directory resumes it.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::indices::{saltelli, SaltelliDesign};
use super::sampling::{latin_hypercube, sobol};
use super::spec::{field, Ensemble, EnsembleError, EnsembleFile, Input, Method};

/// Bumped when a plan's meaning changes, so an old directory is not resumed.
pub const PLAN_VERSION: u32 = 1;

/// The plan's file name in the output directory.
pub const PLAN_FILE: &str = "ensemble.json";

/// One task: one case of the study pipeline at these input values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TaskSpec {
    /// Deterministic id: the task's index, zero-padded (`0042`); the result is
    /// `tasks/<id>.json`.
    pub id: String,
    /// The cohort row's `id` (a cohort ensemble), else none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub label: Option<String>,
    /// The Saltelli block of the row (`A`, `AB<i>` with i the 1-based varied input, `B`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub block: Option<String>,
    /// Every input's value.
    pub values: BTreeMap<Input, f64>,
}

/// An ensemble's plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// [`PLAN_VERSION`].
    pub version: u32,
    /// The ensemble file as read (its cohort path as written).
    pub file: EnsembleFile,
    /// The varied inputs (the design's columns, the cohort's input columns).
    pub varied: Vec<Input>,
    /// Base rows N of a Saltelli design (tasks N (k + 2), blocks A, AB_1 … AB_k, B).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub saltelli_base: Option<usize>,
    /// The tasks.
    pub tasks: Vec<TaskSpec>,
}

impl Plan {
    /// Draws the plan of a checked ensemble.
    pub fn new(e: &Ensemble) -> Result<Plan, EnsembleError> {
        let (rows, saltelli_base, labels, varied) = match (&e.file.sampling, &e.cohort) {
            (Some(s), _) => {
                let k = e.varied.len();
                let design_err = |err: super::sampling::DesignError| {
                    field("sampling.samples", "a design the sequence can give", err)
                };
                let (unit, base) = match s.method {
                    Method::Sobol => (
                        sobol(s.samples, k, 0, Some(s.seed)).map_err(design_err)?,
                        None,
                    ),
                    Method::Lhs => (latin_hypercube(s.samples, k, s.seed), None),
                    Method::Saltelli => {
                        let d = sobol(s.samples, 2 * k, 0, Some(s.seed)).map_err(design_err)?;
                        (saltelli(&d, k).points, Some(s.samples))
                    }
                };
                let rows: Vec<Vec<f64>> = unit
                    .iter()
                    .map(|u| {
                        e.varied
                            .iter()
                            .zip(u)
                            .map(|((_, d), &u)| d.quantile(u))
                            .collect()
                    })
                    .collect();
                let varied: Vec<Input> = e.varied.iter().map(|(i, _)| *i).collect();
                (rows, base, None, varied)
            }
            (None, Some(path)) => {
                let c = read_cohort(path, &e.base, &e.file.fixed)?;
                (c.rows, None, Some(c.labels), c.inputs)
            }
            (None, None) => unreachable!("a checked ensemble samples or reads a cohort"),
        };
        let width = (rows.len().max(2) - 1).to_string().len().max(4);
        let k = varied.len();
        let mut tasks = Vec::with_capacity(rows.len());
        for (r, row) in rows.iter().enumerate() {
            let mut values = BTreeMap::new();
            for (&i, v) in &e.base {
                if let Some(v) = v {
                    values.insert(i, *v);
                }
            }
            for (i, v) in varied.iter().zip(row) {
                values.insert(*i, *v);
            }
            let block = saltelli_base.map(|n| match r / n {
                0 => "A".to_owned(),
                b if b == k + 1 => "B".to_owned(),
                b => format!("AB{b}"),
            });
            tasks.push(TaskSpec {
                id: format!("{r:0width$}"),
                label: labels.as_ref().map(|l: &Vec<String>| l[r].clone()),
                block,
                values,
            });
        }
        let plan = Plan {
            version: PLAN_VERSION,
            file: e.file.clone(),
            varied,
            saltelli_base,
            tasks,
        };
        for t in &plan.tasks {
            plan.study(t)?;
        }
        Ok(plan)
    }

    /// The Saltelli design's layout (for the indices), when the plan is one.
    pub fn saltelli_design(&self) -> Option<SaltelliDesign> {
        self.saltelli_base.map(|n| SaltelliDesign {
            inputs: self.varied.len(),
            base: n,
            points: Vec::new(),
        })
    }

    /// Reads `dir`'s plan.
    pub fn load(dir: &Path) -> Result<Plan, EnsembleError> {
        let path = dir.join(PLAN_FILE);
        let text = std::fs::read_to_string(&path).map_err(|e| EnsembleError::Io {
            path: path.clone(),
            reason: format!("{e} (is this an ensemble's --out directory?)"),
        })?;
        let plan: Plan = serde_json::from_str(&text).map_err(|e| EnsembleError::Io {
            path: path.clone(),
            reason: e.to_string(),
        })?;
        if plan.version != PLAN_VERSION {
            return Err(EnsembleError::OtherPlan {
                dir: dir.into(),
                reason: format!(
                    "plan version {}, this build writes {PLAN_VERSION}",
                    plan.version
                ),
            });
        }
        Ok(plan)
    }

    /// Writes the plan into `dir` (created), or checks that the plan there is this one: a
    /// directory holds one ensemble, so that resumed results always belong to it.
    pub fn save_or_resume(&self, dir: &Path) -> Result<(), EnsembleError> {
        let io = |path: &Path, e: std::io::Error| EnsembleError::Io {
            path: path.into(),
            reason: e.to_string(),
        };
        std::fs::create_dir_all(dir.join(super::task::TASK_DIR))
            .map_err(|e| io(&dir.join(super::task::TASK_DIR), e))?;
        let path = dir.join(PLAN_FILE);
        if path.exists() {
            let old = Plan::load(dir)?;
            if old != *self {
                let reason = if old.tasks.len() != self.tasks.len() {
                    format!("{} tasks there, {} here", old.tasks.len(), self.tasks.len())
                } else if old.file != self.file {
                    "its ensemble file differs".into()
                } else {
                    "its task values differ".into()
                };
                return Err(EnsembleError::OtherPlan {
                    dir: dir.into(),
                    reason,
                });
            }
            return Ok(());
        }
        let text = serde_json::to_string_pretty(self).expect("a plan serialises");
        let tmp = path.with_extension("json.tmp");
        std::fs::write(&tmp, text).map_err(|e| io(&tmp, e))?;
        std::fs::rename(&tmp, &path).map_err(|e| io(&path, e))
    }
}

/// A cohort table read: the input columns, the rows' labels and values.
struct Cohort {
    inputs: Vec<Input>,
    labels: Vec<String>,
    rows: Vec<Vec<f64>>,
}

/// Reads a cohort CSV: a header of input names and optionally `id`; one row per patient; each
/// value inside its input's range. An input no column gives keeps its fixed or default value;
/// one without either (the severity) must be a column.
fn read_cohort(
    path: &PathBuf,
    base: &BTreeMap<Input, Option<f64>>,
    fixed: &BTreeMap<String, f64>,
) -> Result<Cohort, EnsembleError> {
    let err = |line: usize, reason: String| EnsembleError::Cohort {
        file: path.clone(),
        line,
        reason,
    };
    let text = std::fs::read_to_string(path).map_err(|e| EnsembleError::Io {
        path: path.clone(),
        reason: e.to_string(),
    })?;
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let (hline, header) = lines
        .next()
        .ok_or_else(|| err(1, "no header line".into()))?;
    let mut id_col = None;
    let mut cols: Vec<Input> = Vec::new();
    let mut order: Vec<Option<usize>> = Vec::new();
    for (c, name) in header.split(',').map(str::trim).enumerate() {
        if name == "id" {
            if id_col.replace(c).is_some() {
                return Err(err(hline, "column `id` twice".into()));
            }
            order.push(None);
            continue;
        }
        let i = Input::by_name(name).ok_or_else(|| {
            let names: Vec<&str> = Input::ALL.iter().map(|i| i.name()).collect();
            err(
                hline,
                format!(
                    "column `{name}` maps to no model input (inputs: {}; or `id`)",
                    names.join(", ")
                ),
            )
        })?;
        if fixed.contains_key(name) {
            return Err(err(
                hline,
                format!("column `{name}` is also in [fixed]: give it in one place"),
            ));
        }
        if cols.contains(&i) {
            return Err(err(hline, format!("column `{name}` twice")));
        }
        order.push(Some(cols.len()));
        cols.push(i);
    }
    if cols.is_empty() {
        return Err(err(hline, "no input column".into()));
    }
    for (&i, v) in base {
        if v.is_none() && !cols.contains(&i) {
            return Err(err(
                hline,
                format!("no column `{}` (it has no default)", i.name()),
            ));
        }
    }
    let mut sorted = cols.clone();
    sorted.sort();
    let mut labels = Vec::new();
    let mut rows = Vec::new();
    for (line, l) in lines {
        let cells: Vec<&str> = l.split(',').map(str::trim).collect();
        if cells.len() != order.len() {
            return Err(err(
                line,
                format!("{} cells, the header has {}", cells.len(), order.len()),
            ));
        }
        let mut row = vec![f64::NAN; cols.len()];
        for (cell, slot) in cells.iter().zip(&order) {
            let Some(s) = slot else { continue };
            let i = cols[*s];
            let v: f64 = cell
                .parse()
                .map_err(|_| err(line, format!("{}: `{cell}` is not a number", i.name())))?;
            if !i.admits(v) {
                return Err(err(
                    line,
                    format!("{}: {v} must be {}", i.name(), i.range_text()),
                ));
            }
            row[*s] = v;
        }
        labels.push(match id_col {
            Some(c) => cells[c].to_owned(),
            None => format!("row{}", rows.len() + 1),
        });
        // the columns in Input::ALL order, as a design's
        rows.push(
            sorted
                .iter()
                .map(|i| row[cols.iter().position(|c| c == i).unwrap()])
                .collect(),
        );
    }
    if rows.is_empty() {
        return Err(err(hline, "no patient rows after the header".into()));
    }
    Ok(Cohort {
        inputs: sorted,
        labels,
        rows,
    })
}
