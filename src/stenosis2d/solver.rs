//! The Newton and BDF2 solver over one [`LesionModel`]: steady solutions and pulsatile steps.
//!
//! The solver ([`LesionSolver`]) holds only scratch: the Jacobian values, the reused symbolic LU
//! and the numeric LU; the model and the [`LesionState`] are passed in, so a checkpoint is a
//! `clone` of the state and a restore is `clone_from` (no allocation).
//!
//! Steady solves (`LesionSolver::solve_steady`): Newton with continuation in the flow rate from
//! Stokes flow, the continuation step growing after easy solves and shrinking after failed ones;
//! exact Newton down to a relative update of [`STEADY_EXACT_UPDATE`], then the factorisation
//! kept and the iteration Anderson-accelerated.
//!
//! Stages of a pulsatile step (`LesionSolver::step`): set the inlet profile for Q and the
//! outlet traction for P_out → BDF2 history (BDF1 on the first step) → Newton iterations, each
//! an assembly into the fixed pattern and an LU solve; the numeric factorisation is kept
//! between iterations and steps (modified Newton, Anderson-accelerated over the last
//! `anderson_depth` corrections of one factorisation) while the contraction stays below
//! `refactor_ratio` → if that fails, again from the old state with a fresh Jacobian, and last
//! exact Newton with a line search → outputs (ΔP, probe, WSS) and ∂ΔP/∂Q by one extra solve with
//! the current factorisation.

use super::anderson::Anderson;
use super::assembly::{AssemblyInput, AssemblyScratch, TimeTerm};
use super::lu::{Ordering, SparseLu};
use super::model::{LesionModel, LesionState, Outputs};
use faer::Par;

mod steady;
pub use steady::{PartialSteady, CONTINUATION_EXACT_UPDATE, CONTINUATION_TOL, FIRST_STEP_REYNOLDS};

/// Steady continuation steps: an attempt whose relative update is still above
/// [`STALL_UPDATE`] after this many exact Newton iterations is abandoned and the step shortened
/// (converging attempts are below 0.05 by then: measured on the 70 % diameter lesions).
pub const STALL_ITERATIONS: u32 = 6;

/// See [`STALL_ITERATIONS`].
pub const STALL_UPDATE: f64 = 0.3;

/// Steady solves: exact Newton while the relative update is larger than this; below it the
/// factorisation is kept and the iteration Anderson-accelerated (1e-4 → 1e-2 took 8 → 7, 15 →
/// 12 and 21 → 17 factorisations on the coronary, Varghese and irregular 70 % diameter
/// benchmark cases; 1e-1 saved one more on two of them for 10–40 % more iterations).
pub const STEADY_EXACT_UPDATE: f64 = 1e-2;

/// Steady solves: past exact Newton (update ≤ [`STEADY_EXACT_UPDATE`]), refactor when an update shrinks by less
/// than this factor (a steady solve is done once; a slow linear tail costs more than a
/// factorisation: 0.7 took 19 iterations where this takes 10 on the irregular 70 % area lesion).
pub const STEADY_REFACTOR_RATIO: f64 = 0.25;

/// Newton controls.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NewtonParams {
    /// Converged when max|δu| ≤ tol · max|u| (dimensionless, > 0).
    pub tol: f64,
    /// Iterations per Newton solve (≥ 1).
    pub max_iter: u32,
    /// Steady solves: the most continuation steps in the flow rate (≥ 1).
    pub max_continuation: u32,
    /// Steady solves: the first continuation step as a fraction of the flow (0 < f ≤ 1); the
    /// step doubles after an easy solve and shrinks after a failed one.
    pub first_continuation_step: f64,
    /// Pulsatile steps: refactor the Jacobian when a modified-Newton update shrinks by less
    /// than this factor (0 < f < 1; default 0.7: on the pulsatile coronary lesion 0.5 → 0.7
    /// took 65 → 45 factorisations per 100-step cycle for 494 → 571 iterations, 0.85 more
    /// iterations than it saved).
    pub refactor_ratio: f64,
    /// Pulsatile steps: converged when max|δu| ≤ step_tol · max|u| (> 0; the BDF2 and grid
    /// errors are far larger, so this can be looser than `tol`; default 1e-4: on the
    /// pulsatile example at the default resolution, against 1e-8, it moved the summary's
    /// figures by ≤ 2.5e-7 relative (reattachment 2.1e-6), the ΔP series by 1.8e-6 and the
    /// wall shear by 3.7e-5 of their largest values; the benchmark cycle takes 2.7 Newton
    /// iterations per step, 5.0 at 1e-6 and 7.4 at 1e-8).
    pub step_tol: f64,
    /// Anderson acceleration of the modified-Newton iteration: the number of previous
    /// corrections mixed in (0 = plain modified Newton, at most [`super::anderson::MAX_ANDERSON_DEPTH`];
    /// default 4: on the benchmark's pulsatile coronary cycle 0 → 4 took 534 → 496 iterations
    /// and 39 → 28 factorisations, wall 14.9 → 12.4 s; 8 was no better).
    pub anderson_depth: u32,
    /// Pulsatile steps: factorise the Jacobian in single precision (f32 factors, half the
    /// memory traffic of a triangular solve; the residual stays in double, so the converged
    /// state is the same to the Newton tolerance). Steady solves and the retries of a step
    /// that failed factorise in double. Default true: on the benchmark's pulsatile cycle
    /// 271 → 273 iterations, 15 factorisations, triangular solves 2.40 → 1.48 s, numeric LU
    /// 3.17 → 2.76 s, wall 6.3 → 4.9 s, mean ΔP within 2.6e-8 and peak ΔP 1.1e-7 relative; on
    /// the steady irregular 70 % diameter lesion, single-precision factors took 26 → 35
    /// iterations and 13 → 18 factorisations, which is why steady solves stay in double.
    pub single_precision_steps: bool,
}

impl Default for NewtonParams {
    fn default() -> Self {
        NewtonParams {
            tol: 1e-9,
            max_iter: 25,
            max_continuation: 40,
            first_continuation_step: 1.0,
            refactor_ratio: 0.7,
            step_tol: 1e-4,
            anderson_depth: 4,
            single_precision_steps: true,
        }
    }
}

/// A nonlinear solve that did not converge.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolveError {
    /// Newton did not converge.
    #[error("the 2D solver diverged at t = {t} s (flow {q:e} m³/s): relative update {residual:e} after {iterations} Newton iterations")]
    Diverged {
        /// Time [s] (0 for steady).
        t: f64,
        /// Flow rate [m³/s] being solved for.
        q: f64,
        /// Last relative velocity update.
        residual: f64,
        /// Iterations done.
        iterations: u32,
    },
    /// The steady flow continuation could not reach the requested flow.
    #[error("the 2D solver diverged at t = {t} s: the flow continuation stalled at {pct:.2} % of the requested flow {q:e} m³/s (relative update {residual:e})", pct = .reached * 100.0)]
    ContinuationStalled {
        /// Time [s].
        t: f64,
        /// Requested flow [m³/s].
        q: f64,
        /// Fraction of the flow that converged.
        reached: f64,
        /// Relative update of the last failed attempt.
        residual: f64,
    },
    /// The sparse LU failed (singular matrix).
    #[error("the 2D linear solve failed at t = {t} s: {what}")]
    Linear {
        /// Time [s].
        t: f64,
        /// What failed.
        what: String,
    },
}

/// Statistics of one Newton solve.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct SolveStats {
    /// Newton iterations.
    pub iterations: u32,
    /// Numeric LU factorisations.
    pub factorizations: u32,
    /// Last relative velocity update.
    pub residual: f64,
    /// Continuation steps (steady).
    pub continuation_steps: u32,
}

/// Result of one pulsatile step.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct StepReport {
    /// Time at the end of the step [s].
    pub t: f64,
    /// Solve statistics.
    pub stats: SolveStats,
    /// Outputs at the end of the step.
    pub outputs: Outputs,
    /// ∂ΔP/∂Q of the step map at fixed history [Pa·s/m³].
    pub ddp_dq: f64,
}

/// Scratch and factorisations for solving a [`LesionModel`]; no allocation per step.
pub struct LesionSolver {
    /// Newton controls.
    pub newton: NewtonParams,
    /// Time step [s] of pulsatile runs.
    pub dt: f64,
    /// The LU of the Jacobian (COLAMD ordering: `benches/lu_ordering.rs` measures the others).
    lu: SparseLu,
    factored_a0: f64,
    jac: Vec<f64>,
    res: Vec<f64>,
    dx: Vec<f64>,
    hist: Vec<f64>,
    xtmp: Vec<f64>,
    /// Trial point and its residual of the damped Newton fallback.
    trial: Vec<f64>,
    trial_res: Vec<f64>,
    sens: Vec<f64>,
    dp_weights: Vec<f64>,
    /// ∂ΔP/∂Q of the current factorisation (it depends on nothing else), once computed.
    ddp_dq_of_lu: Option<f64>,
    anderson: Anderson,
    /// Threads of the element assembly (1: the calling thread only); the values do not depend
    /// on it ([`Assembler::assemble_on`](super::assembly::Assembler::assemble_on)).
    pub assembly_threads: usize,
    asm_scratch: AssemblyScratch,
    /// Cumulated time in assembly [s].
    pub time_assembly: f64,
    /// Cumulated time in numeric factorisation [s].
    pub time_factor: f64,
    /// Cumulated time in triangular solves [s].
    pub time_solve: f64,
    /// Time of the symbolic factorisation [s].
    pub time_symbolic: f64,
}

impl std::fmt::Debug for LesionSolver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LesionSolver")
            .field("dt", &self.dt)
            .field("newton", &self.newton)
            .field("unknowns", &self.res.len())
            .finish_non_exhaustive()
    }
}

impl LesionSolver {
    /// Builds the solver: symbolic LU of the pattern (once), scratch sized up front.
    pub fn new(
        model: &LesionModel,
        dt: f64,
        newton: NewtonParams,
        par: Par,
    ) -> Result<LesionSolver, SolveError> {
        let p = &model.asm.pattern;
        let t0 = std::time::Instant::now();
        let lu = SparseLu::new(&p.col_ptr, &p.row_idx, &Ordering::Colamd, par).map_err(|e| {
            SolveError::Linear {
                t: 0.0,
                what: format!("symbolic LU: {e}"),
            }
        })?;
        let time_symbolic = t0.elapsed().as_secs_f64();
        let n = p.n;
        let mut dp_weights = vec![0.0; n];
        model
            .asm
            .section_pressure_weights(&model.mesh, false, 1.0, &mut dp_weights);
        model
            .asm
            .section_pressure_weights(&model.mesh, true, -1.0, &mut dp_weights);
        Ok(LesionSolver {
            newton,
            dt,
            lu,
            factored_a0: f64::NAN,
            jac: vec![0.0; p.nnz()],
            res: vec![0.0; n],
            dx: vec![0.0; n],
            hist: vec![0.0; n],
            xtmp: vec![0.0; n],
            trial: vec![0.0; n],
            trial_res: vec![0.0; n],
            sens: vec![0.0; n],
            dp_weights,
            ddp_dq_of_lu: None,
            anderson: Anderson::new(
                newton.anderson_depth as usize,
                n,
                2 * model.mesh.nodes.len(),
            ),
            assembly_threads: 1,
            asm_scratch: AssemblyScratch::default(),
            time_assembly: 0.0,
            time_factor: 0.0,
            time_solve: 0.0,
            time_symbolic,
        })
    }

    /// Factorises in single (`true`) or double precision from the next factorisation on;
    /// switching drops the held factorisation.
    fn use_single_precision(&mut self, single: bool) {
        if self.lu.is_single_precision() != single {
            self.lu.set_single_precision(single);
            self.ddp_dq_of_lu = None;
        }
    }

    fn factor(&mut self, t: f64) -> Result<(), SolveError> {
        let t0 = std::time::Instant::now();
        self.ddp_dq_of_lu = None;
        self.lu.factor(&self.jac).map_err(|e| SolveError::Linear {
            t,
            what: e.to_string(),
        })?;
        self.time_factor += t0.elapsed().as_secs_f64();
        Ok(())
    }

    fn solve_in_place(&mut self, rhs: &mut [f64]) {
        let t0 = std::time::Instant::now();
        self.lu.solve_in_place(rhs);
        self.time_solve += t0.elapsed().as_secs_f64();
    }

    /// One Newton solve of the (steady if `a0 = 0`) system at flow `q`, outlet pressure
    /// `p_out`, time `t`, starting from `x`, to a relative update of `tol`. `force_jac`:
    /// refactor at the first iteration. `steady_exact`: a steady solve, exact Newton while the
    /// update is above it (then the tail's refactor ratio, and continuation steps that stall are
    /// given up early); None: a time step's modified Newton.
    #[allow(clippy::too_many_arguments)]
    fn newton(
        &mut self,
        model: &LesionModel,
        x: &mut [f64],
        q: f64,
        p_out: f64,
        t: f64,
        a0: f64,
        force_jac: bool,
        steady_exact: Option<f64>,
        tol: f64,
    ) -> Result<SolveStats, SolveError> {
        model.set_dirichlet(x, q, t);
        let nvel = 2 * model.mesh.nodes.len();
        let mut stats = SolveStats::default();
        let mut need_jac = force_jac || !self.lu.is_factored() || self.factored_a0 != a0;
        let mut prev_update = f64::INFINITY;
        let depth = self.newton.anderson_depth as usize;
        let full_newton = steady_exact.is_some();
        if self.anderson.depth != depth {
            self.anderson = Anderson::new(depth, x.len(), nvel);
        }
        self.anderson.reset();
        for it in 1..=self.newton.max_iter {
            let with_jac = need_jac;
            self.assemble_system(model, x, p_out, a0, with_jac);
            if with_jac {
                self.factor(t)?;
                self.factored_a0 = a0;
                stats.factorizations += 1;
                // a new fixed-point map: the old corrections do not belong to it
                self.anderson.reset();
            }
            let dx = self.newton_direction();
            let mut finite = true;
            let update = relative_update(&x[..nvel], &dx[..nvel]);
            if update <= tol || with_jac {
                // converged, or an exact Newton step: taken as it is
                self.anderson.record(x, &dx);
                for (xi, d) in x.iter_mut().zip(&dx) {
                    *xi += d;
                }
            } else {
                self.anderson.mix(x, &dx);
            }
            for xi in x.iter() {
                finite &= xi.is_finite();
            }
            self.dx = dx;
            stats.iterations = it;
            stats.residual = update;
            tracing::trace!(it, with_jac, update, "newton");
            if !finite || update > 1e3 {
                return Err(SolveError::Diverged {
                    t,
                    q,
                    residual: if finite { update } else { f64::INFINITY },
                    iterations: it,
                });
            }
            if update <= tol {
                return Ok(stats);
            }
            if full_newton && it >= STALL_ITERATIONS && update > STALL_UPDATE {
                // a continuation step too long for Newton's basin: give it up early (the
                // continuation shortens it) instead of spending max_iter factorisations
                return Err(SolveError::Diverged {
                    t,
                    q,
                    residual: update,
                    iterations: it,
                });
            }
            // modified Newton: keep the factorisation while it contracts well
            // steady solves: exact Newton until the update is small, then keep the last
            // factorisation (its contraction is then of the order of the update itself)
            let ratio = if full_newton {
                STEADY_REFACTOR_RATIO
            } else {
                self.newton.refactor_ratio
            };
            need_jac = steady_exact.is_some_and(|e| update > e) || update > ratio * prev_update;
            prev_update = update;
        }
        Err(SolveError::Diverged {
            t,
            q,
            residual: stats.residual,
            iterations: stats.iterations,
        })
    }

    /// The Newton convergence tolerance on the relative velocity update: `tol` for steady solves
    /// (`a0` = 0), at least `step_tol` for time steps. Shared by [`LesionSolver::newton`] and
    /// [`LesionSolver::newton_damped`].
    fn update_tolerance(&self, a0: f64) -> f64 {
        if a0 != 0.0 {
            self.newton.step_tol.max(self.newton.tol)
        } else {
            self.newton.tol
        }
    }

    /// The Newton step −J⁻¹ r with the current factorisation and residual, in the solver's `dx`
    /// buffer (taken; give it back with `self.dx = dx`).
    fn newton_direction(&mut self) -> Vec<f64> {
        let mut dx = std::mem::take(&mut self.dx);
        for (d, r) in dx.iter_mut().zip(&self.res) {
            *d = -r;
        }
        self.solve_in_place(&mut dx);
        dx
    }

    /// Assembles the residual at `x` (and the Jacobian if `with_jac`) into the solver's buffers,
    /// the Dirichlet rows replaced by identity rows with residual 0 (`x` already holds the
    /// values); the time term is BDF with leading coefficient `a0` (0: steady).
    fn assemble_system(
        &mut self,
        model: &LesionModel,
        x: &[f64],
        p_out: f64,
        a0: f64,
        with_jac: bool,
    ) {
        let t0 = std::time::Instant::now();
        let time = (a0 != 0.0).then_some(TimeTerm {
            a0,
            history: &self.hist,
        });
        let jac = with_jac.then_some(&mut self.jac[..]);
        let input = AssemblyInput {
            mesh: &model.mesh,
            phys: &model.phys,
            x,
            time,
            p_out,
        };
        model.asm.assemble_on(
            self.assembly_threads,
            &mut self.asm_scratch,
            &input,
            &mut self.res,
            jac,
        );
        for &d in &model.dirichlet {
            self.res[d] = 0.0;
        }
        if with_jac {
            for &s in &model.dir_slots {
                self.jac[s] = 0.0;
            }
            for &s in &model.dir_diag {
                self.jac[s] = 1.0;
            }
        }
        self.time_assembly += t0.elapsed().as_secs_f64();
    }

    /// Residual of the system at `x` into `res` (Dirichlet rows zeroed); returns its max norm.
    #[allow(clippy::too_many_arguments)]
    fn residual_into(
        model: &LesionModel,
        hist: &[f64],
        x: &[f64],
        p_out: f64,
        a0: f64,
        res: &mut [f64],
    ) -> f64 {
        let time = (a0 != 0.0).then_some(TimeTerm { a0, history: hist });
        model
            .asm
            .assemble(&model.mesh, &model.phys, x, time, p_out, res, None);
        for &d in &model.dirichlet {
            res[d] = 0.0;
        }
        res.iter().fold(0.0, |m, r| m.max(r.abs()))
    }

    /// Exact Newton with a backtracking line search on the residual's max norm (the step is
    /// halved, at most 6 times, until the residual decreases): the fallback of
    /// [`LesionSolver::step`] when the undamped iteration does not converge. Converged on the
    /// same relative update as [`LesionSolver::newton`], within 4 × `max_iter` iterations.
    #[allow(clippy::too_many_arguments)]
    fn newton_damped(
        &mut self,
        model: &LesionModel,
        x: &mut [f64],
        q: f64,
        p_out: f64,
        t: f64,
        a0: f64,
    ) -> Result<SolveStats, SolveError> {
        model.set_dirichlet(x, q, t);
        let nvel = 2 * model.mesh.nodes.len();
        let mut stats = SolveStats::default();
        let tol = self.update_tolerance(a0);
        for it in 1..=4 * self.newton.max_iter {
            self.assemble_system(model, x, p_out, a0, true);
            let r0 = self.res.iter().fold(0.0f64, |m, r| m.max(r.abs()));
            self.factor(t)?;
            self.factored_a0 = a0;
            stats.factorizations += 1;
            let dx = self.newton_direction();
            // converged when the full Newton step is small (then it is taken undamped)
            let full = relative_update(&x[..nvel], &dx[..nvel]);
            let mut alpha = 1.0;
            for _ in 0..=6 {
                if full <= tol {
                    break;
                }
                for ((y, xi), d) in self.trial.iter_mut().zip(x.iter()).zip(&dx) {
                    *y = xi + alpha * d;
                }
                let r = Self::residual_into(
                    model,
                    &self.hist,
                    &self.trial,
                    p_out,
                    a0,
                    &mut self.trial_res,
                );
                if r.is_finite() && r < r0 {
                    break;
                }
                alpha *= 0.5;
            }
            let mut finite = true;
            for (xi, d) in x.iter_mut().zip(&dx) {
                *xi += alpha * d;
                finite &= xi.is_finite();
            }
            self.dx = dx;
            stats.iterations = it;
            stats.residual = full;
            tracing::trace!(it, alpha, full, "damped newton");
            if !finite {
                break;
            }
            if full <= tol {
                return Ok(stats);
            }
        }
        Err(SolveError::Diverged {
            t,
            q,
            residual: stats.residual,
            iterations: stats.iterations,
        })
    }

    /// Advances `state` by one time step `dt` to flow `q` [m³/s] at the inlet and outlet
    /// pressure `p_out` [Pa] (both at the new time): BDF2 (BDF1 on the first step) with
    /// modified Newton; if that fails, again with a fresh Jacobian, and last exact Newton with
    /// a line search. On error the state is unchanged.
    pub fn step(
        &mut self,
        model: &LesionModel,
        state: &mut LesionState,
        q: f64,
        p_out: f64,
    ) -> Result<StepReport, SolveError> {
        let stats = self.advance(model, state, q, p_out, None)?;
        let outputs = model.outputs(&state.x);
        let ddp_dq = self.ddp_dq(model);
        Ok(StepReport {
            t: state.t,
            stats,
            outputs,
            ddp_dq,
        })
    }

    /// The state update of [`LesionSolver::step`] without its outputs and ∂ΔP/∂Q (which costs
    /// one more triangular solve): for runners that need the sensitivity only at the end.
    /// `guess`: the Newton iteration's starting point (default: the linear extrapolation
    /// 2 x(t) − x(t − dt), or x(t) on the first step); the retries start from x(t).
    pub fn advance(
        &mut self,
        model: &LesionModel,
        state: &mut LesionState,
        q: f64,
        p_out: f64,
        guess: Option<&[f64]>,
    ) -> Result<SolveStats, SolveError> {
        let dt = self.dt;
        let t_new = state.t + dt;
        let nvel = 2 * model.mesh.nodes.len();
        let a0 = if state.steps == 0 {
            for i in 0..nvel {
                self.hist[i] = -state.x[i] / dt;
            }
            1.0 / dt
        } else {
            for i in 0..nvel {
                self.hist[i] = (-4.0 * state.x[i] + state.x_prev[i]) / (2.0 * dt);
            }
            1.5 / dt
        };
        // predictor: the caller's, or linear extrapolation
        let mut x = std::mem::take(&mut self.xtmp);
        match guess {
            Some(g) => x.copy_from_slice(g),
            None if state.steps == 0 => x.copy_from_slice(&state.x),
            None => {
                for ((xi, a), b) in x.iter_mut().zip(&state.x).zip(&state.x_prev) {
                    *xi = 2.0 * a - b;
                }
            }
        }
        let tol = self.update_tolerance(a0);
        self.use_single_precision(self.newton.single_precision_steps);
        let r = self.newton(model, &mut x, q, p_out, t_new, a0, false, None, tol);
        let stats = match r {
            Ok(s) => s,
            Err(_) => {
                // retry from the old state with a fresh Jacobian, in double precision
                self.use_single_precision(false);
                x.copy_from_slice(&state.x);
                match self.newton(model, &mut x, q, p_out, t_new, a0, true, None, tol) {
                    Ok(s) => s,
                    Err(_) => {
                        // last resort: exact Newton with a backtracking line search on the
                        // residual (shear-thinning blood near zero flow, where the undamped
                        // iteration cycles between two states)
                        x.copy_from_slice(&state.x);
                        match self.newton_damped(model, &mut x, q, p_out, t_new, a0) {
                            Ok(s) => s,
                            Err(e) => {
                                self.xtmp = x;
                                return Err(e);
                            }
                        }
                    }
                }
            }
        };
        std::mem::swap(&mut state.x_prev, &mut state.x);
        state.x.copy_from_slice(&x);
        self.xtmp = x;
        state.t = t_new;
        state.steps += 1;
        Ok(stats)
    }

    /// The values of the last assembled Jacobian (Dirichlet rows set to identity), in the
    /// model's pattern (`model.asm.pattern`).
    pub fn jacobian(&self) -> &[f64] {
        &self.jac
    }

    /// ∂ΔP/∂Q [Pa·s/m³] at the last solved state, from the current factorisation: the
    /// Jacobian of the last exact Newton iterate (after a steady solve within a relative update
    /// of [`STEADY_EXACT_UPDATE`] of the solution: 1e-4 → 1e-2 moved the steady example's
    /// ∂ΔP/∂Q by 9e-6 relative), in a pulsatile run the modified-Newton Jacobian. One
    /// triangular solve per factorisation: the value is kept until the next one.
    pub fn ddp_dq(&mut self, model: &LesionModel) -> f64 {
        if !self.lu.is_factored() {
            return f64::NAN;
        }
        if let Some(v) = self.ddp_dq_of_lu {
            return v;
        }
        let mut s = std::mem::take(&mut self.sens);
        s.fill(0.0);
        for &(d, shape) in &model.inlet_uz {
            s[d] = shape;
        }
        let corner = 2 * model.mesh.node(0, 2 * model.mesh.nr) + 1;
        s[corner] = 0.0;
        self.solve_in_place(&mut s);
        let v = s.iter().zip(&self.dp_weights).map(|(a, b)| a * b).sum();
        self.sens = s;
        self.ddp_dq_of_lu = Some(v);
        v
    }
}

impl StepReport {
    /// The wire message answering coupling step `step`, implicit iteration `iteration`
    /// (flags: [`crate::msgs::flags::CONVERGED`]; the caller adds `FINAL`/`RESTORED`).
    pub fn to_response(&self, step: u64, iteration: u32) -> crate::msgs::LesionResponse {
        crate::msgs::LesionResponse {
            step,
            time_s: self.t,
            iteration,
            flags: crate::msgs::flags::CONVERGED,
            p_proximal_pa: self.outputs.p_in,
            dp_pa: self.outputs.dp,
            ddp_dq_pa_s_m3: self.ddp_dq,
            p_probe_pa: self.outputs.p_probe,
            wss_max_pa: self.outputs.wss_max,
            residual: self.stats.residual,
        }
    }
}

/// The relative update max|δu| / max|u + δu| of the velocities `u` by `du` (max|δu| when the
/// new velocity is zero): the convergence measure of every Newton variant here.
fn relative_update(u: &[f64], du: &[f64]) -> f64 {
    let (mut umax, mut dmax) = (0.0f64, 0.0f64);
    for (a, d) in u.iter().zip(du) {
        umax = umax.max((a + d).abs());
        dmax = dmax.max(d.abs());
    }
    if umax > 0.0 {
        dmax / umax
    } else {
        dmax
    }
}
