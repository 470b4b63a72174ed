//! Recording and replay (`hemocosim::record`, `hemocosim replay`): the MCAP recorder and reader,
//! republishing and exporting a recording, and `replay --drive`.
//!
//! One test binary, a module per file: `cargo test --test record [FILTER]`, e.g. the filter
//! `replay_drive::` for one file's tests.

#[path = "../common/mod.rs"]
mod common;

mod recorder;
mod replay;
mod replay_drive;
