//! The coupling driver: explicit or implicit windows over two participants.

use super::accel::{Accelerator, AcceleratorKind, Convergence};
use serde::{Deserialize, Serialize};
use std::ops::Range;

/// Interface data of one window, linear in time between its two ends: how a subcycling
/// participant reads its partner's data at its own time steps.
#[derive(Debug, Clone, PartialEq)]
pub struct WindowInterpolant {
    /// Window start [s].
    pub t0: f64,
    /// Window end [s].
    pub t1: f64,
    /// Data at `t0`.
    pub start: Vec<f64>,
    /// Data at `t1`.
    pub end: Vec<f64>,
}

impl WindowInterpolant {
    /// Window length [s].
    pub fn dt(&self) -> f64 {
        self.t1 - self.t0
    }

    /// Component `i` at time `t` (clamped to the window).
    pub fn at(&self, i: usize, t: f64) -> f64 {
        self.at_fraction(i, ((t - self.t0) / (self.t1 - self.t0)).clamp(0.0, 1.0))
    }

    /// Component `i` at the fraction `w` ∈ [0, 1] of the window: what a participant that
    /// subcycles `n` steps reads at step `j` with `w = j / n` (exact at the window's end).
    pub fn at_fraction(&self, i: usize, w: f64) -> f64 {
        self.start[i] + w * (self.end[i] - self.start[i])
    }
}

/// One side of a coupling: advances over a window given the partner's data, and can save and
/// restore its state for implicit iterations.
pub trait Participant {
    /// A saved state.
    type Checkpoint;
    /// Why advancing failed.
    type Error: std::error::Error + Send + Sync + 'static;

    /// Advances from `input.t0` to `input.t1` reading the partner's data from `input`, and writes
    /// this participant's interface data at `t1` into `output`.
    fn advance(&mut self, input: &WindowInterpolant, output: &mut [f64])
        -> Result<(), Self::Error>;
    /// Saves the state at the start of a window.
    fn checkpoint(&self) -> Self::Checkpoint;
    /// Returns to a saved state.
    fn restore(&mut self, checkpoint: &Self::Checkpoint);
}

/// Serial explicit or implicit coupling.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(tag = "scheme", rename_all = "kebab-case", deny_unknown_fields)]
pub enum CouplingScheme {
    /// First participant, then second, once per window (the default).
    #[default]
    Explicit,
    /// Repeat each window until the interface data converge.
    Implicit {
        /// Fixed-point acceleration.
        accelerator: AcceleratorKind,
        /// Convergence test.
        convergence: Convergence,
    },
}

/// What one window took.
#[derive(Debug, Clone, PartialEq)]
pub struct WindowStats {
    /// Iterations (1 for explicit coupling).
    pub iterations: u32,
    /// Relative residual per group at acceptance (empty for explicit coupling).
    pub residuals: Vec<f64>,
    /// Relaxation factor of the last update.
    pub omega: f64,
}

/// One implicit iteration, as passed to the observer of [`Coupler::step_observed`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IterationReport<'a> {
    /// Iteration index within the window, from 1.
    pub iteration: u32,
    /// Relative residual per component group (dimensionless).
    pub residuals: &'a [f64],
    /// Relaxation factor of the accelerator's last update (dimensionless).
    pub omega: f64,
    /// Whether this iteration is accepted.
    pub converged: bool,
}

/// Why a window failed.
#[derive(Debug, thiserror::Error)]
pub enum CouplingError {
    /// A participant failed to advance.
    #[error("{participant} failed in the window ending at t = {t:.6} s: {source}")]
    Participant {
        /// Its name.
        participant: &'static str,
        /// Window end [s].
        t: f64,
        /// The participant's error.
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// The implicit iterations did not converge.
    #[error("coupling did not converge in the window ending at t = {t:.6} s after {iterations} iterations: relative residuals {residuals:?}")]
    NotConverged {
        /// Window end [s].
        t: f64,
        /// Iterations done.
        iterations: u32,
        /// Residual per group.
        residuals: Vec<f64>,
    },
    /// Interface data became NaN or infinite.
    #[error("interface data of {participant} are not finite in the window ending at t = {t:.6} s")]
    NonFinite {
        /// Who produced them.
        participant: &'static str,
        /// Window end [s].
        t: f64,
    },
}

/// Couples a first participant `A` (receives `x`, answers `y`) and a second `B` (receives `y`,
/// answers `x̃`). The fixed point is sought on `x`.
#[derive(Debug)]
pub struct Coupler {
    scheme: CouplingScheme,
    accel: Option<Accelerator>,
    names: [&'static str; 2],
    groups: Vec<Range<usize>>,
    x_in: WindowInterpolant,
    y_in: WindowInterpolant,
    x_tilde: Vec<f64>,
    x_next: Vec<f64>,
}

impl Coupler {
    /// A coupler with initial interface data `x0` (for A) and `y0` (for B); `groups` split `x`
    /// into the component groups judged separately for convergence.
    pub fn new(
        scheme: CouplingScheme,
        names: [&'static str; 2],
        x0: Vec<f64>,
        y0: Vec<f64>,
        groups: &[Range<usize>],
    ) -> Self {
        let accel = match &scheme {
            CouplingScheme::Explicit => None,
            CouplingScheme::Implicit { accelerator, .. } => Some(Accelerator::new(*accelerator)),
        };
        let nx = x0.len();
        let interp = |v: Vec<f64>| WindowInterpolant {
            t0: 0.0,
            t1: 0.0,
            start: v.clone(),
            end: v,
        };
        Self {
            scheme,
            accel,
            names,
            groups: groups.to_vec(),
            x_in: interp(x0),
            y_in: interp(y0),
            x_tilde: vec![0.0; nx],
            x_next: vec![0.0; nx],
        }
    }

    /// The latest interface data for A (`x`) at the last accepted window's end.
    pub fn x(&self) -> &[f64] {
        &self.x_in.end
    }

    /// The latest interface data for B (`y`).
    pub fn y(&self) -> &[f64] {
        &self.y_in.end
    }

    fn check(&self, who: usize, v: &[f64], t: f64) -> Result<(), CouplingError> {
        if v.iter().all(|x| x.is_finite()) {
            Ok(())
        } else {
            Err(CouplingError::NonFinite {
                participant: self.names[who],
                t,
            })
        }
    }

    /// Advances both participants over `[t, t + dt]`.
    pub fn step<A: Participant, B: Participant>(
        &mut self,
        a: &mut A,
        b: &mut B,
        t: f64,
        dt: f64,
    ) -> Result<WindowStats, CouplingError> {
        self.step_observed(a, b, t, dt, |_| {})
    }

    /// [`Coupler::step`], calling `observe` after every implicit iteration with its index,
    /// residuals and relaxation (how residuals and iteration counts get logged). Explicit
    /// windows call it never.
    pub fn step_observed<A: Participant, B: Participant>(
        &mut self,
        a: &mut A,
        b: &mut B,
        t: f64,
        dt: f64,
        mut observe: impl FnMut(&IterationReport<'_>),
    ) -> Result<WindowStats, CouplingError> {
        let t1 = t + dt;
        // The new window starts where the last one ended.
        for w in [&mut self.x_in, &mut self.y_in] {
            w.t0 = t;
            w.t1 = t1;
            w.start.copy_from_slice(&w.end);
        }
        let names = self.names;
        let fail_a = |e: A::Error| CouplingError::Participant {
            participant: names[0],
            t: t1,
            source: Box::new(e),
        };
        let fail_b = |e: B::Error| CouplingError::Participant {
            participant: names[1],
            t: t1,
            source: Box::new(e),
        };
        match &self.scheme {
            CouplingScheme::Explicit => {
                // A sees x held constant over the window; B sees y linear in time.
                a.advance(&self.x_in, &mut self.y_in.end).map_err(fail_a)?;
                self.check(0, &self.y_in.end, t1)?;
                b.advance(&self.y_in, &mut self.x_in.end).map_err(fail_b)?;
                self.check(1, &self.x_in.end, t1)?;
                Ok(WindowStats {
                    iterations: 1,
                    residuals: Vec::new(),
                    omega: 1.0,
                })
            }
            CouplingScheme::Implicit { convergence, .. } => {
                let conv = convergence.clone();
                let accel = self
                    .accel
                    .as_mut()
                    .expect("implicit coupling has an accelerator");
                let (ca, cb) = (a.checkpoint(), b.checkpoint());
                let mut residuals = Vec::new();
                for k in 1..=conv.max_iterations {
                    if k > 1 {
                        a.restore(&ca);
                        b.restore(&cb);
                    }
                    a.advance(&self.x_in, &mut self.y_in.end).map_err(fail_a)?;
                    if !self.y_in.end.iter().all(|v| v.is_finite()) {
                        return Err(CouplingError::NonFinite {
                            participant: names[0],
                            t: t1,
                        });
                    }
                    b.advance(&self.y_in, &mut self.x_tilde).map_err(fail_b)?;
                    if !self.x_tilde.iter().all(|v| v.is_finite()) {
                        return Err(CouplingError::NonFinite {
                            participant: names[1],
                            t: t1,
                        });
                    }
                    residuals = conv.residuals(&self.x_in.end, &self.x_tilde, &self.groups);
                    let converged = residuals.iter().all(|r| *r <= conv.rel_tol);
                    observe(&IterationReport {
                        iteration: k,
                        residuals: &residuals,
                        omega: accel.omega(),
                        converged,
                    });
                    if converged {
                        // Accept the participants' states as they are (both advanced with x_k,
                        // consistent with x̃_k to the tolerance); x̃_k seeds the next window.
                        self.x_in.end.copy_from_slice(&self.x_tilde);
                        let omega = accel.omega();
                        accel.end_window();
                        return Ok(WindowStats {
                            iterations: k,
                            residuals,
                            omega,
                        });
                    }
                    self.x_next.copy_from_slice(&self.x_in.end);
                    accel.update(&mut self.x_next, &self.x_tilde);
                    self.x_in.end.copy_from_slice(&self.x_next);
                }
                Err(CouplingError::NotConverged {
                    t: t1,
                    iterations: conv.max_iterations,
                    residuals,
                })
            }
        }
    }
}
