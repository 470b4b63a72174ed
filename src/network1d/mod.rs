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
//! ## Conventions
//! - SI inside: m, s, Pa, m³/s. β is Sherwin's, `β = (4/3)√π E h / A0` [Pa/m]; openBF's
//!   `β_openBF = β·√A0` [Pa], so openBF files are imported with their E and h0 unchanged.
//! - Stenosis severity always carries its kind, `area` or `diameter`.
//! - Reflection outlets are relative to the initial state at rest (`initial_pressure`).
//! - Probes: `<vessel>.<inlet|mid|outlet>.<p|q|a|u>`; `mid` is point (n − 1)/2.
//!
//! ## Verification (tests/network1d_*.rs)
//! Single pulse arrival within 0.3 % of L/c0 and < 0.01 % reflection at R_t = 0; R_t = 0.5 gives
//! 0.498 × the amplitude; observed order 1.9–2.0 for both schemes; LCG vs MUSCL < 0.25 % relative
//! L2 on Boileau cases 2–4; junction mass to round-off on ADAN56; Young–Tsai ΔP = 130.576 dyn/cm²
//! (svOneDSolver); resistance, Windkessel and coronary outlets reach their analytic steady states.
//!
//! ## Performance and limits
//! One global CFL time step: the shortest, stiffest segment sets Δt for the whole network. With
//! 100 points per segment the 5 mm left main of `arterial61` forces Δt ≈ 4 µs, so a cycle costs
//! minutes; a target spacing (`SolverOptions::dx`, e.g. 2 mm) is the practical setting. LCG has no
//! numerical dissipation; on very coarse grids of `arterial61` (≤ 31 points per segment) the steep
//! waves of strongly tapered arm and head vessels can drive an area negative (a reported
//! [`solver::StepError::NegativeArea`]); MUSCL is robust there.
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
