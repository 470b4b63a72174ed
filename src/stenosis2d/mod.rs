//! The 2D axisymmetric lesion model: incompressible Navier–Stokes in (r, z) with four blood
//! rheologies, smooth and irregular lesions, steady and pulsatile (seed paper, section 2.2).
//!
//! Stages: a [`LesionSpec`] (validated SI: geometry, blood, flow, mesh, solver, outputs; read
//! from a TOML case file by [`CaseFile`] or built directly) → [`LesionSpec::model`]: the
//! [`geometry::Vessel`] gives R(z), [`mesh::Mesh`] builds a wall-fitted P2 mesh and
//! [`LesionModel`] sets up the Taylor–Hood pattern and boundary data → a [`Simulation`] (model,
//! [`LesionSolver`] and [`LesionState`]) solves the steady flow (Newton with flow continuation)
//! and advances one BDF2 step at a time, or runs a periodic waveform → [`output`] writes
//! `summary.json` ([`Summary`]), the series and VTK files. [`Case`] is the `hemocosim local2d`
//! runner over these.
//!
//! Stepping, as the coupling and the FMU use it:
//! ```text
//! let spec = LesionSpec { vessel, rheology, ..LesionSpec::default() };
//! spec.validate()?;
//! let model = spec.model(&spec.mesh)?;
//! let mut sim = Simulation::new(model, dt, spec.newton, spec.par())?;
//! sim.start_steady(q0, p_out0, t0)?;   // the initial condition
//! let mut saved = sim.checkpoint();    // checkpoint (FMU get state) …
//! sim.checkpoint_into(&mut saved);     // … and again without allocating
//! let rep = sim.step(q, p_out)?;       // one BDF2 step to t + dt
//! rep.outputs.dp; rep.ddp_dq; rep.to_response(step, iteration); // msgs::LesionResponse
//! sim.restore(&saved);                 // restore (implicit iteration)
//! ```
//! A failed step leaves the state unchanged and reports time and residual.

// Numerical kernels index several arrays with one loop variable, and `!(x > 0.0)` is the
// deliberate NaN-rejecting form of a range check.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]

pub mod anderson;
pub mod assembly;
pub mod case;
pub mod file;
pub mod geometry;
pub mod grid_study;
pub mod lu;
pub mod mesh;
pub mod model;
pub mod output;
pub mod predictor;
pub mod rheology;
pub mod simulation;
pub mod solver;
pub mod spec;
pub mod summary;
pub mod waveform;
pub mod womersley;

pub use case::{Case, CaseResult, RunError};
pub use file::{CaseError, CaseFile, IrregularityReference};
pub use geometry::{LesionShape, SeverityKind, Vessel};
pub use mesh::{GradedSpec, Mesh, MeshSpec, UniformSpec};
pub use model::{InletProfile, LesionModel, LesionState, Outputs};
pub use rheology::Rheology;
pub use simulation::{PeriodicResult, PeriodicRun, Periodicity, Simulation};
pub use solver::{LesionSolver, NewtonParams, SolveError, StepReport};
pub use spec::{Flow, InletSpec, LesionSpec, SpecError};
pub use summary::{MinimalLumen, Summary, TimeSample};
pub use waveform::{Waveform, WaveformError};
