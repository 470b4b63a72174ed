//! The remote 2D model as a coupling participant ([`Local2dProxy`]): one exchange on the bus
//! per coupling iteration.

use super::super::interface::{self, InterfaceSample};
use super::super::scenario::{Scenario, SchemeName};
use crate::coupling::Participant as CouplingParticipant;
use crate::msgs::{flags, InterfaceState, LesionResponse};
use crate::network1d::lumped::ExternalLesion;
use crate::transport::{Link, LinkError};
use std::time::{Duration, Instant};

/// The remote 2D model as a coupling participant: `advance` sends the window-end interface
/// state and waits for the [`LesionResponse`].
#[derive(Debug)]
pub struct Local2dProxy<'a, L: Link> {
    /// The link to the 2D side.
    pub link: &'a mut L,
    step: u64,
    iteration: u32,
    restored: bool,
    explicit: bool,
    one_way: bool,
    timeout: Duration,
    /// Round trip of every exchange [µs].
    pub rtt_us: Vec<f64>,
    /// Wall time spent exchanging in the current window [ns].
    pub exchange_ns: u64,
    /// The last answer.
    pub last: LesionResponse,
}

impl<'a, L: Link> Local2dProxy<'a, L> {
    /// A proxy over `link`; `capacity` exchanges are reserved for the round-trip log.
    pub fn new(link: &'a mut L, s: &Scenario, capacity: usize) -> Self {
        Self {
            link,
            step: 0,
            iteration: 0,
            restored: false,
            explicit: s.coupling.scheme == SchemeName::Explicit,
            one_way: s.coupling.one_way,
            timeout: s.transport.exchange_timeout(),
            rtt_us: Vec::with_capacity(capacity),
            exchange_ns: 0,
            last: LesionResponse::default(),
        }
    }

    /// Starts coupling step `step` (iteration 0, nothing restored).
    pub fn begin_step(&mut self, step: u64) {
        self.step = step;
        self.iteration = 0;
        self.restored = false;
        self.exchange_ns = 0;
    }

    /// One exchange of `state` (step and iteration set here); logs the round trip.
    pub fn exchange(&mut self, mut state: InterfaceState) -> Result<LesionResponse, LinkError> {
        state.step = self.step;
        state.iteration = self.iteration;
        let t = Instant::now();
        let r = self.link.exchange(&state, self.timeout)?;
        let dt = t.elapsed();
        self.rtt_us.push(dt.as_secs_f64() * 1e6);
        self.exchange_ns += dt.as_nanos() as u64;
        self.iteration += 1;
        self.restored = false;
        self.last = r;
        Ok(r)
    }
}

impl<L: Link> CouplingParticipant for Local2dProxy<'_, L> {
    type Checkpoint = ();
    type Error = LinkError;

    fn advance(
        &mut self,
        input: &crate::coupling::WindowInterpolant,
        output: &mut [f64],
    ) -> Result<(), LinkError> {
        let mut f = 0;
        if self.restored {
            f |= flags::RESTORED;
        }
        if self.one_way {
            f |= flags::ONE_WAY;
        }
        if self.explicit {
            // Explicit coupling: every exchange is the window's only one, accepted as sent.
            f |= flags::CONVERGED;
        }
        let state = InterfaceSample::from_y(&input.end).to_state(input.t1, input.dt(), f);
        let r = self.exchange(state)?;
        output.copy_from_slice(&interface::lesion_to_x(&ExternalLesion::from_response(
            &r,
            state.q_in_m3_s,
        )));
        Ok(())
    }

    fn checkpoint(&self) {}

    fn restore(&mut self, _checkpoint: &()) {
        self.restored = true;
    }
}
