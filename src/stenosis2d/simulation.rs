//! [`Simulation`]: the one stepping path of the 2D lesion model — the model, its solver and the
//! state together — used by the case runner, the study, the co-simulation's 2D side and the FMU.
//!
//! Stages: [`Simulation::new`] from a model and a time step → [`Simulation::start_steady`], the
//! steady solution at the first flow and outlet pressure (the initial condition) →
//! [`Simulation::step`], one BDF2 step to the flow and outlet pressure at the new time; around
//! the steps of an implicit coupling iteration, [`Simulation::checkpoint_into`] and
//! [`Simulation::restore`] save and reset the state without allocating.
//!
//! [`Simulation::run_periodic`] is the waveform runner on top: steady start at a chosen time of
//! the waveform (where no steady flow is found there, at the largest fraction of it that has
//! one: [`Simulation::start_steady_or_partial`]), whole cycles of equal steps, and the samples of the last two cycles, from which
//! [`PeriodicResult`] gives the last cycle's series, the cycle-to-cycle change and how far the
//! last cycle is from closing on its start state (periodicity).

use super::model::{LesionModel, LesionState, Outputs};
use super::predictor::Predictor;
use super::solver::{LesionSolver, NewtonParams, SolveError, SolveStats, StepReport};
use super::summary::TimeSample;
use super::waveform::Waveform;
use faer::Par;

/// A 2D lesion model with its solver and state.
#[derive(Debug)]
pub struct Simulation {
    model: LesionModel,
    solver: LesionSolver,
    state: LesionState,
    newton: NewtonParams,
    par: Par,
}

impl Simulation {
    /// Sets up the solver of `model` (symbolic LU, scratch) at time step `dt` [s] (unused by
    /// steady solves); the state is at rest at t = 0 until [`Simulation::start_steady`].
    pub fn new(
        model: LesionModel,
        dt: f64,
        newton: NewtonParams,
        par: Par,
    ) -> Result<Simulation, SolveError> {
        let solver = LesionSolver::new(&model, dt, newton, par)?;
        let state = model.zero_state(0.0);
        Ok(Simulation {
            model,
            solver,
            state,
            newton,
            par,
        })
    }

    /// Replaces the state by the steady solution at flow `q` [m³/s] and outlet pressure `p_out`
    /// [Pa] at time `t0` [s]; the next step starts the BDF history (BDF1). On error the state is
    /// unchanged.
    pub fn start_steady(&mut self, q: f64, p_out: f64, t0: f64) -> Result<SolveStats, SolveError> {
        let (state, stats) = self.solver.solve_steady(&self.model, q, p_out, t0)?;
        self.state = state;
        Ok(stats)
    }

    /// [`Simulation::start_steady`] for a run that steps on from it: where the continuation
    /// stalls, the state is the steady solution at the largest flow it reached, and the fraction
    /// of `q` that is comes back (1 when the steady flow at `q` was found). The time steps after
    /// it carry the flow to the waveform's. Only when not even the first continuation step
    /// converged is it an error (the state then unchanged).
    pub fn start_steady_or_partial(
        &mut self,
        q: f64,
        p_out: f64,
        t0: f64,
    ) -> Result<(SolveStats, f64), SolveError> {
        match self
            .solver
            .solve_steady_or_partial(&self.model, q, p_out, t0)
        {
            Ok((state, stats)) => {
                self.state = state;
                Ok((stats, 1.0))
            }
            Err(p) if p.reached > 0.0 => {
                tracing::warn!(
                    "no steady flow found at {:.3} mL/s (t = {t0} s): the run starts from the steady flow at {:.1} % of it ({})",
                    q * 1e6,
                    p.reached * 100.0,
                    p.error
                );
                self.state = p.state;
                Ok((p.stats, p.reached))
            }
            Err(p) => Err(p.error),
        }
    }

    /// One time step of `dt` to inflow `q` [m³/s] and outlet pressure `p_out` [Pa] at the new
    /// time. On error the state is unchanged.
    pub fn step(&mut self, q: f64, p_out: f64) -> Result<StepReport, SolveError> {
        self.solver.step(&self.model, &mut self.state, q, p_out)
    }

    /// [`Simulation::step`] from `predictor`'s guess for step `slot` (0-based) of cycle `cycle`
    /// (0-based) of a periodic sequence of steps; the predictor then records the converged
    /// state for the next step and the next cycle ([`super::predictor`]). The retries of a
    /// failed step start from the old state, as in [`Simulation::step`].
    pub fn step_predicted(
        &mut self,
        q: f64,
        p_out: f64,
        predictor: &mut Predictor,
        cycle: u32,
        slot: usize,
    ) -> Result<StepReport, SolveError> {
        let stats = self.advance_predicted(q, p_out, predictor, cycle, slot)?;
        Ok(StepReport {
            t: self.state.t,
            stats,
            outputs: self.model.outputs(&self.state.x),
            ddp_dq: self.solver.ddp_dq(&self.model),
        })
    }

    /// The state update of [`Simulation::step_predicted`] without its outputs and ∂ΔP/∂Q.
    fn advance_predicted(
        &mut self,
        q: f64,
        p_out: f64,
        predictor: &mut Predictor,
        cycle: u32,
        slot: usize,
    ) -> Result<SolveStats, SolveError> {
        let guess = predictor.guess(&self.state, cycle, slot);
        let stats = self
            .solver
            .advance(&self.model, &mut self.state, q, p_out, guess)?;
        predictor.record(&self.state.x, slot);
        Ok(stats)
    }

    /// An adaptive predictor for this simulation's states ([`Simulation::step_predicted`]).
    pub fn predictor(&self) -> Predictor {
        Predictor::new(true, self.model.dofs(), 2 * self.model.mesh.nodes.len())
    }

    /// A copy of the state, for [`Simulation::restore`].
    pub fn checkpoint(&self) -> LesionState {
        self.state.clone()
    }

    /// Copies the state into `saved` (no allocation once `saved` has this model's size).
    pub fn checkpoint_into(&self, saved: &mut LesionState) {
        saved.clone_from(&self.state);
    }

    /// Resets the state to `saved`, a checkpoint of this model.
    pub fn restore(&mut self, saved: &LesionState) {
        debug_assert_eq!(saved.x.len(), self.model.dofs());
        self.state.clone_from(saved);
    }

    /// Sets the time step [s]. A different step restarts the integrator: the next step is BDF1,
    /// since the BDF2 history would be at the old spacing.
    pub fn set_dt(&mut self, dt: f64) {
        if self.solver.dt != dt {
            self.solver.dt = dt;
            self.state.steps = 0;
        }
    }

    /// Sets the state's time [s] (e.g. to the importer's communication point, which substeps
    /// reach only up to rounding).
    pub fn set_time(&mut self, t: f64) {
        self.state.t = t;
    }

    /// Replaces the solver by a fresh one at time step `dt` [s]: no factorisation is kept, so the
    /// next solve starts with a new Jacobian, exactly as after [`Simulation::new`]. The state is
    /// unchanged.
    pub fn reset_solver(&mut self, dt: f64) -> Result<(), SolveError> {
        let threads = self.solver.assembly_threads;
        self.solver = LesionSolver::new(&self.model, dt, self.newton, self.par)?;
        self.solver.assembly_threads = threads;
        Ok(())
    }

    /// Sets the threads of the element assembly (at least 1); the results do not depend on it.
    pub fn set_assembly_threads(&mut self, threads: usize) {
        self.solver.assembly_threads = threads.max(1);
    }

    /// ∂ΔP/∂Q [Pa·s/m³] at the last solved state (see [`LesionSolver::ddp_dq`]).
    pub fn ddp_dq(&mut self) -> f64 {
        self.solver.ddp_dq(&self.model)
    }

    /// The outputs of the current state.
    pub fn outputs(&self) -> Outputs {
        self.model.outputs(&self.state.x)
    }

    /// The model.
    pub fn model(&self) -> &LesionModel {
        &self.model
    }

    /// The solver (time step, Newton controls, timings).
    pub fn solver(&self) -> &LesionSolver {
        &self.solver
    }

    /// The state.
    pub fn state(&self) -> &LesionState {
        &self.state
    }

    /// The time step [s].
    pub fn dt(&self) -> f64 {
        self.solver.dt
    }

    /// The current time [s].
    pub fn time(&self) -> f64 {
        self.state.t
    }

    /// The model and the state, for output.
    pub fn into_parts(self) -> (LesionModel, LesionState) {
        (self.model, self.state)
    }

    /// Runs the periodic waveform `w`: the steady solution at `run.t_start`, then cycles of
    /// `run.steps_per_cycle` steps of `w.period / run.steps_per_cycle`, each to the waveform's
    /// flow and outlet pressure at its time `t_start + k·dt` (k counted from the start):
    /// `run.cycles` of them, or fewer when [`PeriodicRun::periodic_tol`] is met. Keeps the
    /// samples of the last two cycles, the step totals and the last ∂ΔP/∂Q.
    ///
    /// With [`PeriodicRun::adaptive_predictor`], each step's Newton iteration starts from the
    /// best guess of the step before ([`super::predictor`]): near periodicity the state one
    /// period before, which is within the Newton tolerance, and the step takes one iteration.
    pub fn run_periodic(
        &mut self,
        w: &Waveform,
        run: &PeriodicRun,
    ) -> Result<PeriodicResult, SolveError> {
        let n = run.steps_per_cycle;
        let dt = w.period / f64::from(n);
        self.set_dt(dt);
        let (q0, p0) = w.at(run.t_start);
        let (steady, steady_reached) = self.start_steady_or_partial(q0, p0, run.t_start)?;
        tracing::debug!(
            iterations = steady.iterations,
            factorizations = steady.factorizations,
            continuation_steps = steady.continuation_steps,
            "2D steady start"
        );
        let mut iterations = u64::from(steady.iterations);
        let mut factorizations = u64::from(steady.factorizations);
        let start = TimeSample::new(
            run.t_start,
            q0 * steady_reached,
            &self.outputs(),
            steady.iterations,
        );
        // Two cycle buffers, the current and the previous, sized once; each starts with the
        // sample that ends the cycle before (the steady start for the first).
        let mut cur = Vec::with_capacity(n as usize + 1);
        let mut prev = Vec::with_capacity(n as usize + 1);
        cur.push(start);
        let mut separation = None;
        let nvel = 2 * self.model.mesh.nodes.len();
        let mut predictor = Predictor::new(run.adaptive_predictor, self.model.dofs(), nvel);
        let mut cycles = 0;
        let (mut start_x, mut start_x_prev) = (self.state.x.clone(), self.state.x_prev.clone());
        let mut closure = f64::NAN;
        while cycles < run.cycles {
            let cycle = cycles;
            cycles += 1;
            let cycle_start = (iterations, factorizations);
            // the state the cycle starts from, BDF2 history included (its closure below)
            start_x.copy_from_slice(&self.state.x);
            start_x_prev.copy_from_slice(&self.state.x_prev);
            std::mem::swap(&mut cur, &mut prev);
            cur.clear();
            cur.push(prev[prev.len() - 1]);
            for k in 1..=n {
                let step = u64::from(cycle) * u64::from(n) + u64::from(k);
                let t = run.t_start + step as f64 * dt;
                let (q, p) = w.at(t);
                let slot = k as usize - 1;
                let stats = self.advance_predicted(q, p, &mut predictor, cycle, slot)?;
                iterations += u64::from(stats.iterations);
                factorizations += u64::from(stats.factorizations);
                let x = &self.state.x;
                cur.push(TimeSample::new(t, q, &self.outputs(), stats.iterations));
                if Some(k) == run.separation_step {
                    separation = Some(self.model.separation(x));
                }
            }
            let x = &self.state;
            closure = (nvel..x.x.len()).fold(0.0f64, |m, i| {
                m.max((x.x[i] - start_x[i]).abs())
                    .max((x.x_prev[i] - start_x_prev[i]).abs())
            });
            let (du, u) = (0..nvel).fold((0.0f64, 0.0f64), |(d, u), i| {
                (d.max((x.x[i] - start_x[i]).abs()), u.max(x.x[i].abs()))
            });
            let change = |f: fn(&TimeSample) -> f64| {
                cur.iter()
                    .zip(&prev)
                    .fold(0.0f64, |m, (a, b)| m.max((f(a) - f(b)).abs()))
            };
            tracing::debug!(
                cycle = cycles,
                iterations = iterations - cycle_start.0,
                factorizations = factorizations - cycle_start.1,
                closure_pa = closure,
                closure_u_rel = du / u,
                change_dp_pa = if cycles >= 2 {
                    change(|s| s.dp)
                } else {
                    f64::NAN
                },
                "2D cycle"
            );
            if cycles >= 2 && run.periodic_tol.is_some_and(|tol| closure <= tol) {
                break;
            }
        }
        tracing::debug!(
            linear = predictor.used[0],
            quadratic = predictor.used[1],
            period = predictor.used[2],
            "2D step guesses"
        );
        Ok(PeriodicResult {
            steady,
            steady_reached,
            last_cycle: cur,
            previous_cycle: (cycles >= 2).then_some(prev),
            cycles,
            closure_pa: closure,
            iterations,
            factorizations,
            ddp_dq: self.ddp_dq(),
            separation,
        })
    }
}

/// What [`Simulation::run_periodic`] does.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeriodicRun {
    /// Time of the steady start [s]; the first cycle runs from it.
    pub t_start: f64,
    /// Cycles (at most, with [`PeriodicRun::periodic_tol`]).
    pub cycles: u32,
    /// Stop after a cycle (the second or later) that closes: the state at its end equals the
    /// state it started from, BDF2 history included, within this [Pa] in every pressure
    /// unknown ([`PeriodicResult::closure_pa`]). The next cycle would then repeat it: the
    /// state is a fixed point of the cycle map.
    pub periodic_tol: Option<f64>,
    /// Start each step from the linear or quadratic extrapolation or the state one period
    /// before, whichever was closest on the step before ([`super::predictor`]); off, every step
    /// starts from the linear extrapolation, as [`Simulation::step`] does.
    pub adaptive_predictor: bool,
    /// Steps per cycle, ≥ 1.
    pub steps_per_cycle: u32,
    /// The step of the cycle (1 ..= `steps_per_cycle`) after which the separation and
    /// reattachment points are located ([`LesionModel::separation`]), if any.
    pub separation_step: Option<u32>,
}

/// The outcome of [`Simulation::run_periodic`].
#[derive(Debug, Clone, PartialEq)]
pub struct PeriodicResult {
    /// The steady start's solve.
    pub steady: SolveStats,
    /// The fraction of the starting flow at which the steady start converged: 1, or less where
    /// the steady flow was not found ([`Simulation::start_steady_or_partial`]).
    pub steady_reached: f64,
    /// The last cycle: `steps_per_cycle + 1` samples, the first the one ending the cycle
    /// before (the steady start when there is one cycle).
    pub last_cycle: Vec<TimeSample>,
    /// The cycle before, in the same layout (None with one cycle).
    pub previous_cycle: Option<Vec<TimeSample>>,
    /// Cycles run.
    pub cycles: u32,
    /// How far the last cycle is from closing: the largest change of a pressure unknown
    /// between the state it started from and the state it ended in (x and the BDF2 history
    /// x(t − dt) both) [Pa].
    pub closure_pa: f64,
    /// Newton iterations, the steady start's included.
    pub iterations: u64,
    /// Numeric LU factorisations, the steady start's included.
    pub factorizations: u64,
    /// ∂ΔP/∂Q of the last step [Pa·s/m³] ([`LesionSolver::ddp_dq`] after it).
    pub ddp_dq: f64,
    /// Separation and reattachment points [m from the inlet] at
    /// [`PeriodicRun::separation_step`] of the last cycle.
    pub separation: Option<(Option<f64>, Option<f64>)>,
}

/// How much a quantity changed from the cycle before to the last.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Periodicity {
    /// Largest |f(t) − f(t − T)| over the last cycle's samples.
    pub max_change: f64,
    /// Mean of f over the last cycle's steps.
    pub mean: f64,
    /// |mean − mean of the cycle before| / |mean|.
    pub mean_change_rel: f64,
}

impl PeriodicResult {
    /// The last cycle's steps (its samples without the one it starts from).
    pub fn steps(&self) -> &[TimeSample] {
        &self.last_cycle[1..]
    }

    /// The periodicity of `f` over the last two cycles (None with one cycle).
    pub fn periodicity(&self, f: impl Fn(&TimeSample) -> f64) -> Option<Periodicity> {
        let prev = self.previous_cycle.as_ref()?;
        let max_change = self
            .last_cycle
            .iter()
            .zip(prev)
            .map(|(a, b)| (f(a) - f(b)).abs())
            .fold(0.0, f64::max);
        let mean = |c: &[TimeSample]| c[1..].iter().map(&f).sum::<f64>() / (c.len() - 1) as f64;
        let (m_cur, m_prev) = (mean(&self.last_cycle), mean(prev));
        Some(Periodicity {
            max_change,
            mean: m_cur,
            mean_change_rel: ((m_cur - m_prev) / m_cur).abs(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stenosis2d::spec::{Flow, LesionSpec};
    use crate::stenosis2d::MeshSpec;

    /// A small case: level-0 mesh, 1 D before and 3 D after the lesion.
    fn spec() -> LesionSpec {
        let mut s = LesionSpec {
            mesh: MeshSpec::level(0),
            ..LesionSpec::default()
        };
        let d = s.vessel.diameter();
        s.vessel.upstream = d;
        s.vessel.downstream = 3.0 * d;
        s.validate().unwrap();
        s
    }

    fn waveform() -> Waveform {
        let t: Vec<f64> = (0..=16).map(|k| 0.8 * f64::from(k) / 16.0).collect();
        let q = t
            .iter()
            .map(|t| 1e-6 * (1.0 + 0.4 * (2.0 * std::f64::consts::PI * t / 0.8).sin()))
            .collect();
        Waveform {
            q,
            p_out: vec![1e4; t.len()],
            period: 0.8,
            t,
        }
    }

    fn simulation(dt: f64) -> Simulation {
        simulation_with(dt, spec().newton)
    }

    /// [`simulation`] with other Newton controls.
    fn simulation_with(dt: f64, newton: NewtonParams) -> Simulation {
        let s = spec();
        Simulation::new(s.model(&s.mesh).unwrap(), dt, newton, s.par()).unwrap()
    }

    /// The waveform runner takes the same steps as the solver called directly — steady start at
    /// `t_start`, then `LesionSolver::step` to the waveform at `t_start + k·dt` — bit for bit,
    /// and its samples are those steps' outputs.
    #[test]
    fn periodic_run_equals_the_solver_called_directly() {
        let w = waveform();
        let (n, cycles, t_start) = (8u32, 2u32, 0.1);
        let dt = w.period / f64::from(n);
        let mut sim = simulation(0.0);
        let run = sim
            .run_periodic(
                &w,
                &PeriodicRun {
                    t_start,
                    cycles,
                    steps_per_cycle: n,
                    separation_step: Some(3),
                    periodic_tol: None,
                    adaptive_predictor: false,
                },
            )
            .unwrap();
        assert_eq!(run.cycles, cycles);
        let s = spec();
        let model = s.model(&s.mesh).unwrap();
        let mut solver = LesionSolver::new(&model, dt, s.newton, s.par()).unwrap();
        let (q0, p0) = w.at(t_start);
        let (mut state, stats) = solver.solve_steady(&model, q0, p0, t_start).unwrap();
        assert_eq!(run.steady, stats);
        let mut dp = Vec::new();
        let mut separation = None;
        for k in 1..=u64::from(n * cycles) {
            let (q, p) = w.at(t_start + k as f64 * dt);
            let rep = solver.step(&model, &mut state, q, p).unwrap();
            dp.push(rep.outputs.dp.to_bits());
            if k == u64::from(n + 3) {
                separation = Some(model.separation(&state.x));
            }
        }
        let last: Vec<u64> = run.steps().iter().map(|s| s.dp.to_bits()).collect();
        assert_eq!(last, dp[n as usize..]);
        let prev = run.previous_cycle.as_ref().unwrap();
        assert_eq!(prev[1].dp.to_bits(), dp[0]);
        assert_eq!(run.last_cycle[0], prev[n as usize]);
        assert_eq!(run.separation, separation);
        assert_eq!(sim.state(), &state);
        assert_eq!(run.last_cycle.len(), n as usize + 1);
        let per = run.periodicity(|s| s.dp).unwrap();
        assert!(per.max_change.is_finite() && per.mean > 0.0);
    }

    /// A steady start that stops short of the flow (here made to: one continuation step of a
    /// quarter of it) starts the run from the steady flow it reached, and the run arrives at the
    /// same periodic state as from the full steady start (a second start, the same answer): the
    /// last of 4 cycles' ΔP within 1e-4 of its largest value at every step.
    #[test]
    fn a_partial_steady_start_reaches_the_same_periodic_state() {
        let w = waveform();
        let run = PeriodicRun {
            t_start: 0.1,
            cycles: 4,
            steps_per_cycle: 16,
            separation_step: None,
            periodic_tol: None,
            adaptive_predictor: true,
        };
        let s = spec();
        let short = NewtonParams {
            first_continuation_step: 0.25,
            max_continuation: 1,
            ..s.newton
        };
        let mut sim = simulation_with(0.0, short);
        let partial = sim.run_periodic(&w, &run).unwrap();
        assert!((partial.steady_reached - 0.25).abs() < 1e-12);
        let full = simulation(0.0).run_periodic(&w, &run).unwrap();
        assert_eq!(full.steady_reached, 1.0);
        let scale = full.steps().iter().fold(0.0f64, |m, x| m.max(x.dp.abs()));
        for (a, b) in partial.steps().iter().zip(full.steps()) {
            assert!(
                (a.dp - b.dp).abs() < 1e-4 * scale,
                "ΔP {} against {}",
                a.dp,
                b.dp
            );
        }
        // with the steady start required, the same settings are an error
        let mut sim = simulation_with(0.0, short);
        let (q0, p0) = w.at(0.1);
        assert!(matches!(
            sim.start_steady(q0, p0, 0.1),
            Err(SolveError::ContinuationStalled { .. })
        ));
    }

    /// Time steps on single-precision factors (the default) against double-precision ones
    /// (second method): the same pressure drop and distal pressure at every step within the
    /// Newton step tolerance; the steady start factorises in double either way (the same solve).
    #[test]
    fn single_precision_steps_keep_the_answer() {
        let w = waveform();
        let run = PeriodicRun {
            t_start: 0.1,
            cycles: 2,
            steps_per_cycle: 16,
            separation_step: None,
            periodic_tol: None,
            adaptive_predictor: false,
        };
        let s = spec();
        assert!(s.newton.single_precision_steps);
        let double = NewtonParams {
            single_precision_steps: false,
            ..s.newton
        };
        let single = simulation(0.0).run_periodic(&w, &run).unwrap();
        let mut sim = simulation_with(0.0, double);
        let reference = sim.run_periodic(&w, &run).unwrap();
        let steps = |r: &PeriodicResult| r.steps().to_vec();
        let (a, b) = (steps(&single), steps(&reference));
        assert_eq!(single.steady, reference.steady);
        assert_eq!(a.len(), b.len());
        let scale = b.iter().fold(0.0f64, |m, s| m.max(s.dp.abs()));
        let tol = s.newton.step_tol;
        let mut differs = false;
        for (x, y) in a.iter().zip(&b) {
            assert!(
                (x.dp - y.dp).abs() <= tol * scale,
                "ΔP {} vs {}",
                x.dp,
                y.dp
            );
            assert!(
                (x.p_probe - y.p_probe).abs() <= tol * scale,
                "P_probe {} vs {}",
                x.p_probe,
                y.p_probe
            );
            differs |= x.dp != y.dp;
        }
        assert!(differs, "the two runs took the same path");
    }

    /// The adaptive predictor and the periodicity stop (second method: the same run without
    /// them, every step from the linear extrapolation): the same last cycle within the Newton
    /// tolerance, in fewer iterations, stopping at the first cycle that meets the tolerance.
    #[test]
    fn adaptive_predictor_and_periodic_stop_keep_the_answer() {
        let w = waveform();
        let base = PeriodicRun {
            t_start: 0.1,
            cycles: 4,
            steps_per_cycle: 16,
            separation_step: Some(5),
            periodic_tol: None,
            adaptive_predictor: false,
        };
        let full = simulation(0.0).run_periodic(&w, &base).unwrap();
        let fast = simulation(0.0)
            .run_periodic(
                &w,
                &PeriodicRun {
                    periodic_tol: Some(1e-3),
                    adaptive_predictor: true,
                    ..base
                },
            )
            .unwrap();
        assert!(
            fast.cycles >= 2 && fast.cycles < 4,
            "{} cycles",
            fast.cycles
        );
        assert!(fast.closure_pa <= 1e-3, "{}", fast.closure_pa);
        assert!(full.closure_pa <= 1e-3, "{}", full.closure_pa);
        // the last cycle run against the 4th of the full run: the same periodic state
        let scale = full.steps().iter().fold(0.0f64, |m, s| m.max(s.dp.abs()));
        // the Newton step tolerance (a relative update of 1e-4)
        let tol = spec().newton.step_tol;
        for (a, b) in fast.steps().iter().zip(full.steps()) {
            assert!((a.dp - b.dp).abs() <= tol * scale, "{} vs {}", a.dp, b.dp);
            let periods = (b.t - a.t) / w.period;
            assert!((periods - periods.round()).abs() < 1e-9, "same phase");
        }
        assert!(
            fast.iterations < full.iterations,
            "{} vs {}",
            fast.iterations,
            full.iterations
        );
        // the predictor alone, over all four cycles: its last cycle's steps take fewer iterations
        let pred = simulation(0.0)
            .run_periodic(
                &w,
                &PeriodicRun {
                    adaptive_predictor: true,
                    ..base
                },
            )
            .unwrap();
        let its = |r: &PeriodicResult| r.steps().iter().map(|s| s.iterations).sum::<u32>();
        assert!(its(&pred) < its(&full), "{} vs {}", its(&pred), its(&full));
        for (a, b) in pred.steps().iter().zip(full.steps()) {
            assert!((a.dp - b.dp).abs() <= tol * scale);
        }
    }

    /// Restoring a checkpoint and stepping again repeats the steps bit for bit; a changed time
    /// step restarts the integrator (BDF1), an unchanged one does not.
    #[test]
    fn restore_repeats_the_steps() {
        let mut sim = simulation(0.01);
        sim.start_steady(1e-6, 1e4, 0.0).unwrap();
        sim.step(1.1e-6, 1e4).unwrap();
        let saved = sim.checkpoint();
        let a: Vec<u64> = (0..3)
            .map(|k| {
                sim.step(1.2e-6 + 1e-8 * f64::from(k), 1e4)
                    .unwrap()
                    .outputs
                    .dp
                    .to_bits()
            })
            .collect();
        sim.restore(&saved);
        assert_eq!(sim.state(), &saved);
        let b: Vec<u64> = (0..3)
            .map(|k| {
                sim.step(1.2e-6 + 1e-8 * f64::from(k), 1e4)
                    .unwrap()
                    .outputs
                    .dp
                    .to_bits()
            })
            .collect();
        assert_eq!(a, b);
        let steps = sim.state().steps;
        sim.set_dt(0.01);
        assert_eq!(sim.state().steps, steps);
        sim.set_dt(0.005);
        assert_eq!((sim.state().steps, sim.dt()), (0, 0.005));
    }

    /// A steady spec's flow is what [`Simulation::start_steady`] solves; the outputs are those of
    /// the state (ΔP = P_in − P_out by definition).
    #[test]
    fn steady_start_sets_the_state() {
        let s = spec();
        let Flow::Steady { q, p_out } = s.flow else {
            unreachable!()
        };
        let mut sim = simulation(0.0);
        let stats = sim.start_steady(q, p_out, 0.5).unwrap();
        assert!(stats.iterations >= 1);
        assert_eq!(sim.time(), 0.5);
        let o = sim.outputs();
        assert_eq!(o.dp, o.p_in - o.p_out);
        assert!(o.dp > 0.0);
    }
}
