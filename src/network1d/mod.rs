//! The 1D arterial network solver (the seed's sections 2.1.1–2.1.4).
//!
//! Blood flow in each vessel follows the 1D mass and momentum equations of Sherwin et al. (2003)
//! for the area A(x, t) and flow Q(x, t), closed by the elastic tube law
//! `p = p_ext + β(√A − √A0)` ([`tube`]; Sherwin's β, openBF's β = β·√A0). Vessels may taper and
//! carry an analytic cosine stenosis ([`vessel`]). Two interior schemes share one interface
//! ([`scheme`]): the locally conservative Galerkin scheme (LCG, Mynard & Nithiarasu 2008, the
//! seed's) and a MUSCL finite volume cross-check. Vessel ends are closed with the outgoing
//! characteristic and an inlet waveform or outlet model ([`boundary`]), an n-way junction
//! ([`junction`]) or a lumped pressure-drop element ([`lumped`]: Young–Tsai, and the external
//! lesion of the coupled interface).
//!
//! Data flow: network file ([`io`]: our TOML, or openBF YAML) or a built-in network ([`builtin`])
//! → validated [`network::Network`] → [`solver::Solver`] + [`solver::State`] →
//! [`solver::Simulation::run`] (cycles to periodic convergence, probes).
//!
//! ```
//! use hemocosim::network1d::{builtin, solver::{RunConfig, Simulation, SolverOptions}};
//! let net = builtin::by_name("boileau-aortic-bifurcation").unwrap();
//! let mut sim = Simulation::new(net, &SolverOptions { points: Some(21), ..Default::default() }).unwrap();
//! let report = sim.run(&RunConfig { max_cycles: 1, tolerance: None, samples_per_cycle: 10, probes: vec![] }, |_, _| {}).unwrap();
//! assert_eq!(report.cycles_run, 1);
//! ```

pub mod boundary;
pub mod builtin;
pub mod io;
pub mod junction;
pub mod lumped;
pub mod network;
pub mod scheme;
pub mod solver;
pub mod tube;
pub mod vessel;

pub use network::{Network, NodeId, VesselId};
pub use scheme::SchemeKind;
pub use solver::{Simulation, Solver, SolverOptions, State};
