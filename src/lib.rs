//! hemocosim: fractional flow reserve (FFR) and instantaneous wave-free ratio (iFR) of a stenosed
//! coronary artery from a reduced-order model — a 1D network of the whole arterial tree coupled to
//! a 2D axisymmetric Navier–Stokes model of the lesion.
//!
//! The library is organised by concern (see the README's architecture section):
//! - [`units`]: unit conversions at the edges (everything inside is SI);
//! - [`msgs`]: the wire contract shared by every participant (re-export of `hemocosim-msgs`);
//! - [`network1d`]: the 1D arterial network solver (LCG and MUSCL schemes, junctions, outlets).
//!
//! The library has no unsafe code; all of it lives in the FMU crate.
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub use hemocosim_msgs as msgs;

pub mod network1d;
pub mod units;
