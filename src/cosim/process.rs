//! Participants as processes: one participant's loop over a real transport (the `--couple
//! RUN_ID` mode of `hemocosim net1d`, `local2d` and `heart`), and the supervisor of `hemocosim
//! run` that starts them as child processes.
//!
//! A participant process:
//! 1. opens its links over the scenario's transport ([`Opener`]: iceoryx2 or zenoh, behind
//!    their cargo features; zenoh with the scenario's endpoints for the 1D–2D link and the
//!    loopback default for the heart link);
//! 2. runs its ordinary loop ([`run_net1d_with_heart`], [`run_local2d`], [`run_heart`]) until
//!    the run ends, the partner is lost or the stop flag is raised.
//!
//! The supervisor ([`supervise`]) starts net1d, local2d (and the heart when it is a
//! participant of its own), polls them every 20 ms, reports the first that fails at once,
//! gives the others a grace period to notice the loss themselves (net1d then finalises its
//! recording) and kills what is left.

#[cfg(any(feature = "iceoryx2", feature = "zenoh"))]
use super::{
    heart_link_options, link_options, run_heart, run_local2d, run_net1d_with_heart, Net1dOptions,
    TransportKind,
};
use super::{CosimError, HeartReport, Local2dReport, Scenario, Summary};
use crate::msgs::{Participant, RunId};
#[cfg(any(feature = "iceoryx2", feature = "zenoh"))]
use crate::transport::{Link, LinkOptions};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Why a participant process or a supervised run failed.
#[derive(Debug, thiserror::Error)]
pub enum ProcessError {
    /// A participant's link could not be opened.
    #[error(transparent)]
    Open(CosimError),
    /// The participant's own run failed; `who` names it (the cause follows in the chain).
    #[error("{who}")]
    Participant {
        /// The participant.
        who: &'static str,
        /// Its error.
        #[source]
        source: CosimError,
    },
    /// The scenario's transport cannot connect processes in this build.
    #[error(
        "transport {0} is not available to a participant process (in-process runs only \
         inside `hemocosim run`; iceoryx2 and zenoh need their cargo features)"
    )]
    TransportUnavailable(&'static str),
    /// A child process could not be started or waited for.
    #[error("{context}: {source}")]
    Process {
        /// What was being done.
        context: String,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A supervised participant failed.
    #[error(
        "the participant {who} {what}; the run failed (recording {} holds the steps up to the \
         loss)", mcap.display()
    )]
    ParticipantFailed {
        /// The participant that failed first.
        who: Participant,
        /// How it ended ("exited with status 1", "was killed (signal 9, SIGKILL)", …).
        what: String,
        /// The run's recording.
        mcap: PathBuf,
    },
    /// A stop was requested (Ctrl-C) while supervising.
    #[error("interrupted")]
    Interrupted,
    /// The 1D side's summary could not be read after the run.
    #[error(transparent)]
    Summary(CosimError),
}

/// What a participant process did.
#[derive(Debug)]
pub enum Outcome {
    /// The 1D side: the run's summary (also in `out/summary.json`).
    Net1d(Box<Summary>),
    /// The 2D side.
    Local2d(Local2dReport),
    /// The heart participant.
    Heart(HeartReport),
}

/// Opens a participant's links over one transport.
#[cfg(any(feature = "iceoryx2", feature = "zenoh"))]
pub trait Opener {
    /// The link type.
    type Link: Link;
    /// Opens the link of `options`; `endpoints`: with the scenario's zenoh endpoints (the
    /// 1D–2D link) rather than the loopback default (the heart link).
    fn open(s: &Scenario, options: LinkOptions, endpoints: bool) -> Result<Self::Link, CosimError>;
}

/// The iceoryx2 opener (shared memory on one host).
#[cfg(feature = "iceoryx2")]
#[derive(Debug)]
pub struct Iceoryx2;

#[cfg(feature = "iceoryx2")]
impl Opener for Iceoryx2 {
    type Link = crate::transport::iceoryx2::Iceoryx2Link;
    fn open(_: &Scenario, options: LinkOptions, _: bool) -> Result<Self::Link, CosimError> {
        Ok(crate::transport::iceoryx2::Iceoryx2Link::open(options)?)
    }
}

/// The zenoh opener (TCP, TLS or QUIC, on one host or across hosts).
#[cfg(feature = "zenoh")]
#[derive(Debug)]
pub struct Zenoh;

#[cfg(feature = "zenoh")]
impl Opener for Zenoh {
    type Link = crate::transport::zenoh::ZenohLink;
    fn open(s: &Scenario, options: LinkOptions, endpoints: bool) -> Result<Self::Link, CosimError> {
        let z = if endpoints {
            super::zenoh_options(s, &options.run_id, options.local)?
        } else {
            crate::transport::zenoh::ZenohOptions::loopback(&options.run_id, options.local)
        };
        Ok(crate::transport::zenoh::ZenohLink::open(options, &z)?)
    }
}

/// Runs participant `who` of run `run_id` in this process over the scenario's transport
/// (`s` validated by the caller): the 1D side writes `out/run.mcap` and `out/summary.json`;
/// `stop` (e.g. raised by Ctrl-C) ends the run at the next exchange.
pub fn run_participant_process(
    who: Participant,
    s: &Scenario,
    run_id: RunId,
    out: &Path,
    stop: Arc<AtomicBool>,
) -> Result<Outcome, ProcessError> {
    #[cfg(any(feature = "iceoryx2", feature = "zenoh"))]
    match s.transport.kind {
        #[cfg(feature = "iceoryx2")]
        TransportKind::Iceoryx2 => return run_over::<Iceoryx2>(who, s, run_id, out, stop),
        #[cfg(feature = "zenoh")]
        TransportKind::Zenoh => return run_over::<Zenoh>(who, s, run_id, out, stop),
        _ => {}
    }
    let _ = (who, run_id, out, stop);
    Err(ProcessError::TransportUnavailable(
        s.transport.kind.as_str(),
    ))
}

#[cfg(any(feature = "iceoryx2", feature = "zenoh"))]
fn run_over<O: Opener>(
    who: Participant,
    s: &Scenario,
    run_id: RunId,
    out: &Path,
    stop: Arc<AtomicBool>,
) -> Result<Outcome, ProcessError> {
    let open = |options: Result<LinkOptions, CosimError>, endpoints: bool| {
        options
            .and_then(|o| O::open(s, o, endpoints))
            .map_err(ProcessError::Open)
    };
    let ran = |who: &'static str| move |source| ProcessError::Participant { who, source };
    match who {
        Participant::Net1d => {
            let mut opts = Net1dOptions::new(out);
            opts.stop = stop;
            let link = open(Ok(link_options(run_id, Participant::Net1d)), true)?;
            let heart = match s.inlet.process {
                true => Some(open(
                    heart_link_options(&run_id, Participant::Net1d),
                    false,
                )?),
                false => None,
            };
            let summary = run_net1d_with_heart(link, heart, s, &opts).map_err(ran("net1d"))?;
            Ok(Outcome::Net1d(Box::new(summary)))
        }
        Participant::Heart => {
            let link = open(heart_link_options(&run_id, Participant::Heart), false)?;
            Ok(Outcome::Heart(
                run_heart(link, s, &stop).map_err(ran("heart"))?,
            ))
        }
        _ => {
            let link = open(Ok(link_options(run_id, Participant::Local2d)), true)?;
            Ok(Outcome::Local2d(
                run_local2d(link, s, &stop).map_err(ran("local2d"))?,
            ))
        }
    }
}

/// How a child process ended, in words.
fn describe(status: ExitStatus) -> String {
    use std::os::unix::process::ExitStatusExt;
    match (status.code(), status.signal()) {
        (Some(c), _) => format!("exited with status {c}"),
        (None, Some(9)) => "was killed (signal 9, SIGKILL)".into(),
        (None, Some(sig)) => format!("was killed by signal {sig}"),
        _ => "ended".into(),
    }
}

#[derive(Debug)]
struct Kid {
    who: Participant,
    child: Child,
    status: Option<ExitStatus>,
}

fn spawn(
    exe: &Path,
    who: Participant,
    id: &str,
    scenario: &Path,
    out: &Path,
) -> Result<Kid, ProcessError> {
    let mut cmd = Command::new(exe);
    cmd.arg(who.name())
        .arg("--couple")
        .arg(id)
        .arg("--scenario")
        .arg(scenario);
    if who == Participant::Net1d {
        cmd.arg("--out").arg(out);
    }
    let child = cmd.spawn().map_err(|source| ProcessError::Process {
        context: format!("cannot start {}", who.name()),
        source,
    })?;
    tracing::info!("started {} (pid {})", who.name(), child.id());
    Ok(Kid {
        who,
        child,
        status: None,
    })
}

/// Supervises run `id`: starts `exe <participant> --couple ID --scenario SCENARIO` for net1d
/// (with `--out OUT`), local2d and, when `heart`, the heart; waits for them (polled every
/// 20 ms); the first one that fails is reported on stderr at once, the others get 3 s to
/// notice the loss, then are killed. A raised `stop` gives the same grace period. Returns the
/// 1D side's `OUT/summary.json`.
pub fn supervise(
    exe: &Path,
    id: &str,
    scenario: &Path,
    out: &Path,
    heart: bool,
    stop: &AtomicBool,
) -> Result<Summary, ProcessError> {
    let mut kids = vec![
        spawn(exe, Participant::Net1d, id, scenario, out)?,
        spawn(exe, Participant::Local2d, id, scenario, out)?,
    ];
    if heart {
        kids.push(spawn(exe, Participant::Heart, id, scenario, out)?);
    }
    let grace = Duration::from_secs(3);
    let mut failed: Option<(Participant, String, Instant)> = None;
    let mut interrupted: Option<Instant> = None;
    let wait_error = |source| ProcessError::Process {
        context: "cannot wait for a participant".into(),
        source,
    };
    loop {
        for k in kids.iter_mut().filter(|k| k.status.is_none()) {
            if let Some(st) = k.child.try_wait().map_err(wait_error)? {
                k.status = Some(st);
                if !st.success() && failed.is_none() {
                    let what = describe(st);
                    eprintln!(
                        "error: the participant {} (pid {}) {what}; stopping the run",
                        k.who,
                        k.child.id()
                    );
                    failed = Some((k.who, what, Instant::now()));
                }
            }
        }
        if kids.iter().all(|k| k.status.is_some()) {
            break;
        }
        if stop.load(Ordering::Relaxed) && interrupted.is_none() {
            interrupted = Some(Instant::now());
        }
        let since = failed.as_ref().map(|f| f.2).or(interrupted);
        if since.is_some_and(|t| t.elapsed() > grace) {
            for k in kids.iter_mut().filter(|k| k.status.is_none()) {
                let _ = k.child.kill();
                k.status = k.child.wait().ok();
                eprintln!("stopped {} (pid {})", k.who, k.child.id());
            }
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    if let Some((who, what, _)) = failed {
        return Err(ProcessError::ParticipantFailed {
            who,
            what,
            mcap: out.join("run.mcap"),
        });
    }
    if interrupted.is_some() {
        return Err(ProcessError::Interrupted);
    }
    Summary::read(&out.join("summary.json")).map_err(ProcessError::Summary)
}
