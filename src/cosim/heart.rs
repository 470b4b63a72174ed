//! The heart as a participant of its own on the bus (`[inlet] kind = "heart"`, `process =
//! true`): the 1D side keeps the interface iteration of [`InletCoupling::step`], and each trial
//! step of the heart is one exchange with the heart participant — a [`HeartLoad`] out, a
//! [`HeartOutput`] back — on a link of its own (run id [`RunId::heart_link`]), so that its
//! services, nodes and headers never meet the 2D side's.
//!
//! The protocol (also in `docs/heart-protocol.md`, for users writing their own heart), per 1D
//! step:
//! 1. the 1D side sends a `HeartLoad` (step, iteration 0, time, Δt, p0, z) and waits for the
//!    `HeartOutput` with the same step and iteration;
//! 2. the heart steps from its committed state against P_ao = p0 + z·Q_av and answers, keeping
//!    the result as its uncommitted answer;
//! 3. while the interface gap exceeds the tolerance, 1–2 repeat with the next iteration;
//! 4. the first load of the next step carries [`flags::COMMIT`]: the heart first keeps its last
//!    answer. Implicit coupling adds [`flags::CHECKPOINT`] (save the state) at a window start
//!    and [`flags::RESTORED`] (back to the checkpoint, the answer dropped) when a window is
//!    repeated; a load flagged [`flags::FINAL`] ends the run (answered without stepping).
//!
//! [`RemoteHeart`] is the 1D side's end, an [`AorticHeart`] like the local heart, so the 1D
//! numbers are the same bit for bit; [`run_heart`] is the heart participant's loop.

use super::pacing::Heartbeat;
use super::scenario::Scenario;
use super::CosimError;
use crate::heart::{AorticHeart, CoupledError, HeartSolver, HeartState, HeartStep, LinearLoad};
use crate::msgs::{flags, HeartLoad, HeartOutput, RunId};
use crate::transport::{Link, LinkError};
use std::cell::Cell;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// The 1D side's end of the heart link: each trial step is one [`HeartLoad`] /
/// [`HeartOutput`] exchange.
#[derive(Debug)]
pub struct RemoteHeart<L: Link> {
    /// The link to the heart.
    pub link: L,
    timeout: Duration,
    /// Index of the step being iterated.
    step: u64,
    /// Aortic flow of the committed state, and of the last trial [m³/s].
    committed_q: f64,
    trial_q: f64,
    /// Flags for the next step's first load.
    pending: Cell<u32>,
    /// (step, committed flow) at the last checkpoint.
    saved: Cell<(u64, f64)>,
    /// Loads sent.
    pub loads: u64,
}

impl<L: Link> RemoteHeart<L> {
    /// The 1D side's end over `link` (handshake done by the caller); `timeout` bounds each
    /// exchange.
    pub fn new(link: L, timeout: Duration) -> Self {
        Self {
            link,
            timeout,
            step: 0,
            committed_q: 0.0,
            trial_q: 0.0,
            pending: Cell::new(0),
            saved: Cell::new((0, 0.0)),
            loads: 0,
        }
    }

    /// Saves the heart's state at a window start (sent with the next load).
    pub fn checkpoint(&self) {
        self.pending.set(self.pending.get() | flags::CHECKPOINT);
        self.saved.set((self.step, self.committed_q));
    }

    /// Returns the heart to its checkpoint (sent with the next load; an uncommitted answer
    /// is dropped).
    pub fn restore(&mut self) {
        self.pending.set(flags::RESTORED);
        (self.step, self.committed_q) = self.saved.get();
    }

    fn exchange(&mut self, load: HeartLoad) -> Result<HeartOutput, LinkError> {
        self.loads += 1;
        self.link.request(
            &load,
            (load.step, load.iteration),
            self.timeout,
            |o: &HeartOutput| (o.step, o.iteration),
        )
    }

    /// Ends the heart's run: a load flagged [`flags::FINAL`] (committing the last answer),
    /// answered without a step.
    pub fn finish(&mut self, t: f64) -> Result<HeartOutput, LinkError> {
        let load = HeartLoad {
            step: self.step,
            time_s: t,
            flags: flags::FINAL | self.pending.take(),
            ..Default::default()
        };
        self.exchange(load)
    }
}

impl<L: Link> AorticHeart for RemoteHeart<L> {
    type Error = CosimError;

    fn trial(
        &mut self,
        t1: f64,
        dt: f64,
        load: LinearLoad,
        iteration: u32,
    ) -> Result<HeartStep, CosimError> {
        let f = if iteration == 0 {
            self.pending.take()
        } else {
            0
        };
        let out = self.exchange(HeartLoad {
            step: self.step,
            time_s: t1,
            dt_s: dt,
            p0_pa: load.p0,
            z_pa_s_m3: load.z,
            iteration,
            flags: f,
        })?;
        self.trial_q = out.q_av_m3_s;
        Ok(HeartStep {
            aortic_flow: out.q_av_m3_s,
            aortic_pressure: out.p_ao_pa,
            lv_pressure: out.p_lv_pa,
            mitral_flow: out.q_mv_m3_s,
            // not carried by the protocol
            elastance: f64::NAN,
            dq_dp0: f64::NAN,
            iterations: 0,
            residual: f64::NAN,
        })
    }

    fn commit(&mut self) {
        self.pending.set(self.pending.get() | flags::COMMIT);
        self.committed_q = self.trial_q;
        self.step += 1;
    }

    fn committed_flow(&self) -> f64 {
        self.committed_q
    }
}

impl From<CoupledError> for CosimError {
    fn from(e: CoupledError) -> Self {
        CosimError::from_inlet(e)
    }
}

/// What the heart participant did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeartReport {
    /// Loads answered (the final one included).
    pub loads: u64,
    /// Answers committed.
    pub commits: u64,
    /// Returns to the checkpoint.
    pub restores: u64,
    /// The committed state at the end.
    pub state: HeartState,
}

/// The link options of the heart participant (`local` = heart) or of the 1D side's heart
/// link (`local` = net1d) in run `run_id`: run id [`RunId::heart_link`].
pub fn heart_link_options(
    run_id: &RunId,
    local: crate::msgs::Participant,
) -> Result<crate::transport::LinkOptions, CosimError> {
    use crate::msgs::Participant;
    let id = run_id.heart_link().map_err(|e| CosimError::Setup {
        field: "run id",
        detail: e.to_string(),
    })?;
    let partner = if local == Participant::Heart {
        Participant::Net1d
    } else {
        Participant::Heart
    };
    Ok(crate::transport::LinkOptions::new(id, local, partner))
}

/// Runs the heart participant of scenario `s` (`[inlet.heart]`, and the initial volume of
/// `[inlet.coupling]`) over `link` until the 1D side sends [`flags::FINAL`], the partner is
/// lost, a time-out passes or `stop` is set.
pub fn run_heart<L: Link>(
    link: L,
    s: &Scenario,
    stop: &AtomicBool,
) -> Result<HeartReport, CosimError> {
    super::run_participant(link, s, stop, serve)
}

fn serve<L: Link>(
    link: &mut L,
    s: &Scenario,
    stop: &AtomicBool,
) -> Result<HeartReport, CosimError> {
    let solver = HeartSolver::new(s.inlet.heart).map_err(CoupledError::from)?;
    link.handshake(s.transport.handshake_timeout())?;
    let timeout = s.transport.exchange_timeout();
    let mut state = HeartState::at_rest(s.inlet.coupling.initial_volume);
    let mut checkpoint = state;
    // The uncommitted answer: the state after the last trial and what was sent.
    let mut answer: Option<(HeartState, HeartOutput)> = None;
    let mut last = HeartOutput {
        time_s: state.t,
        q_av_m3_s: state.aortic_flow,
        v_lv_m3: state.volume,
        ..Default::default()
    };
    let mut saved_last = last;
    let mut report = HeartReport {
        loads: 0,
        commits: 0,
        restores: 0,
        state,
    };
    let mut heartbeat = Heartbeat::new();
    loop {
        if stop.load(Ordering::Relaxed) {
            return Err(CosimError::Interrupted);
        }
        let load: HeartLoad = link.recv(timeout)?;
        report.loads += 1;
        if load.flags & flags::RESTORED != 0 {
            // The uncommitted answer is dropped: replaced by this load's or never committed.
            state = checkpoint;
            last = saved_last;
            report.restores += 1;
        } else if load.flags & flags::COMMIT != 0 {
            if let Some((st, out)) = answer.take() {
                state = st;
                last = out;
                report.commits += 1;
            }
        }
        if load.flags & flags::CHECKPOINT != 0 {
            checkpoint = state;
            saved_last = last;
        }
        if load.flags & flags::FINAL != 0 {
            link.send(&HeartOutput {
                step: load.step,
                iteration: load.iteration,
                flags: flags::FINAL,
                ..last
            })?;
            report.state = state;
            return Ok(report);
        }
        let mut trial = state;
        let step = solver
            .step(
                &mut trial,
                load.dt_s,
                LinearLoad {
                    p0: load.p0_pa,
                    z: load.z_pa_s_m3,
                },
            )
            .map_err(CoupledError::from)?;
        let out = HeartOutput {
            step: load.step,
            time_s: trial.t,
            q_av_m3_s: step.aortic_flow,
            p_ao_pa: step.aortic_pressure,
            p_lv_pa: step.lv_pressure,
            q_mv_m3_s: step.mitral_flow,
            v_lv_m3: trial.volume,
            iteration: load.iteration,
            flags: 0,
        };
        link.send(&out)?;
        answer = Some((trial, out));
        heartbeat.tick(link)?;
    }
}
