//! The lumped heart (`hemocosim::heart`): the model on its own, as the inlet of the 1D network,
//! and the `hemocosim heart` command.
//!
//! One test binary, a module per file: `cargo test --test heart [FILTER]`, e.g. the filter
//! `inlet::` for one file's tests.

#[path = "../common/mod.rs"]
mod common;

mod cli;
mod inlet;
mod model;
