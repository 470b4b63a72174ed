//! The coupling step: how two participants agree on their interface data in each coupling window.
//!
//! A coupling window `[t, t + Δt]` is one exchange on the bus. With **serial explicit** coupling
//! (the default) each participant advances once per window with the partner's latest data. With
//! **implicit** coupling the window is repeated — both participants restore their checkpoint — until
//! the interface data stop changing: with `x` the data the first participant receives and `x̃` what
//! the second one answers, the fixed point `x = x̃(x)` is sought with an [`Accelerator`]:
//! constant under-relaxation, **Aitken** dynamic relaxation, or **IQN-ILS** (interface
//! quasi-Newton with inverse least squares, Degroote et al. 2009), the schemes of preCICE.
//!
//! The stages of one implicit window:
//! 1. checkpoint both participants ([`Participant::checkpoint`]);
//! 2. advance the first with `x_k`, the second with the first's output, giving `x̃_k`;
//! 3. measure the relative residual `‖x̃_k − x_k‖ / ‖x̃_k‖` per component group ([`Convergence`]);
//! 4. converged: accept; else `x_{k+1} = accelerate(x_k, x̃_k)`, restore both, go to 2;
//! 5. after `max_iterations`, fail with the residual reached ([`CouplingError::NotConverged`]).
//!
//! **Subcycling**: a participant may step at its own Δt inside the window; it then reads the
//! partner's data through a [`WindowInterpolant`] (linear in time between the window's ends).
//!
//! This module is transport-agnostic: the same [`Coupler`] runs two in-process participants in
//! tests and, over a transport, the 1D and 2D processes.

mod accel;
mod driver;

pub use accel::{Accelerator, AcceleratorKind, Convergence};
pub use driver::{
    Coupler, CouplingError, CouplingScheme, IterationReport, Participant, WindowInterpolant,
    WindowStats,
};
