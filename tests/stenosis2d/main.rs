//! The 2D axisymmetric lesion model (`hemocosim::stenosis2d`, `hemocosim local2d`): closed-form
//! Poiseuille and Womersley flows, the scikit-fem reference, physical trends, and the command.
//!
//! One test binary, a module per file: `cargo test --test stenosis2d [FILTER]`, e.g. the filter
//! `reference::` for one file's tests.

#[path = "../common/mod.rs"]
mod common;

mod cli;
mod grid;
mod poiseuille;
mod reference;
mod trends;
mod womersley;
