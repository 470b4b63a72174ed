//! The co-simulation: the 1D network and the 2D lesion model as two participants of one coupled
//! run, exchanging interface flow and pressure every coupling window over a
//! [`transport::Link`](crate::transport::Link), with every message recorded to MCAP.
//!
//! The pieces, in the order of a run:
//! 1. [`Scenario`] (TOML, `Default` = `arterial61` with a 70 % area lesion in the proximal
//!    LAD, Carreau–Yasuda blood, explicit coupling over iceoryx2), validated once;
//! 2. [`setup::coupled_network`]: the 1D network with the coupled vessel split at its cosine
//!    stenosis and a lumped link between the two pieces. The narrowed length (10 mm in
//!    `arterial61`) leaves the 1D model; the 2D domain has the 1D vessel's unobstructed radius at
//!    the lesion centre, the same narrowed length, and straight extensions of
//!    `lesion.upstream_d` (inlet) and `lesion.downstream_d` (pressure recovery) diameters. Those
//!    extensions overlap the 1D pieces beside the link, so their straight-tube loss is counted
//!    twice: Poiseuille gives 8μLQ/(πR⁴) ≈ 2 Pa per diameter at 1 mL/s in a 3.4 mm vessel,
//!    against a lesion drop of hundreds of Pa at 70 %; the extensions are kept short for that
//!    reason (1 D and 6 D by default) rather than the stand-alone 2D defaults (5 D and 15 D);
//! 3. the 1D side ([`net1d::run_net1d`]): handshake, **warm-up** of the uncoupled network
//!    (Young–Tsai link of the same lesion) for `run.warmup_cycles` cycles so that coupling
//!    starts from a periodic state, not from rest (the reflection-free outlets of `arterial61`
//!    settle to 0.1 mmHg in about three cycles), then the coupling windows with
//!    [`coupling::Coupler`](crate::coupling::Coupler): explicit, or implicit with
//!    Aitken / IQN-ILS / constant relaxation and per-iteration residuals logged as
//!    [`CouplingIteration`](crate::msgs::CouplingIteration) messages; a closing exchange flagged
//!    `FINAL`; `summary.json` ([`Summary`]) with FFR / iFR over the last coupled cycle;
//! 4. the 2D side ([`local2d::run_local2d`]): answers each state, checkpoints at iteration 0
//!    of a new step, restores on `RESTORED`, subcycles at its own Δt with time interpolation,
//!    sends its per-step [`StepTiming`](crate::msgs::StepTiming) over the bus.
//! 5. with `[inlet] kind = "heart"` and `process = true`, the heart participant
//!    ([`heart::run_heart`]) on a link of its own to the 1D side: a
//!    [`HeartLoad`](crate::msgs::HeartLoad) / [`HeartOutput`](crate::msgs::HeartOutput)
//!    exchange per heart trial step of every 1D step (module [`heart`]).
//!
//! Both sides are generic over the link, so two threads over the in-process bus run exactly
//! the code that two processes run over iceoryx2 or zenoh — which is why the numbers are the
//! same bit for bit over every transport: no numerical decision depends on timing.

pub mod drive;
pub mod heart;
pub mod interface;
pub mod local2d;
pub mod net1d;
pub mod overrides;
pub mod pacing;
pub mod process;
pub mod scenario;
pub mod setup;
pub mod summary;
pub mod waveform;

pub use heart::{heart_link_options, run_heart, HeartReport};
pub use local2d::{run_local2d, Local2dReport};
pub use net1d::{run_net1d, run_net1d_with_heart, Net1dOptions};
pub use scenario::{
    InletInput, InletKind, MeshLayout, Scenario, ScenarioError, SchemeName, SecureLink,
    TransportKind, ZenohTlsInput,
};
pub use summary::Summary;
pub use waveform::Waveform;

use crate::coupling::CouplingError;
use crate::msgs::{Participant, RunId};
use crate::transport::{LinkError, LinkOptions};

/// Why a coupled run failed.
#[derive(Debug, thiserror::Error)]
pub enum CosimError {
    /// The scenario is invalid.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// A model could not be built from the scenario.
    #[error("scenario field {field}: {detail}")]
    Setup {
        /// The field at fault.
        field: &'static str,
        /// What is wrong.
        detail: String,
    },
    /// The 2D case built from the scenario is invalid.
    #[error("2D lesion: {0}")]
    Case(#[source] crate::stenosis2d::SpecError),
    /// The 2D solver failed.
    #[error("{source}")]
    Solve2d {
        /// The solver's error.
        source: crate::stenosis2d::solver::SolveError,
    },
    /// The 1D solver failed.
    #[error("the 1D network failed: {source}")]
    Step1d {
        /// The solver's error.
        source: crate::network1d::StepError,
    },
    /// The heart at the 1D inlet failed.
    #[error("the heart at the 1D inlet failed: {source}")]
    Heart {
        /// The heart coupling's error.
        source: crate::heart::CoupledError,
    },
    /// The coupling failed (no convergence, non-finite data, a participant's error).
    #[error("coupling step {step}: {source}")]
    Coupling {
        /// Coupling step index.
        step: u64,
        /// The coupler's error.
        source: CouplingError,
    },
    /// The bus failed: partner lost, time-out, schema mismatch, …
    #[error(transparent)]
    Link(#[from] LinkError),
    /// Recording failed.
    #[error(transparent)]
    Record(#[from] crate::record::RecordError),
    /// A file could not be written or read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: std::path::PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A stop was requested (Ctrl-C).
    #[error("interrupted; the recording was finalised")]
    Interrupted,
}

impl CosimError {
    /// Maps a coupler error: a link error inside a participant — the 2D proxy's, or the heart
    /// link's inside the 1D side — comes out as itself (so that "the partner local2d was lost"
    /// or "the partner heart was lost" stays the first words); any other participant error
    /// as [`CosimError::Coupling`].
    pub fn from_coupling(e: CouplingError, step: u64) -> Self {
        let CouplingError::Participant {
            participant,
            t,
            source,
        } = e
        else {
            return CosimError::Coupling { step, source: e };
        };
        let source = match source.downcast::<LinkError>() {
            Ok(l) => return CosimError::Link(*l),
            Err(source) => source,
        };
        let source: Box<dyn std::error::Error + Send + Sync> = match source.downcast::<CosimError>()
        {
            Ok(c) if matches!(*c, CosimError::Link(_)) => return *c,
            Ok(c) => c,
            Err(source) => source,
        };
        CosimError::Coupling {
            step,
            source: CouplingError::Participant {
                participant,
                t,
                source,
            },
        }
    }

    /// Maps an error of the 1D side's own stepping (network, or heart and network): a network
    /// error as [`CosimError::Step1d`], a heart error as [`CosimError::Heart`].
    pub fn from_inlet(e: crate::heart::CoupledError) -> Self {
        match e {
            crate::heart::CoupledError::Network(source) => CosimError::Step1d { source },
            source => CosimError::Heart { source },
        }
    }

    /// Whether this is the loss of the partner.
    pub fn is_partner_lost(&self) -> bool {
        matches!(self, CosimError::Link(LinkError::PartnerLost { .. }))
    }
}

/// Runs a participant's loop `serve` over `link` after validating `s`, then closes the link;
/// an error while `stop` is set is [`CosimError::Interrupted`].
fn run_participant<L: crate::transport::Link, R>(
    mut link: L,
    s: &Scenario,
    stop: &std::sync::atomic::AtomicBool,
    serve: impl FnOnce(&mut L, &Scenario, &std::sync::atomic::AtomicBool) -> Result<R, CosimError>,
) -> Result<R, CosimError> {
    s.validate()?;
    let result = serve(&mut link, s, stop);
    let closed = link.close();
    let report = result.map_err(|e| {
        if stop.load(std::sync::atomic::Ordering::Relaxed) {
            CosimError::Interrupted
        } else {
            e
        }
    })?;
    closed?;
    Ok(report)
}

/// The link options of `local` in run `run_id` (its partner is the other side).
pub fn link_options(run_id: RunId, local: Participant) -> LinkOptions {
    let partner = if local == Participant::Net1d {
        Participant::Local2d
    } else {
        Participant::Net1d
    };
    LinkOptions::new(run_id, local, partner)
}

/// The zenoh session settings of `local`: loopback by default (the 1D side listens on a port
/// derived from the run id), or the scenario's endpoints — `listen` for the 1D side,
/// `connect` for the 2D side — when given. With `[transport.zenoh_tls]` the loopback default
/// is encrypted too (`tls/` or `quic/`, its `loopback_protocol`), and the certificate and key
/// files must be readable PEM files.
#[cfg(feature = "zenoh")]
pub fn zenoh_options(
    s: &Scenario,
    run_id: &RunId,
    local: Participant,
) -> Result<crate::transport::zenoh::ZenohOptions, ScenarioError> {
    let mut z = crate::transport::zenoh::ZenohOptions::loopback(run_id, local);
    let t = &s.transport;
    if let Some(tls) = &t.zenoh_tls {
        tls.check_files()?;
        let scheme = format!("{}/", tls.loopback_protocol.as_str());
        for e in z.listen.iter_mut().chain(z.connect.iter_mut()) {
            *e = e.replacen("tcp/", &scheme, 1);
        }
        z.tls = Some(tls.to_zenoh());
    }
    if local == Participant::Net1d && !t.zenoh_listen.is_empty() {
        z.listen = t.zenoh_listen.clone();
        z.connect = t.zenoh_connect.clone();
    }
    if local != Participant::Net1d && !t.zenoh_connect.is_empty() {
        z.connect = t.zenoh_connect.clone();
        z.listen = Vec::new();
    }
    Ok(z)
}

/// Runs both sides of `s` in this process over a fresh in-process bus: the 2D side on a
/// second thread (and a heart participant on a third when `[inlet] process` is true), the 1D
/// side on the calling one — the same code the processes run. Returns the 1D side's summary
/// and the 2D side's report; the first error wins: that of the partner the 1D side only saw
/// leave, else the 1D side's, else the others'.
pub fn run_in_process(
    s: &Scenario,
    run_id: RunId,
    opts: &Net1dOptions,
) -> Result<(Summary, Local2dReport), CosimError> {
    let bus = crate::transport::inproc::Bus::new();
    let link2d = bus.open(link_options(run_id, Participant::Local2d))?;
    let link1d = bus.open(link_options(run_id, Participant::Net1d))?;
    let thread_error = |who: &str, e| CosimError::Io {
        path: format!("{who} thread").into(),
        source: e,
    };
    let stop = opts.stop.clone();
    let s2 = s.clone();
    let local = std::thread::Builder::new()
        .name("local2d".into())
        .spawn(move || run_local2d(link2d, &s2, &stop))
        .map_err(|e| thread_error("local2d", e))?;
    let mut heart_link = None;
    let mut heart = None;
    if s.inlet.process {
        let link_heart = bus.open(heart_link_options(&run_id, Participant::Heart)?)?;
        heart_link = Some(bus.open(heart_link_options(&run_id, Participant::Net1d)?)?);
        let stop = opts.stop.clone();
        let s3 = s.clone();
        heart = Some(
            std::thread::Builder::new()
                .name("heart".into())
                .spawn(move || run_heart(link_heart, &s3, &stop))
                .map_err(|e| thread_error("heart", e))?,
        );
    }
    let net = run_net1d_with_heart(link1d, heart_link, s, opts);
    let panicked = |who: &'static str| CosimError::Setup {
        field: who,
        detail: format!("the {who} thread panicked"),
    };
    let local = local.join().unwrap_or_else(|_| Err(panicked("lesion")));
    let heart = heart.map(|h| h.join().unwrap_or_else(|_| Err(panicked("inlet"))));
    let lost = match &net {
        Err(CosimError::Link(LinkError::PartnerLost { partner, .. })) => Some(*partner),
        _ => None,
    };
    match (net, local, heart) {
        (Ok(n), Ok(l), None | Some(Ok(_))) => Ok((n, l)),
        // The 1D side only saw a partner leave; the partner knows why.
        (Err(_), _, Some(Err(h))) if lost == Some(Participant::Heart) => Err(h),
        (Err(_), Err(l), _) if lost == Some(Participant::Local2d) => Err(l),
        (Err(e), _, _) => Err(e),
        (Ok(_), Err(l), _) => Err(l),
        (Ok(_), Ok(_), Some(Err(h))) => Err(h),
    }
}
