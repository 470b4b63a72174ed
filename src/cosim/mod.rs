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
//!
//! Both sides are generic over the link, so two threads over the in-process bus run exactly
//! the code that two processes run over iceoryx2 or zenoh — which is why the numbers are the
//! same bit for bit over every transport: no numerical decision depends on timing.

pub mod local2d;
pub mod net1d;
pub mod scenario;
pub mod setup;
pub mod summary;

pub use local2d::{run_local2d, Local2dReport};
pub use net1d::{run_net1d, Net1dOptions};
pub use scenario::{
    InletInput, InletKind, Scenario, ScenarioError, SchemeName, SecureLink, TransportKind,
    ZenohTlsInput,
};
pub use summary::Summary;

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
    Case(#[source] crate::stenosis2d::case::CaseError),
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
        source: crate::network1d::solver::StepError,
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
    /// Maps a coupler error: a link error inside the proxy participant comes out as itself
    /// (so that "the partner local2d was lost" stays the first words), a 1D solver error as
    /// [`CosimError::Step1d`].
    pub fn from_coupling(e: CouplingError, step: u64) -> Self {
        match e {
            CouplingError::Participant { source, .. } if source.is::<LinkError>() => {
                match source.downcast::<LinkError>() {
                    Ok(l) => CosimError::Link(*l),
                    Err(source) => CosimError::Coupling {
                        step,
                        source: CouplingError::Participant {
                            participant: "local2d",
                            t: f64::NAN,
                            source,
                        },
                    },
                }
            }
            e => CosimError::Coupling { step, source: e },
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
/// second thread, the 1D side on the calling one — the same code the two processes run.
/// Returns the 1D side's summary and the 2D side's report; the first error of either side
/// wins: the 2D side's when the 1D side only saw it leave, else the 1D side's.
pub fn run_in_process(
    s: &Scenario,
    run_id: RunId,
    opts: &Net1dOptions,
) -> Result<(Summary, Local2dReport), CosimError> {
    let bus = crate::transport::inproc::Bus::new();
    let link2d = bus.open(link_options(run_id, Participant::Local2d))?;
    let link1d = bus.open(link_options(run_id, Participant::Net1d))?;
    let stop = opts.stop.clone();
    let s2 = s.clone();
    let local = std::thread::Builder::new()
        .name("local2d".into())
        .spawn(move || run_local2d(link2d, &s2, &stop))
        .map_err(|e| CosimError::Io {
            path: "local2d thread".into(),
            source: e,
        })?;
    let net = run_net1d(link1d, s, opts);
    let local = local.join().unwrap_or_else(|_| {
        Err(CosimError::Setup {
            field: "lesion",
            detail: "the 2D side panicked".into(),
        })
    });
    match (net, local) {
        (Ok(n), Ok(l)) => Ok((n, l)),
        // The 1D side only saw the 2D side leave; the 2D side knows why.
        (Err(e), Err(l)) if e.is_partner_lost() => Err(l),
        (Err(e), _) => Err(e),
        (Ok(_), Err(l)) => Err(l),
    }
}
