//! hemocosim: fractional flow reserve (FFR) and instantaneous wave-free ratio (iFR) of a stenosed
//! coronary artery from a reduced-order model — a 1D network of the whole arterial tree coupled to
//! a 2D axisymmetric Navier–Stokes model of the lesion.
//!
//! The library is organised by concern (see the README's architecture section):
//! - [`network1d`]: the 1D arterial network solver (LCG and MUSCL schemes, junctions, outlets);
//! - [`stenosis2d`]: the 2D axisymmetric lesion model (Navier–Stokes, four rheologies);
//! - [`clinical`]: FFR, iFR (wave-free window) and pressure drop from pressure waveforms;
//! - [`coupling`]: explicit and implicit (Aitken, IQN-ILS) coupling windows, subcycling;
//! - [`cosim`]: the co-simulation — 1D and 2D participants over a transport, recorded to MCAP;
//! - [`transport`]: the bus between participants, one [`transport::Link`] trait over in-process,
//!   iceoryx2 and zenoh backends;
//! - [`record`]: MCAP recording of every channel of a run, and the reader replay builds on;
//! - [`study`]: the seed's study (1D network → 2D lesion → indices; resumable job queue, one-way
//!   and two-way) and its tables, figures and summary;
//! - [`patient`]: patient-specific coronary trees: centerlines in (vmtk `.vtp`, CSV), lesions
//!   graded (QCA-like);
//! - [`heart`]: lumped heart (time-varying elastance ventricle, valves) and its Windkessel load;
//! - [`severity`]: what a stenosis severity number means (area or diameter reduction);
//! - [`units`]: unit conversions at the edges (everything inside is SI);
//! - [`msgs`]: the wire contract shared by every participant (re-export of `hemocosim-msgs`).
//!
//! The library has no unsafe code; all of it lives in the FMU crate.
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub use hemocosim_msgs as msgs;

pub mod checkup;
pub mod clinical;
pub mod cosim;
pub mod coupling;
pub mod heart;
pub mod network1d;
pub mod patient;
pub mod record;
pub mod severity;
pub mod stenosis2d;
pub mod study;
pub mod transport;
pub mod units;
