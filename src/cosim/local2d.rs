//! The 2D side of a coupled run: answers every interface state with a lesion response.
//!
//! The loop, per received [`InterfaceState`]:
//! 1. [`flags::FINAL`]: send the last step's [`StepTiming`], answer with the last response
//!    flagged `FINAL`, stop;
//! 2. the very first state: solve the steady lesion at its flow and distal pressure (the
//!    initial condition at the window start);
//! 3. iteration 0 of a new step: the previous step is accepted — send its timing, checkpoint the
//!    state, and take the previous state's values as this window's start;
//!    [`flags::RESTORED`]: restore the checkpoint (another implicit iteration of the window);
//! 4. step the solver `window / Δt_2d` times, reading flow and outlet (distal) pressure
//!    linearly in time between the window's start and end (subcycling,
//!    [`WindowInterpolant::at_fraction`] over the interface vector of [`super::interface`]);
//! 5. answer with [`StepReport::to_response`](crate::stenosis2d::StepReport::to_response).
//!
//! Each accepted step's state is checked against the domain: the recirculation past the lesion
//! must reattach before the 2D outlet. The longest reattachment and the steps at which the
//! recirculation reached the outlet are in the [`Local2dReport`], and the latter is a warning
//! at the end of the run (lengthen `lesion.downstream_d`).

use super::interface::{InterfaceSample, Y_LEN, Y_P_DISTAL, Y_Q};
use super::pacing::Heartbeat;
use super::scenario::Scenario;
use super::setup;
use super::CosimError;
use crate::coupling::WindowInterpolant;
use crate::msgs::{flags, InterfaceState, LesionResponse, Participant, StepTiming};
use crate::transport::Link;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// What the 2D side did.
#[derive(Debug, Clone, PartialEq)]
pub struct Local2dReport {
    /// States answered (exchanges, the closing one included).
    pub exchanges: u64,
    /// Coupling steps completed.
    pub steps: u64,
    /// 2D time steps taken (restored iterations included).
    pub solver_steps: u64,
    /// Restores of the checkpoint.
    pub restores: u64,
    /// Unknowns of the 2D model.
    pub dofs: usize,
    /// The longest reattachment past the lesion centre over the accepted steps / D (None:
    /// no recirculation that reattaches).
    pub reattachment_max_d: Option<f64>,
    /// Accepted steps whose recirculation reached the 2D outlet (no reattachment inside).
    pub recirculation_at_outlet_steps: u64,
    /// The 2D outlet past the lesion centre / D.
    pub outlet_d: f64,
    /// Newton iterations of the 2D steps (the steady start excluded).
    pub newton_iterations: u64,
    /// Numeric LU factorisations of the 2D steps.
    pub factorizations: u64,
    /// Time of the 2D solver in assembly, numeric LU and triangular solves [s] (the steady
    /// start included).
    pub time_assembly_s: f64,
    /// See `time_assembly_s`.
    pub time_factor_s: f64,
    /// See `time_assembly_s`.
    pub time_solve_s: f64,
}

impl Local2dReport {
    /// Checks the accepted state `x` of `sim`: where its recirculation reattaches.
    fn check_recirculation(&mut self, sim: &crate::stenosis2d::Simulation) {
        let model = sim.model();
        let d = model.vessel.diameter();
        let zc = model.vessel.lesion_centre();
        match model.separation(&sim.state().x) {
            (Some(_), None) => self.recirculation_at_outlet_steps += 1,
            (_, Some(r)) => {
                let r = (r - zc) / d;
                self.reattachment_max_d = Some(self.reattachment_max_d.map_or(r, |m| m.max(r)));
            }
            _ => {}
        }
    }

    /// The end-of-run warning when the recirculation reached the outlet.
    fn warn_recirculation(&self) {
        if self.recirculation_at_outlet_steps > 0 {
            tracing::warn!(
                "the recirculation past the lesion reached the 2D outlet ({:.1} D past the lesion centre) at {} of {} coupling steps: the 2D answer depends on the outlet condition there; lengthen lesion.downstream_d",
                self.outlet_d,
                self.recirculation_at_outlet_steps,
                self.steps
            );
        }
    }
}

/// Runs the 2D side of scenario `s` over `link` until the 1D side sends [`flags::FINAL`],
/// the partner is lost, a time-out passes or `stop` is set.
pub fn run_local2d<L: Link>(
    link: L,
    s: &Scenario,
    stop: &AtomicBool,
) -> Result<Local2dReport, CosimError> {
    super::run_participant(link, s, stop, serve)
}

fn serve<L: Link>(
    link: &mut L,
    s: &Scenario,
    stop: &AtomicBool,
) -> Result<Local2dReport, CosimError> {
    // Handshake first so that the 1D side learns early that we exist; then build the model
    // while it warms up.
    link.handshake(s.transport.handshake_timeout())?;
    let mut sim = setup::lesion_simulation(s)?;
    let substeps = s.substeps_2d();
    // The 2D steps of one cardiac cycle: the predictor's guess one cycle before is the state
    // this many steps back.
    let per_cycle = u64::from(substeps) * setup::windows_per_cycle(s)?;
    let mut predictor = s.lesion.predictor.then(|| sim.predictor());
    let timeout = s.transport.exchange_timeout();
    let mut report = Local2dReport {
        exchanges: 0,
        steps: 0,
        solver_steps: 0,
        restores: 0,
        dofs: sim.model().dofs(),
        reattachment_max_d: None,
        recirculation_at_outlet_steps: 0,
        outlet_d: {
            let v = &sim.model().vessel;
            (v.length() - v.lesion_centre()) / v.diameter()
        },
        newton_iterations: 0,
        factorizations: 0,
        time_assembly_s: 0.0,
        time_factor_s: 0.0,
        time_solve_s: 0.0,
    };
    let mut started = false;
    let mut checkpoint = sim.checkpoint();
    // The interface vector at the window start and end; `last_end`: the end of the last state
    // received (the next window's start).
    let mut window = WindowInterpolant {
        t0: 0.0,
        t1: 0.0,
        start: vec![0.0; Y_LEN],
        end: vec![0.0; Y_LEN],
    };
    let mut last_end = [0.0; Y_LEN];
    let mut last = LesionResponse::default();
    let mut timing = StepTiming {
        participant: Participant::Local2d,
        ..Default::default()
    };
    let mut current_step: Option<u64> = None;
    let mut heartbeat = Heartbeat::new();
    loop {
        if stop.load(Ordering::Relaxed) {
            return Err(CosimError::Interrupted);
        }
        let wait = Instant::now();
        let msg: InterfaceState = link.recv(timeout)?;
        let waited = wait.elapsed().as_nanos() as u64;
        report.exchanges += 1;
        if msg.flags & flags::FINAL != 0 {
            if current_step.is_some() {
                timing.exchange_ns += waited;
                link.send(&timing)?;
                report.steps += 1;
                report.check_recirculation(&sim);
            }
            report.warn_recirculation();
            let solver = sim.solver();
            report.time_assembly_s = solver.time_assembly;
            report.time_factor_s = solver.time_factor;
            report.time_solve_s = solver.time_solve;
            let mut r = last;
            r.step = msg.step;
            r.iteration = msg.iteration;
            r.flags |= flags::FINAL;
            link.send(&r)?;
            return Ok(report);
        }
        let solve = Instant::now();
        if !started {
            let t0 = msg.time_s - msg.dt_s;
            sim.start_steady_or_partial(msg.q_in_m3_s, msg.p_distal_pa, t0)
                .map_err(|source| CosimError::Solve2d { source })?;
            last_end = InterfaceSample::from_state(&msg).to_y();
            started = true;
        }
        if msg.iteration == 0 && current_step != Some(msg.step) {
            if current_step.is_some() {
                link.send(&timing)?;
                report.steps += 1;
                report.check_recirculation(&sim);
            }
            timing = StepTiming {
                step: msg.step,
                participant: Participant::Local2d,
                ..Default::default()
            };
            current_step = Some(msg.step);
            sim.checkpoint_into(&mut checkpoint);
            window.start.copy_from_slice(&last_end);
        } else if msg.flags & flags::RESTORED != 0 {
            sim.restore(&checkpoint);
            report.restores += 1;
        }
        timing.exchange_ns += waited;
        timing.iterations = msg.iteration + 1;
        window.t0 = msg.time_s - msg.dt_s;
        window.t1 = msg.time_s;
        window
            .end
            .copy_from_slice(&InterfaceSample::from_state(&msg).to_y());
        let mut rep = None;
        for j in 1..=substeps {
            let w = f64::from(j) / f64::from(substeps);
            let q = window.at_fraction(Y_Q, w);
            let p = window.at_fraction(Y_P_DISTAL, w);
            let k = msg.step * u64::from(substeps) + u64::from(j - 1);
            let (cycle, slot) = ((k / per_cycle) as u32, (k % per_cycle) as usize);
            let step = match predictor.as_mut() {
                Some(pr) => sim.step_predicted(q, p, pr, cycle, slot),
                None => sim.step(q, p),
            };
            rep = Some(step.map_err(|source| CosimError::Solve2d { source })?);
            report.solver_steps += 1;
            if let Some(r) = &rep {
                report.newton_iterations += u64::from(r.stats.iterations);
                report.factorizations += u64::from(r.stats.factorizations);
            }
        }
        last_end.copy_from_slice(&window.end);
        let rep = rep.expect("at least one 2D step per window");
        let mut r = rep.to_response(msg.step, msg.iteration);
        r.time_s = msg.time_s;
        timing.solve_ns += solve.elapsed().as_nanos() as u64;
        link.send(&r)?;
        last = r;
        heartbeat.tick(link)?;
    }
}
