//! The transports (`hemocosim::transport`): one conformance suite over every backend, and two
//! real processes over iceoryx2 and zenoh.
//!
//! One test binary, a module per file: `cargo test --test transport [FILTER]`, e.g. the filter
//! `conformance::zenoh::` for one backend's suite.

#[path = "../common/mod.rs"]
mod common;

mod conformance;
mod process;
