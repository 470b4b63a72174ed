//! The 1D arterial network solver (the seed's sections 2.1.1–2.1.4).
//!
//! Blood flow in each vessel follows the 1D mass and momentum equations of Sherwin et al. (2003)
//! for the area A(x, t) and flow Q(x, t), closed by the elastic tube law
//! `p = p_ext + β(√A − √A0)` ([`tube`]; Sherwin's β, openBF's β = β·√A0). Vessels may taper and
//! carry an analytic cosine stenosis ([`vessel`]). Two explicit interior schemes share one
//! interface ([`explicit`]): the locally conservative Galerkin scheme (LCG, Mynard & Nithiarasu
//! 2008, the seed's) and a MUSCL finite volume cross-check, each vessel at its own stable time
//! step (local time stepping). A third, the implicit box scheme ([`implicit`], Preissmann), steps
//! the whole network at once with a time step set by accuracy rather than by the shortest
//! vessel's Courant number. Vessel ends are closed by the inlet or an outlet model
//! ([`boundary`]: each with its explicit solve and its box linearisation), an n-way junction
//! ([`junction`]) or a lumped pressure-drop element ([`lumped`]: Young–Tsai, and the external
//! lesion of the coupled interface).
//!
//! Data flow: network file ([`io`]: our TOML, openBF YAML, or an svOneDSolver `.in` file:
//! [`svonedsolver`]) or a built-in network ([`builtin`])
//! → validated [`network::Network`] → [`Solver`] (grids: [`grid`]; options: [`options`]) +
//! [`State`] ([`state`]) → [`Simulation::run`] ([`simulation`]: cycles to periodic convergence,
//! [`probe`]s).
//!
//! Layers point downward, each module importing only from those above it:
//! 1. data: [`tube`] (tube law, [`Blood`]), [`boundary`] (inlet and outlet models: parameters,
//!    explicit solves, box linearisations), [`lumped`], [`vessel`], [`network`],
//!    [`svonedsolver`], [`io`],
//!    [`builtin`], [`edit`] (changes to a built network);
//! 2. the discretisation and the step's data: [`options`], [`grid`], [`state`], [`probe`],
//!    [`sensor`] (clinical P_a / P_d positions);
//! 3. node conditions and schemes: [`junction`], [`explicit`], [`implicit`];
//! 4. [`solver`] (one [`Solver`] over both implementations), then [`simulation`];
//! 5. over whole runs: [`summary`] (`summary.json` of a run) and [`grid_study`] (one run per
//!    resolution).
//!
//! ## Conventions
//! - SI inside: m, s, Pa, m³/s. β is Sherwin's, `β = (4/3)√π E h / A0` [Pa/m]; openBF's
//!   `β_openBF = β·√A0` [Pa], so openBF files are imported with their E and h0 unchanged.
//! - Stenosis severity always carries its kind, `area` or `diameter`.
//! - Reflection outlets are relative to the initial state at rest (`initial_pressure`).
//! - Probes: `<vessel>.<inlet|mid|outlet>.<p|q|a|u>`; `mid` is point (n − 1)/2.
//!
//! ## Choosing a scheme
//! An explicit scheme's step is bounded by the Courant number of each vessel; at fine resolution
//! a short vessel (the 5 mm left main of `arterial61`) needs very many steps even with local time
//! stepping. The box scheme has no such bound; use it, or a target spacing
//! ([`SolverOptions::dx`]) with the explicit ones. The verification cases (single pulse, order of
//! convergence, LCG against MUSCL and the box scheme, junction mass, outlet steady states,
//! Young–Tsai against svOneDSolver) are the integration tests `tests/network1d/`.
//!
//! ```
//! use hemocosim::network1d::{builtin, RunConfig, Simulation, SolverOptions};
//! let net = builtin::by_name("boileau-aortic-bifurcation").unwrap();
//! let mut sim = Simulation::new(net, &SolverOptions { points: Some(21), ..Default::default() }).unwrap();
//! let report = sim.run(&RunConfig { max_cycles: 1, tolerance: None, samples_per_cycle: 10, probes: vec![] }, |_, _| {}).unwrap();
//! assert_eq!(report.cycles_run, 1);
//! ```

pub mod boundary;
pub mod builtin;
pub mod edit;
pub mod explicit;
pub mod grid;
pub mod grid_study;
pub mod implicit;
pub mod io;
pub mod junction;
pub mod lumped;
pub mod network;
pub mod options;
pub mod probe;
pub mod sensor;
pub mod simulation;
pub mod solver;
pub mod state;
pub mod summary;
pub mod svonedsolver;
pub mod tube;
pub mod vessel;

pub use network::{Network, NodeId, VesselId};
pub use options::{OptionsError, SchemeKind, SolverOptions, TimeStepping};
pub use probe::{Probe, Quantity, Site};
pub use simulation::{RunConfig, RunReport, Simulation};
pub use solver::Solver;
pub use state::{State, StepError, StepStats};
pub use tube::Blood;
