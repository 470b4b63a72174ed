//! The 1D arterial network (`hemocosim::network1d`, `hemocosim net1d`): analytic cases, the
//! explicit and implicit schemes and their order, boundary and lumped models, the built-in
//! networks against their references, local time stepping, input validation and the command.
//!
//! One test binary, a module per file: `cargo test --test network1d [FILTER]`, e.g. the filter
//! `box_scheme::` for one file's tests.

#[path = "../common/mod.rs"]
mod common;

mod box_scheme;
mod cli;
mod connectivity;
mod coronary;
mod inputs;
mod local_time_stepping;
mod lumped;
mod networks;
mod outlets;
mod schemes;
mod single_pulse;
mod taper;
