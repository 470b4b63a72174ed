//! Patient-specific coronary trees: centerlines in ([`centerline`]: the CSV form; [`vtp`]:
//! VTK XML PolyData as vmtk and SimVascular write it), lesions graded the way QCA grades them
//! ([`grading`]), FFR and iFR per lesion ([`run`]) and the run's files ([`outputs`]: the tables,
//! [`figures`], the [`report`]).
//!
//! Data flow: a centerline file → validated [`centerline::Centerline`] (branches with radius
//! profiles, a tree) → [`grading::grade`] → the lesions with their %DS, %AS, MLD, reference
//! diameter, length and position; and → [`network::network`], the 1D network with the tree as
//! its left coronary tree → [`run::run_patient`], each lesion two-way through the
//! co-simulation → [`outcome`] → [`outputs::write_outputs`].

pub mod centerline;
pub mod figures;
pub mod grading;
pub mod network;
pub mod outcome;
pub mod outputs;
pub mod report;
pub mod run;
pub mod vtp;

#[cfg(test)]
mod tests;
