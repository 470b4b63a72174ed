//! The numerical core of ensembles: sample designs ([`sampling`]: Sobol, scrambled or not,
//! and Latin hypercubes, seeded) and Sobol sensitivity indices from the Saltelli design
//! ([`indices`], with bootstrap intervals). The `hemocosim ensemble` command, its parameter
//! files, task execution and Slurm submission are not built yet.

pub mod indices;
pub mod sampling;

#[cfg(test)]
mod tests;
