//! The clinical side: FFR, iFR and pressure drops on known waveforms (`hemocosim::clinical`),
//! and the study runner with its outputs (`study`, `study::output`).
//!
//! One test binary, a module per file: `cargo test --test clinical [FILTER]`, e.g. the filter
//! `study::` for one file's tests.

#[path = "../common/mod.rs"]
mod common;

mod distributions;
mod ensemble;
mod indices;
mod study;
mod study_output;
