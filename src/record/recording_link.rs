//! A [`Link`] that records every message it sends and receives.

use super::{RecordError, RecordSummary, Recorder};
use crate::msgs::Message;
use crate::transport::{unix_now_ns, Link, LinkError, LinkOptions, PartnerStatus};
use std::cell::{RefCell, RefMut};
use std::rc::Rc;
use std::time::Duration;

/// A recorder shared by the links of one participant (the 1D side's links to the 2D side and
/// to a heart participant write one file).
pub type SharedRecorder = Rc<RefCell<Recorder>>;

/// Wraps a link so that every message sent or received through it — including the run headers
/// and heartbeats exchanged by the provided protocol methods — is also written to a
/// [`Recorder`]. One participant of a run (the 1D side) records; it sees both directions.
#[derive(Debug)]
pub struct RecordingLink<L: Link> {
    link: L,
    recorder: SharedRecorder,
}

impl<L: Link> RecordingLink<L> {
    /// Records the traffic of `link` with `recorder`.
    pub fn new(link: L, recorder: Recorder) -> Self {
        Self {
            link,
            recorder: Rc::new(RefCell::new(recorder)),
        }
    }

    /// Records the traffic of `link` with the recorder of another link, into the same file.
    pub fn sharing(link: L, recorder: &SharedRecorder) -> Self {
        Self {
            link,
            recorder: recorder.clone(),
        }
    }

    /// The recorder, to share with [`RecordingLink::sharing`].
    pub fn shared(&self) -> &SharedRecorder {
        &self.recorder
    }

    /// The recorder, e.g. to call [`Recorder::tick`] while idle.
    pub fn recorder(&mut self) -> RefMut<'_, Recorder> {
        self.recorder.borrow_mut()
    }

    /// Splits into the link and the recorder (still shared with the links that share it).
    pub fn into_parts(self) -> (L, SharedRecorder) {
        (self.link, self.recorder)
    }

    fn log<M: Message>(&mut self, msg: &M) -> Result<(), LinkError> {
        let now = unix_now_ns();
        self.recorder
            .borrow_mut()
            .record_at(msg, now, now)
            .map_err(|source| LinkError::Recording {
                source: Box::new(source),
            })
    }
}

/// Finishes a shared recorder once no link holds it any more; while one still does, it only
/// flushes (the last holder's drop finalises the file).
pub fn finish_shared(recorder: SharedRecorder) -> Result<RecordSummary, RecordError> {
    match Rc::try_unwrap(recorder) {
        Ok(r) => r.into_inner().finish(),
        Err(shared) => {
            let mut r = shared.borrow_mut();
            r.flush()?;
            Ok(RecordSummary {
                path: r.path().to_path_buf(),
                counts: r.counts(),
            })
        }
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
            .borrow_mut()
            .tick()
            .map_err(|source| LinkError::Recording {
                source: Box::new(source),
            })?;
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
        finish_shared(recorder).map_err(|source| LinkError::Recording {
            source: Box::new(source),
        })?;
        closed
    }
}
