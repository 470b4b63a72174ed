//! Patient-specific coronary trees: centerlines in ([`centerline`]: the CSV form), lesions
//! graded the way QCA grades them ([`grading`]).
//!
//! Data flow: a centerline file → validated [`centerline::Centerline`] (branches with radius
//! profiles, a tree) → [`grading::grade`] → the lesions with their %DS, %AS, MLD, reference
//! diameter, length and position.

pub mod centerline;
pub mod grading;

#[cfg(test)]
mod tests;
