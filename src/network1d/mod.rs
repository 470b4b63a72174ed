//! The 1D arterial network solver (the seed's sections 2.1.1–2.1.4).
//!
//! Blood flow in each vessel follows the 1D mass and momentum equations of Sherwin et al. (2003)
//! for the area A(x, t) and flow Q(x, t), closed by the elastic tube law
//! `p = p_ext + β(√A − √A0)` ([`tube`]; Sherwin's β, openBF's β = β·√A0). Vessels may taper and
//! carry an analytic cosine stenosis ([`vessel`]). Two explicit interior schemes share one
//! interface ([`scheme`]): the locally conservative Galerkin scheme (LCG, Mynard & Nithiarasu
//! 2008, the seed's) and a MUSCL finite volume cross-check. A third, the implicit box scheme
//! ([`implicit`], Preissmann), steps the whole network at once with a time step set by accuracy
//! rather than by the shortest vessel's Courant number. With the explicit schemes vessel ends are
//! closed with the outgoing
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
//! (svOneDSolver); resistance, Windkessel and coronary outlets reach their analytic steady states;
//! local time stepping within 0.5 % of the global step on `arterial61` (LCG, 41 points) and 10⁻⁴
//! on the aortic bifurcation; Kim coronary outlets give a diastolic-dominant LAD flow. The box
//! scheme: observed order 2.0, a tapered vessel exactly at rest, within 0.25 % of LCG on Boileau
//! cases 2–4 and 0.81 % on `arterial61` at 100 points, ADAN56 periodic with junction mass 4e-16,
//! and the same outlet, coronary and Young–Tsai steady states (`tests/network1d_box.rs`).
//!
//! ## Performance and limits
//! The implicit box scheme meets the speed goal: `arterial61` at 100 points per segment runs at
//! 9.1× real time at its default Δt = 2 ms (4.8× at 1 ms), ADAN56 at 6.7×, within 0.46 % / 0.81 %
//! (pressure / flow, relative L2) of LCG on `arterial61` (see [`implicit`]).
//! With the explicit schemes each vessel runs at its own stable time step (local time stepping, see [`solver`]): for
//! `arterial61` at 100 points per segment the point updates per simulated second fall from
//! 1.37e9 (one global step of 4.45 µs set by the 5 mm left main) to 2.0e8 (the ideal without
//! power-of-two rounding: 1.5e8). Per point update, all included (junction solves at the left
//! main's ticks, stable steps, copies): LCG 17 ns (cached flux constants, no bounds checks, two
//! square roots and two divisions per point); MUSCL 40 ns. Measured on one core (CPU time per
//! 1 s cycle, `cargo bench --bench net1d`): LCG 3.42 s (0.29× real time; global step 31.6 s),
//! MUSCL 8.05 s (0.12×; global 75.9 s), ADAN56 LCG 1.10 s (0.91×), MUSCL 2.69 s (0.37×); peak
//! memory 6.7 MiB (all schemes in one process).
//! The bound: the left main alone needs 2.2e7 point updates per simulated second, so 5× real
//! time would need < 9 ns per update for it alone and 1.3 ns for the whole network with ideal
//! local steps — out of reach for an explicit scheme at 100 points in a 5 mm vessel; use the box
//! scheme, or a target spacing (`SolverOptions::dx`, e.g. 2 mm) with the explicit ones. LCG has no numerical
//! dissipation but runs three cycles of `arterial61` without a negative area at 5–31 points per
//! segment (it failed there before the outlet characteristic carried the taper term). With MUSCL
//! at 11 points per segment the stenosed proximal LAD of `arterial61`, at its own Courant number 0.45–0.9, keeps a ±5 mmHg
//! oscillation (stable at CFL 0.45 or from 21 points on). Both schemes' errors depend on the
//! Courant number at fixed Δx (LCG like Lax–Wendroff; MUSCL also at first order in Δt where
//! waves cross vessel ends, its second Runge–Kutta stage seeing the end points at the old time):
//! on `boileau-cca` at 21 points, CFL 0.9 against 0.01 differ by LCG 0.77 %, MUSCL 1.5 %
//! relative L2 of mid flow, which is what separates local from global stepping
//! (`tests/network1d_local_time_stepping.rs`).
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
pub mod edit;
pub mod implicit;
pub mod io;
pub mod junction;
pub mod lumped;
pub mod network;
pub mod scheme;
pub mod solver;
pub mod summary;
pub mod tube;
pub mod vessel;

pub use network::{Network, NodeId, VesselId};
pub use scheme::SchemeKind;
pub use solver::{Simulation, Solver, SolverOptions, State, TimeStepping};
