//! A [`Link`] that records every message it sends and receives.

use super::Recorder;
use crate::msgs::Message;
use crate::transport::{unix_now_ns, Link, LinkError, LinkOptions, PartnerStatus};
use std::time::Duration;

/// Wraps a link so that every message sent or received through it — including the run headers
/// and heartbeats exchanged by the provided protocol methods — is also written to a
/// [`Recorder`]. One participant of a run (the 1D side) records; it sees both directions.
#[derive(Debug)]
pub struct RecordingLink<L: Link> {
    link: L,
    recorder: Recorder,
}

impl<L: Link> RecordingLink<L> {
    /// Records the traffic of `link` with `recorder`.
    pub fn new(link: L, recorder: Recorder) -> Self {
        Self { link, recorder }
    }

    /// The recorder, e.g. to call [`Recorder::tick`] while idle.
    pub fn recorder(&mut self) -> &mut Recorder {
        &mut self.recorder
    }

    /// Splits into the link and the recorder.
    pub fn into_parts(self) -> (L, Recorder) {
        (self.link, self.recorder)
    }

    fn log<M: Message>(&mut self, msg: &M) -> Result<(), LinkError> {
        let now = unix_now_ns();
        self.recorder
            .record_at(msg, now, now)
            .map_err(|source| LinkError::Recording { source })
    }
}

impl<L: Link> Link for RecordingLink<L> {
    fn backend(&self) -> &'static str {
        self.link.backend()
    }

    fn options(&self) -> &LinkOptions {
        self.link.options()
    }

    fn send<M: Message>(&mut self, msg: &M) -> Result<(), LinkError> {
        self.link.send(msg)?;
        self.log(msg)
    }

    fn try_recv<M: Message>(&mut self) -> Result<Option<M>, LinkError> {
        let m = self.link.try_recv::<M>()?;
        if let Some(m) = &m {
            self.log(m)?;
        }
        Ok(m)
    }

    fn wait(&mut self, timeout: Duration) -> Result<(), LinkError> {
        self.recorder
            .tick()
            .map_err(|source| LinkError::Recording { source })?;
        self.link.wait(timeout)
    }

    fn partner_status(&mut self) -> PartnerStatus {
        self.link.partner_status()
    }

    fn spin_budget(&self) -> Duration {
        self.link.spin_budget()
    }

    fn close(self) -> Result<(), LinkError> {
        let (link, recorder) = self.into_parts();
        let closed = link.close();
        recorder
            .finish()
            .map_err(|source| LinkError::Recording { source })?;
        closed
    }
}
