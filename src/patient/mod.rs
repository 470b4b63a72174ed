//! Patient-specific coronary trees: centerlines in ([`centerline`]: the CSV form; [`vtp`]:
//! vmtk's VTK XML PolyData), lesions graded the way QCA grades them ([`grading`]).
//!
//! Data flow: a centerline file → validated [`centerline::Centerline`] (branches with radius
//! profiles, a tree) → [`grading::grade`] → the lesions with their %DS, %AS, MLD, reference
//! diameter, length and position; and → [`network::network`], the 1D network with the tree as
//! its left coronary tree.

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
