//! Lumped heart: a time-varying elastance left ventricle between a left atrium and the aortic
//! root, with smooth-diode mitral and aortic valves — the inlet of the arterial network, or,
//! with a three-element Windkessel, a standalone model (`hemocosim heart`).
//!
//! # Equations
//! The formulation is that of svZeroDSolver's blocks (`PRESSURE` reference → `ValveTanh` →
//! `ChamberElastanceInductor` → `ValveTanh` → load), so that the same parameters give the same
//! model there (the cross-check in `tests/python/test_heart_svzerod.py`). Unknowns: LV volume
//! V, aortic-valve flow Q_av, outflow pressure P_out (between inertance and aortic valve).
//!
//! - ventricle: P_lv = E(t)·(V − V_rest(t)), E(t) = E_min + (E_max − E_min)·A(t),
//!   V_rest(t) = V_rs + (1 − A(t))·(V_rd − V_rs), A(t) from [`Activation`] (double Hill of
//!   Stergiopulos 1996 / Mynard 2012 by default, or svZeroDSolver's half cosine);
//! - volume balance: dV/dt = Q_mv − Q_av;
//! - outflow inertance: L·dQ_av/dt = P_lv − P_out;
//! - valves ([`Valve`], svZeroDSolver `ValveTanh`, Pfaller et al. 2019):
//!   ΔP = Q·R(ΔP), R(ΔP) = R_min + (R_max − R_min)·½[1 + tanh(−kΔP)], for the mitral valve with
//!   ΔP = P_la − P_lv, Q = Q_mv, for the aortic valve with ΔP = P_out − P_ao, Q = Q_av;
//! - left atrium: constant P_la ([`Atrium`]);
//! - the aortic root: P_ao = p0 + z·Q_av ([`LinearLoad`]) at the new time level.
//!
//! # The step
//! [`HeartSolver::step`]`(&self, &mut HeartState, dt, LinearLoad) -> Result<HeartStep, _>`:
//! 1. E and V_rest at tⁿ⁺¹;
//! 2. variable-step BDF2 for dV/dt and dQ_av/dt ([`Bdf2`]; backward Euler on the first step),
//!    which is L-stable enough for the stiff valve switches (no ringing at closure);
//! 3. the implicit equations reduced to two nested scalar root searches, each by Newton steps
//!    safeguarded with bisection inside a bracket known in advance: inside, the aortic-valve
//!    drop D = P_out − P_ao for a given P_lv from (L·a₀ + z)·Q_av(D) + D = P_lv − p0 − L·h_Q
//!    (strictly increasing in D); outside, the volume V from the volume balance
//!    a₀V + h_V − Q_mv(P_la − P_lv(V)) + Q_av(D(V)) = 0 (increasing with slope ≥ a₀, hence
//!    bracketed by V* and V* − R(V*)/a₀); both converged to 1e-13 relative. A plain Newton on
//!    the coupled system can stall where a tanh valve switches; this cannot;
//! 4. the sensitivity ∂Q_av/∂p0 from the 2×2 Jacobian at the solution; the state is committed.
//!
//! # Coupling to the 1D inlet
//! The 1D network's inlet calls `step` once per time step (or once per coupling iteration,
//! restoring a copy of the `HeartState` between iterations — it is plain `Copy` data) with
//! - `LinearLoad::pressure(p_aortic)` for explicit (Dirichlet-to-Neumann) coupling: the heart
//!   returns the inflow Q_av for the given aortic pressure; or
//! - `LinearLoad { p0, z }` from the inlet's outgoing characteristic linearised about the
//!   current inlet state (z = ρc/A, p0 = p − z·Q along that characteristic): the heart then
//!   solves valve + elastance against the 1D root exactly as it does against a Windkessel, and
//!   the returned `aortic_flow` / `aortic_pressure` are the inlet boundary values.
//!
//! ```
//! use hemocosim::heart::{HeartParams, HeartSolver, HeartState, LinearLoad};
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let heart = HeartSolver::new(HeartParams::default())?; // validates once
//! let mut state = HeartState::default(); // 120 mL, at rest, t = 0
//! let (rho, c, area) = (1060.0, 5.0, 5.0e-4); // the 1D inlet: ρ [kg/m³], c [m/s], A [m²]
//! let z = rho * c / area; // characteristic impedance [Pa·s/m³]
//! for _ in 0..4000 {
//!     // the inlet's outgoing characteristic, linearised: P_ao = p0 + z·Q (here a fixed p0)
//!     let p0 = 10_000.0;
//!     let out = heart.step(&mut state, 1e-4, LinearLoad { p0, z })?;
//!     // out.aortic_flow and out.aortic_pressure are the 1D inlet's boundary values
//!     assert!((out.aortic_pressure - (p0 + z * out.aortic_flow)).abs() < 1e-6);
//! }
//! assert!((state.t - 0.4).abs() < 1e-12);
//! # Ok(()) }
//! ```
//!
//! [`HeartInlet`] (module `coupled`) does exactly this for a [`crate::network1d::Simulation`]:
//! the exact W₂ trace of the 1D step, the tangent linearisation of the inlet's pressure–flow
//! relation, Newton iterations on the interface equation, and beats with [`run_heart_driven`].
//!
//! `HeartStep::dq_dp0` lets an implicit coupling form a Newton or IQN update. Time is carried in
//! the state (`HeartState::t`); the caller's Δt may vary from step to step (BDF2 is
//! variable-step).
//!
//! # Standalone
//! [`run_to_periodic`] runs a [`HeartScenario`] (heart + [`Windkessel3`], whose BDF2 step gives
//! the exact [`LinearLoad`] of each step — one BDF2 discretisation of the whole system) beat by
//! beat until the beat indices are periodic.

mod activation;
mod coupled;
mod driven_summary;
mod params;
mod run;
mod solver;
mod windkessel;

pub use activation::Activation;
pub use coupled::{
    intramyocardial_scales, run_heart_driven, AorticHeart, CoupledError, CouplingParams, HeartBeat,
    HeartDrivenConfig, HeartDrivenReport, HeartFileError, HeartInlet, HeartInletFile,
    InletCoupling, InletStep, Intramyocardial,
};
pub use driven_summary::HeartDrivenSummary;
pub use params::{Atrium, HeartParams, ParamError, Valve, Ventricle, Windkessel3, DEFAULT_PERIOD};
pub use run::{
    run_to_periodic, BeatIndices, HeartRun, HeartScenario, HeartSummary, RunError, RunFacts,
    RunParams, Sample,
};
pub use solver::{Bdf2, HeartSolver, HeartState, HeartStep, LinearLoad, StepError};
pub use windkessel::WindkesselState;
