//! The local 1D network as a coupling participant ([`Net1dSide`]), with the heart that may
//! drive its inlet ([`HeartDrive`]).

use super::super::heart::RemoteHeart;
use super::super::interface::{self, InterfaceSample};
use super::super::summary::BeatRecord;
use super::super::CosimError;
use crate::coupling::Participant as CouplingParticipant;
use crate::heart::{HeartInlet, HeartState, InletCoupling};
use crate::network1d::implicit::BoxHistory;
use crate::network1d::lumped::ExternalLesion;
use crate::network1d::StepStats;
use crate::network1d::{Simulation, State};
use crate::transport::Link;
use std::time::Instant;

/// Where the heart at the 1D inlet runs.
#[derive(Debug)]
pub enum HeartKind<H: Link> {
    /// In this process.
    Local(HeartInlet),
    /// A participant of its own, over the heart link.
    Remote {
        /// The interface iteration (kept on the 1D side).
        coupling: InletCoupling,
        /// The heart's end of the exchanges.
        heart: RemoteHeart<H>,
    },
}

/// The heart at the 1D inlet, with its indices over the current and the last whole beat.
#[derive(Debug)]
pub struct HeartDrive<H: Link> {
    /// The heart and its coupling to the inlet.
    pub inlet: HeartKind<H>,
    /// The beat in progress.
    pub beat: BeatRecord,
    /// The last whole beat.
    pub last: Option<BeatRecord>,
}

/// The local 1D network as a coupling participant: advances to the window end with the 2D
/// answer's linearised ΔP(Q) on the coupled link and reports the interface state.
#[derive(Debug)]
pub struct Net1dSide<H: Link> {
    /// The network, solver and state.
    pub sim: Simulation,
    /// The heart driving the inlet, if the scenario says so.
    pub heart: Option<HeartDrive<H>>,
    /// The coupled link.
    pub link: usize,
    /// One-way: keep the network's Young–Tsai model, ignore the 2D answers.
    pub one_way: bool,
    acc: StepStats,
    /// Wall time spent in the 1D solver in the current window [ns].
    pub solve_ns: u64,
    /// 1D time steps taken.
    pub steps: u64,
    extrapolate: bool,
    q_lin_prev: Option<f64>,
}

impl<H: Link> Net1dSide<H> {
    /// The 1D participant over `sim`, coupled at `link`; `explicit` selects the extrapolated
    /// linearisation point of explicit coupling.
    pub fn new(sim: Simulation, link: usize, one_way: bool, explicit: bool) -> Self {
        Self {
            sim,
            heart: None,
            link,
            one_way,
            extrapolate: explicit,
            q_lin_prev: None,
            acc: StepStats::default(),
            solve_ns: 0,
            steps: 0,
        }
    }

    /// Advances the network (and the heart, if it drives the inlet) to `t_end` [s] in
    /// CFL-limited steps; returns the steps taken.
    pub fn advance_network(&mut self, t_end: f64, acc: &mut StepStats) -> Result<u64, CosimError> {
        let Some(h) = &mut self.heart else {
            return self
                .sim
                .advance_to(t_end, acc)
                .map_err(|source| CosimError::Step1d { source });
        };
        let sim = &mut self.sim;
        let mut steps = 0;
        while sim.state.t < t_end - 1e-12 {
            let dt = sim
                .solver
                .stable_dt(&sim.network, &sim.state)
                .min(t_end - sim.state.t);
            let (net, solver, st) = (&sim.network, &mut sim.solver, &mut sim.state);
            let r = match &mut h.inlet {
                HeartKind::Local(inlet) => inlet.step(net, solver, st, dt)?,
                HeartKind::Remote { coupling, heart } => {
                    coupling.step(heart, net, solver, st, dt)?
                }
            };
            h.beat.p_sys = h.beat.p_sys.max(r.p_inlet);
            h.beat.p_dia = h.beat.p_dia.min(r.p_inlet);
            h.beat.stroke_volume += r.heart.aortic_flow * dt;
            acc.fold(&r.stats);
            steps += 1;
        }
        Ok(steps)
    }

    /// Closes the heart's beat in progress (at a beat boundary) and starts the next.
    pub fn begin_beat(&mut self) {
        if let Some(h) = &mut self.heart {
            h.last = Some(h.beat);
            h.beat = BeatRecord::EMPTY;
        }
    }

    /// The interface state now.
    pub fn interface(&self) -> InterfaceSample {
        InterfaceSample::from_state(&self.sim.solver.interface_state(
            &self.sim.network,
            &self.sim.state,
            self.link,
        ))
    }
}

impl<H: Link> CouplingParticipant for Net1dSide<H> {
    /// The network's state, the box scheme's history (a re-stepped window continues its
    /// predictor and time weight instead of restarting them), and the heart's.
    type Checkpoint = (
        State,
        Option<BoxHistory>,
        Option<(Option<HeartState>, BeatRecord)>,
    );
    type Error = CosimError;

    fn advance(
        &mut self,
        input: &crate::coupling::WindowInterpolant,
        output: &mut [f64],
    ) -> Result<(), CosimError> {
        let t = Instant::now();
        let answer = interface::lesion_from_x(&input.end);
        let q_lin = answer.q0;
        // Explicit coupling: the answer linearises the 2D step that has just been taken; its
        // ΔP holds that step's inertial part L·(dQ/dt), which the next step does not repeat at
        // the same flow. Moving the linearisation point to the extrapolated flow
        // 2·Q_n − Q_(n−1) removes it to first order (holding Q_n instead counts it twice, and
        // the windows oscillate with a growing amplitude: ρL/(A·Δt) dominates ∂ΔP/∂Q).
        // Implicit coupling linearises the very step being iterated: no shift.
        let q0 = match (self.extrapolate, self.q_lin_prev) {
            (true, Some(prev)) => 2.0 * q_lin - prev,
            _ => q_lin,
        };
        let model = (!self.one_way).then_some(ExternalLesion { q0, ..answer });
        self.sim.solver.set_external_lesion(self.link, model);
        let mut acc = self.acc;
        self.steps += self.advance_network(input.t1, &mut acc)?;
        self.acc = acc;
        output.copy_from_slice(&self.interface().to_y());
        self.solve_ns += t.elapsed().as_nanos() as u64;
        if self.extrapolate {
            self.q_lin_prev = Some(q_lin);
        }
        Ok(())
    }

    fn checkpoint(&self) -> Self::Checkpoint {
        let heart = self.heart.as_ref().map(|h| match &h.inlet {
            HeartKind::Local(inlet) => (Some(inlet.state), h.beat),
            HeartKind::Remote { heart, .. } => {
                heart.checkpoint();
                (None, h.beat)
            }
        });
        let mut history = BoxHistory::default();
        let boxed = self.sim.solver.history(&mut history).then_some(history);
        (self.sim.state.clone(), boxed, heart)
    }

    fn restore(&mut self, checkpoint: &Self::Checkpoint) {
        self.sim.state.clone_from(&checkpoint.0);
        if let Some(history) = &checkpoint.1 {
            self.sim.solver.set_history(history);
        }
        if let (Some(h), Some((state, beat))) = (&mut self.heart, checkpoint.2) {
            match (&mut h.inlet, state) {
                (HeartKind::Local(inlet), Some(state)) => inlet.state = state,
                (HeartKind::Remote { heart, .. }, _) => heart.restore(),
                (HeartKind::Local(_), None) => {}
            }
            h.beat = beat;
        }
    }
}
