//! Steady solves of [`LesionSolver`]: Newton with continuation in the flow rate from Stokes
//! flow, a secant predictor between continuation steps, the step growing after easy solves and
//! shrinking after failed ones.

use super::{LesionSolver, SolveError, SolveStats, STEADY_EXACT_UPDATE};
use crate::stenosis2d::model::{LesionModel, LesionState};

/// Steady solves from rest: the first continuation step is cut to reach at most this throat
/// Reynolds number 4ρQ/(π D_t μ_ref) (Newton from Stokes flow converged at ≈ 350 and at ≈ 750
/// with Carreau–Yasuda blood, and failed at ≈ 870 with Newtonian blood, on 70 % lesions; each
/// failed attempt costs [`STALL_ITERATIONS`](super::STALL_ITERATIONS) factorisations).
pub const FIRST_STEP_REYNOLDS: f64 = 600.0;

/// Steady continuation: the relative update to which the steps before the last are converged
/// (each is only the next one's starting point), with exact Newton down to
/// [`CONTINUATION_EXACT_UPDATE`]. With the secant predictor between steps, this took the steady
/// starts of the study's 70 % area irregular Newtonian lesion (rest, hyperaemia) from 9 and 17
/// to 7 and 10 factorisations (the last step as before: to `tol`, exact down to
/// [`STEADY_EXACT_UPDATE`]).
pub const CONTINUATION_TOL: f64 = 1e-3;

/// See [`CONTINUATION_TOL`] (0.1 against 0.03 and [`STEADY_EXACT_UPDATE`]: 17 against 19 and
/// 20 factorisations, the same iterations, on the case there).
pub const CONTINUATION_EXACT_UPDATE: f64 = 0.1;

/// Where a steady continuation that stalled got to: the converged state at the largest flow
/// fraction reached, and why the next step failed.
#[derive(Debug)]
pub struct PartialSteady {
    /// The steady state at `reached × q`.
    pub state: LesionState,
    /// The solves so far.
    pub stats: SolveStats,
    /// The fraction of the requested flow that converged, in [0, 1).
    pub reached: f64,
    /// Why the continuation stopped ([`SolveError::ContinuationStalled`] or a linear failure).
    pub error: SolveError,
}

impl LesionSolver {
    /// Steady solution at flow `q` [m³/s] and outlet pressure `p_out` [Pa], by Newton with
    /// continuation in the flow rate from Stokes flow (the step shrinks when Newton fails).
    pub fn solve_steady(
        &mut self,
        model: &LesionModel,
        q: f64,
        p_out: f64,
        t: f64,
    ) -> Result<(LesionState, SolveStats), SolveError> {
        self.solve_steady_or_partial(model, q, p_out, t)
            .map_err(|p| p.error)
    }

    /// [`LesionSolver::solve_steady`], and when the continuation stalls, the steady state at the
    /// largest flow it reached (the start of a pulsatile run where the steady flow at the
    /// requested rate is not found: at a throat Reynolds number of ≈ 2 000 it may not exist).
    pub fn solve_steady_or_partial(
        &mut self,
        model: &LesionModel,
        q: f64,
        p_out: f64,
        t: f64,
    ) -> Result<(LesionState, SolveStats), Box<PartialSteady>> {
        let mut state = model.zero_state(t);
        let mut total = SolveStats::default();
        let mut done = 0.0f64;
        self.use_single_precision(false);
        let re = model.throat_reynolds(q);
        let mut step = if re > FIRST_STEP_REYNOLDS {
            self.newton
                .first_continuation_step
                .min(FIRST_STEP_REYNOLDS / re)
        } else {
            self.newton.first_continuation_step
        };
        let mut last_err = None;
        let mut backup = state.x.clone();
        // the solution before the last converged step and its flow fraction (the secant
        // predictor of the next step)
        let mut before = state.x.clone();
        let mut done_before = 0.0f64;
        let stalled = |done: f64, e: &Option<SolveError>| match e {
            Some(SolveError::Diverged { residual, .. }) => SolveError::ContinuationStalled {
                t,
                q,
                reached: done,
                residual: *residual,
            },
            Some(other) => other.clone(),
            None => SolveError::ContinuationStalled {
                t,
                q,
                reached: done,
                residual: f64::INFINITY,
            },
        };
        let partial = |mut state: LesionState, total: SolveStats, done: f64, error| {
            state.x_prev.copy_from_slice(&state.x);
            Box::new(PartialSteady {
                state,
                stats: total,
                reached: done,
                error,
            })
        };
        while done < 1.0 {
            if total.continuation_steps >= self.newton.max_continuation {
                let error = stalled(done, &last_err);
                return Err(partial(state, total, done, error));
            }
            total.continuation_steps += 1;
            let target = (done + step).min(1.0);
            backup.copy_from_slice(&state.x);
            if done > 0.0 {
                // secant predictor in the flow fraction
                let f = (target - done) / (done - done_before);
                for (x, b) in state.x.iter_mut().zip(&before) {
                    *x += f * (*x - b);
                }
            }
            // the steps before the last are guesses for the next: converged loosely, and
            // exact Newton only down to a loose update
            let tol = if target < 1.0 {
                CONTINUATION_TOL.max(self.newton.tol)
            } else {
                self.newton.tol
            };
            let exact = if tol >= CONTINUATION_TOL {
                CONTINUATION_EXACT_UPDATE
            } else {
                STEADY_EXACT_UPDATE
            };
            match self.newton(
                model,
                &mut state.x,
                target * q,
                p_out,
                t,
                0.0,
                true,
                Some(exact),
                tol,
            ) {
                Ok(s) => {
                    total.iterations += s.iterations;
                    total.factorizations += s.factorizations;
                    total.residual = s.residual;
                    before.copy_from_slice(&backup);
                    done_before = done;
                    done = target;
                    if s.iterations <= 8 {
                        step *= 2.0;
                    }
                }
                Err(e) => {
                    if let SolveError::Diverged { iterations, .. } = e {
                        total.iterations += iterations;
                    }
                    let linear = matches!(e, SolveError::Linear { .. });
                    last_err = Some(e);
                    state.x.copy_from_slice(&backup);
                    step *= 0.4;
                    if step < 1e-4 || linear {
                        let error = stalled(done, &last_err);
                        return Err(partial(state, total, done, error));
                    }
                }
            }
        }
        state.x_prev.copy_from_slice(&state.x);
        Ok((state, total))
    }
}
