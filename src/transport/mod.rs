//! The bus between the participants of one coupled run.
//!
//! A [`Link`] is one participant's view of the bus for one run: it publishes any
//! [`msgs::Message`](crate::msgs::Message) on that type's topic, receives the partner's messages
//! with a timeout, watches the partner's liveness and closes cleanly. The coupling loop is written
//! once against this trait and runs unchanged over every backend:
//!
//! - [`inproc`]: threads and channels inside one process — the reference, used by tests;
//! - `iceoryx2` (feature `iceoryx2`): zero-copy shared memory between processes on one host;
//! - `zenoh` (feature `zenoh`): peer-to-peer TCP between processes or hosts.
//!
//! The stages of one coupling exchange, as seen through a `Link`:
//! 1. both sides call [`Link::handshake`]: each publishes its [`RunHeader`] (beat 0) until it
//!    has the partner's, and refuses a partner of another [`SCHEMA_VERSION`] or run;
//! 2. the 1D side calls [`Link::exchange`] with an [`InterfaceState`]; the 2D side receives it with
//!    [`Link::recv`], solves, and answers with [`Link::send`] of a [`LesionResponse`];
//! 3. side channels ([`CouplingIteration`](crate::msgs::CouplingIteration),
//!    [`StepTiming`](crate::msgs::StepTiming), heartbeats via [`Link::heartbeat`]) go through the
//!    same `send` / `try_recv`.
//!
//! Waiting is "spin briefly, then block": [`Link::recv`] polls for at most the backend's spin
//! budget (tens of µs, which catches a fast partner without a wake-up), yielding the core between
//! polls so that a partner on the same core can run, then blocks in slices of
//! at most [`LIVENESS_POLL`] so that a lost partner is noticed while waiting. Nothing waits
//! without a timeout.

use crate::msgs::{
    InterfaceState, LesionResponse, Message, Participant, RunHeader, RunId, Topic, SCHEMA_VERSION,
};
use std::any::Any;
use std::time::{Duration, Instant};

#[cfg(feature = "iceoryx2")]
pub mod iceoryx2;
pub mod inproc;
#[cfg(feature = "zenoh")]
pub mod zenoh;

/// Longest single blocking wait inside [`Link::recv`] before the partner's liveness is checked
/// again [s]. Bounds the partner-loss detection latency of a waiting participant.
pub const LIVENESS_POLL: Duration = Duration::from_millis(20);

/// Interval at which [`Link::handshake`] republishes the local run header while it waits [s].
pub const HANDSHAKE_REPEAT: Duration = Duration::from_millis(50);

/// Why a link operation failed.
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    /// Nothing arrived in time.
    #[error("timed out after {after:?} waiting for {what}")]
    Timeout {
        /// What was awaited, e.g. "the LesionResponse of local2d".
        what: String,
        /// How long we waited.
        after: Duration,
    },
    /// The partner process died, closed its link or became unreachable.
    #[error("the partner {partner} was lost: {reason}")]
    PartnerLost {
        /// Who was lost.
        partner: Participant,
        /// How it was noticed, e.g. "its process died".
        reason: String,
    },
    /// The partner speaks another version of the wire contract.
    #[error(
        "the partner uses wire schema version {theirs}, this build uses {ours}; \
         run both participants from the same hemocosim version"
    )]
    SchemaMismatch {
        /// Our [`SCHEMA_VERSION`].
        ours: u32,
        /// The partner's.
        theirs: u32,
    },
    /// The partner's header names another run (a configuration error, never cross-talk).
    #[error("the partner {partner} announced run {theirs:?}, expected {ours:?}")]
    WrongRun {
        /// The partner.
        partner: Participant,
        /// Our run id.
        ours: String,
        /// The run id in the partner's header.
        theirs: String,
    },
    /// A message could not be encoded or decoded.
    #[error("could not {op} a {type_name} message: {detail}")]
    Codec {
        /// "encode" or "decode".
        op: &'static str,
        /// The message type.
        type_name: &'static str,
        /// The codec's message.
        detail: String,
    },
    /// Recording the traffic failed (a wrapper link that records, such as
    /// `record::RecordingLink`, reports its recorder's error here).
    #[error("recording failed: {source}")]
    Recording {
        /// The recorder's error.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// The link was used after it was closed.
    #[error("the link is closed")]
    Closed,
    /// An error of the underlying middleware.
    #[error("{backend}: {context}: {detail}")]
    Backend {
        /// Which backend ("iceoryx2", "zenoh", "in-process").
        backend: &'static str,
        /// What we were doing.
        context: String,
        /// The middleware's error text.
        detail: String,
    },
}

impl LinkError {
    /// A backend error with context.
    pub fn backend(
        backend: &'static str,
        context: impl Into<String>,
        detail: impl std::fmt::Display,
    ) -> Self {
        LinkError::Backend {
            backend,
            context: context.into(),
            detail: detail.to_string(),
        }
    }
}

/// What a backend knows about the partner's liveness.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PartnerStatus {
    /// Not seen yet.
    Unknown,
    /// Seen and alive.
    Alive,
    /// Was seen and is gone; the text says how it was noticed.
    Lost(String),
}

/// Options shared by every backend.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkOptions {
    /// The run.
    pub run_id: RunId,
    /// Who we are.
    pub local: Participant,
    /// Whose messages we receive.
    pub partner: Participant,
    /// Busy-poll budget of [`Link::recv`] before it blocks [s]; `None` takes the backend default.
    pub spin: Option<Duration>,
}

impl LinkOptions {
    /// Options for `local` talking to `partner` in run `run_id`, backend defaults otherwise.
    pub fn new(run_id: RunId, local: Participant, partner: Participant) -> Self {
        Self {
            run_id,
            local,
            partner,
            spin: None,
        }
    }
}

/// One message of any contract type, by value. Lets a backend keep one queue per topic without
/// allocating and without knowing the generic type at compile time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Envelope {
    /// An [`InterfaceState`].
    Interface(InterfaceState),
    /// A [`LesionResponse`].
    Response(LesionResponse),
    /// A [`RunHeader`].
    Header(RunHeader),
    /// A [`CouplingIteration`](crate::msgs::CouplingIteration).
    Iteration(crate::msgs::CouplingIteration),
    /// A [`StepTiming`](crate::msgs::StepTiming).
    Timing(crate::msgs::StepTiming),
    /// A [`HeartLoad`](crate::msgs::HeartLoad).
    HeartLoad(crate::msgs::HeartLoad),
    /// A [`HeartOutput`](crate::msgs::HeartOutput).
    HeartOutput(crate::msgs::HeartOutput),
}

impl Envelope {
    /// Wraps a message of any contract type.
    pub fn wrap<M: Message>(msg: &M) -> Self {
        let any = msg as &dyn Any;
        // Each contract type travels on its own topic, so the downcast for M::TOPIC always holds.
        let env = match M::TOPIC {
            Topic::Interface => any.downcast_ref().copied().map(Envelope::Interface),
            Topic::Response => any.downcast_ref().copied().map(Envelope::Response),
            Topic::Header => any.downcast_ref().copied().map(Envelope::Header),
            Topic::Iteration => any.downcast_ref().copied().map(Envelope::Iteration),
            Topic::Timing => any.downcast_ref().copied().map(Envelope::Timing),
            Topic::HeartLoad => any.downcast_ref().copied().map(Envelope::HeartLoad),
            Topic::HeartOutput => any.downcast_ref().copied().map(Envelope::HeartOutput),
        };
        env.expect("a message type matches the type of its topic")
    }

    /// The message if it is of type `M`.
    pub fn get<M: Message>(&self) -> Option<M> {
        let any: &dyn Any = match self {
            Envelope::Interface(m) => m,
            Envelope::Response(m) => m,
            Envelope::Header(m) => m,
            Envelope::Iteration(m) => m,
            Envelope::Timing(m) => m,
            Envelope::HeartLoad(m) => m,
            Envelope::HeartOutput(m) => m,
        };
        any.downcast_ref::<M>().copied()
    }

    /// The topic this message travels on.
    pub fn topic(&self) -> Topic {
        match self {
            Envelope::Interface(_) => Topic::Interface,
            Envelope::Response(_) => Topic::Response,
            Envelope::Header(_) => Topic::Header,
            Envelope::Iteration(_) => Topic::Iteration,
            Envelope::Timing(_) => Topic::Timing,
            Envelope::HeartLoad(_) => Topic::HeartLoad,
            Envelope::HeartOutput(_) => Topic::HeartOutput,
        }
    }

    /// Decodes the JSON form of a message of the contract type travelling on `topic`.
    pub fn from_json(topic: Topic, bytes: &[u8]) -> Result<Self, LinkError> {
        fn de<M: Message>(bytes: &[u8]) -> Result<M, LinkError> {
            serde_json::from_slice(bytes).map_err(|e| LinkError::Codec {
                op: "decode",
                type_name: M::TYPE_NAME,
                detail: e.to_string(),
            })
        }
        Ok(match topic {
            Topic::Interface => Envelope::Interface(de(bytes)?),
            Topic::Response => Envelope::Response(de(bytes)?),
            Topic::Header => Envelope::Header(de(bytes)?),
            Topic::Iteration => Envelope::Iteration(de(bytes)?),
            Topic::Timing => Envelope::Timing(de(bytes)?),
            Topic::HeartLoad => Envelope::HeartLoad(de(bytes)?),
            Topic::HeartOutput => Envelope::HeartOutput(de(bytes)?),
        })
    }
}

/// Index of a topic in per-topic arrays.
pub(crate) const fn topic_index(topic: Topic) -> usize {
    match topic {
        Topic::Interface => 0,
        Topic::Response => 1,
        Topic::Header => 2,
        Topic::Iteration => 3,
        Topic::Timing => 4,
        Topic::HeartLoad => 5,
        Topic::HeartOutput => 6,
    }
}

/// Per-topic receive queues for backends whose middleware delivers on a background thread.
#[derive(Debug, Default)]
pub(crate) struct Inbox {
    queues: [std::collections::VecDeque<Envelope>; Topic::ALL.len()],
}

impl Inbox {
    /// Side-channel queues never hold more than this many messages; older ones are dropped.
    const SIDE_CAPACITY: usize = 4096;

    pub(crate) fn push(&mut self, env: Envelope) {
        let q = &mut self.queues[topic_index(env.topic())];
        if !matches!(
            env.topic(),
            Topic::Interface | Topic::Response | Topic::HeartLoad | Topic::HeartOutput
        ) && q.len() >= Self::SIDE_CAPACITY
        {
            q.pop_front();
        }
        q.push_back(env);
    }

    pub(crate) fn pop<M: Message>(&mut self) -> Option<M> {
        self.queues[topic_index(M::TOPIC)]
            .pop_front()
            .and_then(|e| e.get::<M>())
    }
}

/// Nanoseconds since the Unix epoch, now.
pub fn unix_now_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

/// A participant's view of the bus for one run.
///
/// Backends implement the primitives (`send`, `try_recv`, `wait`, `partner_status`, `close`);
/// the protocol — handshake, heartbeat, the request/response exchange and the spin-then-block
/// receive — is written once in the provided methods.
///
/// Only messages from *other* participants are received: a participant never reads back its own
/// publications, and run headers are accepted only from [`Link::partner`].
pub trait Link {
    /// Name of the backend, as on the command line: "in-process", "iceoryx2" or "zenoh".
    fn backend(&self) -> &'static str;

    /// The options this link was opened with (run id, local participant, partner).
    fn options(&self) -> &LinkOptions;

    /// Publishes `msg` on `M::TOPIC` of this run.
    fn send<M: Message>(&mut self, msg: &M) -> Result<(), LinkError>;

    /// The next message of type `M` from another participant, without waiting.
    fn try_recv<M: Message>(&mut self) -> Result<Option<M>, LinkError>;

    /// Blocks for at most `timeout`, returning early when something may have arrived.
    fn wait(&mut self, timeout: Duration) -> Result<(), LinkError>;

    /// The partner's liveness as the backend sees it. Cheap enough to call every
    /// [`LIVENESS_POLL`].
    fn partner_status(&mut self) -> PartnerStatus;

    /// How long [`Link::recv`] busy-polls before blocking.
    fn spin_budget(&self) -> Duration;

    /// Closes the link; the partner sees this participant leave.
    fn close(self) -> Result<(), LinkError>
    where
        Self: Sized;

    /// Our participant.
    fn local(&self) -> Participant {
        self.options().local
    }

    /// The partner.
    fn partner(&self) -> Participant {
        self.options().partner
    }

    /// The run.
    fn run_id(&self) -> RunId {
        self.options().run_id
    }

    /// Fails with [`LinkError::PartnerLost`] if the partner is gone.
    fn check_partner(&mut self) -> Result<(), LinkError> {
        match self.partner_status() {
            PartnerStatus::Lost(reason) => Err(LinkError::PartnerLost {
                partner: self.partner(),
                reason,
            }),
            PartnerStatus::Unknown | PartnerStatus::Alive => Ok(()),
        }
    }

    /// Receives the next message of type `M`, waiting at most `timeout`.
    ///
    /// Spins for [`Link::spin_budget`], then blocks in slices of at most [`LIVENESS_POLL`],
    /// checking the partner between slices. Messages the partner sent before it was lost are
    /// still delivered. Partner run headers arriving meanwhile are checked (schema version, run)
    /// and consumed.
    fn recv<M: Message>(&mut self, timeout: Duration) -> Result<M, LinkError> {
        let start = Instant::now();
        let spin_until = start + self.spin_budget().min(timeout);
        loop {
            if let Some(m) = self.try_recv::<M>()? {
                return Ok(m);
            }
            if Instant::now() >= spin_until {
                break;
            }
            // Yield rather than burn the core: when the partner shares this core (2 cores,
            // other work), it gets to run and answer within our spin budget.
            std::thread::yield_now();
        }
        let deadline = start + timeout;
        loop {
            if M::TOPIC != Topic::Header {
                while let Some(h) = self.try_recv::<RunHeader>()? {
                    self.check_header(&h)?;
                }
            }
            if let PartnerStatus::Lost(reason) = self.partner_status() {
                // The partner may have sent its last message just before leaving.
                if let Some(m) = self.try_recv::<M>()? {
                    return Ok(m);
                }
                return Err(LinkError::PartnerLost {
                    partner: self.partner(),
                    reason,
                });
            }
            let now = Instant::now();
            if now >= deadline {
                return Err(LinkError::Timeout {
                    what: format!("the {} of {}", M::TYPE_NAME, self.partner()),
                    after: now - start,
                });
            }
            self.wait((deadline - now).min(LIVENESS_POLL))?;
            if let Some(m) = self.try_recv::<M>()? {
                return Ok(m);
            }
        }
    }

    /// Checks a run header received from the partner.
    fn check_header(&self, h: &RunHeader) -> Result<(), LinkError> {
        if h.schema_version != SCHEMA_VERSION {
            return Err(LinkError::SchemaMismatch {
                ours: SCHEMA_VERSION,
                theirs: h.schema_version,
            });
        }
        if h.run_id != self.run_id() {
            return Err(LinkError::WrongRun {
                partner: h.participant,
                ours: self.run_id().to_string(),
                theirs: h.run_id.to_string(),
            });
        }
        Ok(())
    }

    /// Meets the partner: publishes our run header (beat 0) every [`HANDSHAKE_REPEAT`] until the
    /// partner's header arrives, checks it, and answers once more so that a partner that started
    /// later has ours too. Returns the partner's header.
    ///
    /// Fails with [`LinkError::Timeout`] if the partner does not appear within `timeout`, and
    /// with [`LinkError::SchemaMismatch`] if it speaks another schema version.
    fn handshake(&mut self, timeout: Duration) -> Result<RunHeader, LinkError> {
        let start = Instant::now();
        let header = RunHeader::now(self.run_id(), self.local(), 0);
        loop {
            self.send(&header)?;
            let now = Instant::now();
            let left = (start + timeout).saturating_duration_since(now);
            if left.is_zero() {
                return Err(LinkError::Timeout {
                    what: format!("the run header of {}", self.partner()),
                    after: now - start,
                });
            }
            match self.recv::<RunHeader>(left.min(HANDSHAKE_REPEAT)) {
                Ok(theirs) => {
                    self.check_header(&theirs)?;
                    self.send(&header)?;
                    return Ok(theirs);
                }
                Err(LinkError::Timeout { .. }) => continue,
                Err(e) => return Err(e),
            }
        }
    }

    /// Publishes a heartbeat: our run header with beat number `beat` (≥ 1), stamped now.
    fn heartbeat(&mut self, beat: u64) -> Result<(), LinkError> {
        let h = RunHeader::now(self.run_id(), self.local(), beat);
        self.send(&h)
    }

    /// One coupling exchange from the 2D side: waits at most `timeout` for the next
    /// [`InterfaceState`], answers it with `solve(&state)` and returns the state (its
    /// [`flags::FINAL`](crate::msgs::flags::FINAL) bit tells the caller to stop). The answer's
    /// step and iteration are set from the state.
    fn answer<F>(&mut self, timeout: Duration, solve: F) -> Result<InterfaceState, LinkError>
    where
        F: FnOnce(&InterfaceState) -> LesionResponse,
    {
        let state = self.recv::<InterfaceState>(timeout)?;
        let mut response = solve(&state);
        response.step = state.step;
        response.iteration = state.iteration;
        self.send(&response)?;
        Ok(state)
    }

    /// One coupling exchange from the 1D side: sends `state` and waits at most `timeout` for the
    /// [`LesionResponse`] with the same step and iteration (stale answers are skipped).
    fn exchange(
        &mut self,
        state: &InterfaceState,
        timeout: Duration,
    ) -> Result<LesionResponse, LinkError> {
        self.request(
            state,
            (state.step, state.iteration),
            timeout,
            |r: &LesionResponse| (r.step, r.iteration),
        )
    }

    /// Sends `request` and waits at most `timeout` for the answer of type `R` whose
    /// `(step, iteration)` — read with `key` — is `id`; other (stale) answers are skipped. A
    /// time-out names the awaited type, the partner and `id`.
    fn request<Q: Message, R: Message>(
        &mut self,
        request: &Q,
        id: (u64, u32),
        timeout: Duration,
        key: impl Fn(&R) -> (u64, u32),
    ) -> Result<R, LinkError> {
        let start = Instant::now();
        self.send(request)?;
        loop {
            let left = (start + timeout).saturating_duration_since(Instant::now());
            let r = self.recv::<R>(left).map_err(|e| match e {
                LinkError::Timeout { .. } => LinkError::Timeout {
                    what: format!(
                        "the {} of {} to step {} iteration {}",
                        R::TYPE_NAME.trim_start_matches("hemocosim::"),
                        self.partner(),
                        id.0,
                        id.1
                    ),
                    after: start.elapsed(),
                },
                e => e,
            })?;
            if key(&r) == id {
                return Ok(r);
            }
        }
    }
}
