//! Heartbeat pacing: every participant sends a heartbeat on its link at most once per
//! [`HEARTBEAT`], between its exchanges, so that a partner blocked in a long solve is not
//! taken for lost and a recorder gets its periodic flush.

use crate::transport::{Link, LinkError};
use std::time::{Duration, Instant};

/// Interval between heartbeats and recorder flush checks of a running participant.
pub const HEARTBEAT: Duration = Duration::from_secs(1);

/// The heartbeats of one participant: numbered from 1, sent when [`HEARTBEAT`] has passed
/// since the last one (or since the pacer was made).
#[derive(Debug)]
pub struct Heartbeat {
    beat: u64,
    last: Instant,
}

impl Default for Heartbeat {
    fn default() -> Self {
        Self::new()
    }
}

impl Heartbeat {
    /// A pacer whose first heartbeat is due one interval from now.
    pub fn new() -> Self {
        Self {
            beat: 1,
            last: Instant::now(),
        }
    }

    /// Sends the next heartbeat on `link` if one is due; returns whether it did (the moment
    /// for other periodic work, such as a recorder's flush check).
    pub fn tick<L: Link>(&mut self, link: &mut L) -> Result<bool, LinkError> {
        if self.last.elapsed() < HEARTBEAT {
            return Ok(false);
        }
        link.heartbeat(self.beat)?;
        self.beat += 1;
        self.last = Instant::now();
        Ok(true)
    }
}
