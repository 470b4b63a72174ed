//! Ensembles (`hemocosim ensemble`): the uncertainty and sensitivity of FFR, iFR, ΔP and CFR
//! over model inputs with distributions, or over a virtual cohort, each sample one case of the
//! one-way study pipeline (docs/ensembles.md).
//!
//! Layers, each pointing down:
//! - [`spec`]: the ensemble file, the model inputs by name ([`spec::Input`]) and its checks;
//!   [`distribution`]: the input distributions (inverse CDFs);
//! - [`sampling`] and [`indices`]: the designs (scrambled Sobol, Latin hypercube, Saltelli)
//!   and the Sobol index estimators;
//! - [`plan`]: every task's input values, drawn once and saved (`ensemble.json`);
//! - [`task`]: one task through the study pipeline, its one result file, the local pool;
//! - [`collect`]: the merged outputs (`samples.csv`, `summary.json`, figures from [`charts`]);
//! - [`slurm`]: the array and collect jobs on a Slurm cluster.

pub mod charts;
pub mod collect;
pub mod distribution;
pub mod indices;
pub mod plan;
pub mod sampling;
pub mod slurm;
pub mod spec;
pub mod task;

pub use collect::{collect, Collected, Progress, Summary};
pub use plan::{Plan, TaskSpec, PLAN_FILE};
pub use spec::{Ensemble, EnsembleError, Input};
pub use task::{run_pool, run_task, save_record, TaskRecord};

#[cfg(test)]
mod tests;
