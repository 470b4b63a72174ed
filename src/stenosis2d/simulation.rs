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
//! the waveform, whole cycles of equal steps, and the samples of the last two cycles, from which
//! [`PeriodicResult`] gives the last cycle's series and the cycle-to-cycle change (periodicity).

use super::model::{LesionModel, LesionState, Outputs};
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

    /// One time step of `dt` to inflow `q` [m³/s] and outlet pressure `p_out` [Pa] at the new
    /// time. On error the state is unchanged.
    pub fn step(&mut self, q: f64, p_out: f64) -> Result<StepReport, SolveError> {
        self.solver.step(&self.model, &mut self.state, q, p_out)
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
        self.solver = LesionSolver::new(&self.model, dt, self.newton, self.par)?;
        Ok(())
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

    /// Runs the periodic waveform `w`: the steady solution at `run.t_start`, then
    /// `run.cycles × run.steps_per_cycle` steps of `w.period / run.steps_per_cycle`, each to the
    /// waveform's flow and outlet pressure at its time `t_start + k·dt` (k counted from the
    /// start). Keeps the samples of the last two cycles, the step totals and the last ∂ΔP/∂Q.
    pub fn run_periodic(
        &mut self,
        w: &Waveform,
        run: &PeriodicRun,
    ) -> Result<PeriodicResult, SolveError> {
        let n = run.steps_per_cycle;
        let dt = w.period / f64::from(n);
        self.set_dt(dt);
        let (q0, p0) = w.at(run.t_start);
        let steady = self.start_steady(q0, p0, run.t_start)?;
        let mut iterations = u64::from(steady.iterations);
        let mut factorizations = u64::from(steady.factorizations);
        let start = TimeSample::new(run.t_start, q0, &self.outputs(), steady.iterations);
        // Two cycle buffers, the current and the previous, sized once; each starts with the
        // sample that ends the cycle before (the steady start for the first).
        let mut cur = Vec::with_capacity(n as usize + 1);
        let mut prev = Vec::with_capacity(n as usize + 1);
        cur.push(start);
        let mut ddp_dq = None;
        let mut separation = None;
        for cycle in 0..run.cycles {
            std::mem::swap(&mut cur, &mut prev);
            cur.clear();
            cur.push(prev[prev.len() - 1]);
            for k in 1..=n {
                let step = u64::from(cycle) * u64::from(n) + u64::from(k);
                let t = run.t_start + step as f64 * dt;
                let (q, p) = w.at(t);
                let rep = self.step(q, p)?;
                iterations += u64::from(rep.stats.iterations);
                factorizations += u64::from(rep.stats.factorizations);
                ddp_dq = Some(rep.ddp_dq);
                cur.push(TimeSample::new(t, q, &rep.outputs, rep.stats.iterations));
                if cycle + 1 == run.cycles && Some(k) == run.separation_step {
                    separation = Some(self.model.separation(&self.state.x));
                }
            }
        }
        let ddp_dq = match ddp_dq {
            Some(v) => v,
            None => self.ddp_dq(),
        };
        Ok(PeriodicResult {
            steady,
            last_cycle: cur,
            previous_cycle: (run.cycles >= 2).then_some(prev),
            iterations,
            factorizations,
            ddp_dq,
            separation,
        })
    }
}

/// What [`Simulation::run_periodic`] does.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeriodicRun {
    /// Time of the steady start [s]; the first cycle runs from it.
    pub t_start: f64,
    /// Cycles.
    pub cycles: u32,
    /// Steps per cycle, ≥ 1.
    pub steps_per_cycle: u32,
    /// The step of the last cycle (1 ..= `steps_per_cycle`) after which the separation and
    /// reattachment points are located ([`LesionModel::separation`]), if any.
    pub separation_step: Option<u32>,
}

/// The outcome of [`Simulation::run_periodic`].
#[derive(Debug, Clone, PartialEq)]
pub struct PeriodicResult {
    /// The steady start's solve.
    pub steady: SolveStats,
    /// The last cycle: `steps_per_cycle + 1` samples, the first the one ending the cycle
    /// before (the steady start when there is one cycle).
    pub last_cycle: Vec<TimeSample>,
    /// The cycle before, in the same layout (None with one cycle).
    pub previous_cycle: Option<Vec<TimeSample>>,
    /// Newton iterations, the steady start's included.
    pub iterations: u64,
    /// Numeric LU factorisations, the steady start's included.
    pub factorizations: u64,
    /// ∂ΔP/∂Q of the last step [Pa·s/m³].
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
        let s = spec();
        Simulation::new(s.model(&s.mesh).unwrap(), dt, s.newton, s.par()).unwrap()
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
                },
            )
            .unwrap();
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
