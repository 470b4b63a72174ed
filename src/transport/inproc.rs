//! In-process transport: participants are threads of one process, messages travel by value over
//! channels. It is the reference implementation of [`Link`] — no serialisation, no middleware —
//! and what the conformance suite and the in-process coupling run on.
//!
//! A [`Bus`] is a registry of runs; each [`InProcLink`] registers its participant under its run
//! id, so two runs on one bus never see each other's messages. Dropping or closing a link
//! deregisters it, which its partner observes as [`PartnerStatus::Lost`].

use super::{Envelope, Inbox, Link, LinkError, LinkOptions, PartnerStatus};
use crate::msgs::{Message, Participant};
use std::collections::HashMap;
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender};
use std::sync::{Arc, Mutex, MutexGuard, OnceLock};
use std::time::Duration;

const BACKEND: &str = "in-process";

/// What travels on an in-process channel.
#[derive(Debug)]
enum Inbound {
    Msg(Envelope),
    /// Someone joined or left the run: re-check the partner.
    Membership,
}

#[derive(Debug)]
struct Member {
    who: Participant,
    tx: Sender<Inbound>,
}

type Registry = HashMap<String, Vec<Member>>;

/// A registry of in-process runs. Cloning gives another handle to the same registry.
#[derive(Debug, Clone, Default)]
pub struct Bus {
    runs: Arc<Mutex<Registry>>,
}

impl Bus {
    /// A new, empty bus.
    pub fn new() -> Self {
        Self::default()
    }

    /// The process-wide bus, for callers that do not pass one around.
    pub fn global() -> Self {
        static GLOBAL: OnceLock<Bus> = OnceLock::new();
        GLOBAL.get_or_init(Bus::new).clone()
    }

    fn lock(&self) -> MutexGuard<'_, Registry> {
        // A panicking participant thread must not take the others down with a poisoned lock.
        self.runs.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Opens the link of `options.local` in `options.run_id`.
    ///
    /// Fails if that participant already has an open link in this run.
    pub fn open(&self, options: LinkOptions) -> Result<InProcLink, LinkError> {
        let (tx, rx) = mpsc::channel();
        {
            let mut runs = self.lock();
            let members = runs.entry(options.run_id.to_string()).or_default();
            if members.iter().any(|m| m.who == options.local) {
                return Err(LinkError::backend(
                    BACKEND,
                    format!("opening {} in run {}", options.local, options.run_id),
                    "this participant already has an open link in this run",
                ));
            }
            for m in members.iter() {
                let _ = m.tx.send(Inbound::Membership);
            }
            members.push(Member {
                who: options.local,
                tx,
            });
        }
        Ok(InProcLink {
            bus: self.clone(),
            options,
            rx,
            inbox: Inbox::default(),
            seen_partner: false,
            open: true,
        })
    }
}

/// One participant's in-process link. Not `Sync`; move it into the participant's thread.
#[derive(Debug)]
pub struct InProcLink {
    bus: Bus,
    options: LinkOptions,
    rx: Receiver<Inbound>,
    inbox: Inbox,
    seen_partner: bool,
    open: bool,
}

impl InProcLink {
    fn accept(&mut self, inbound: Inbound) {
        if let Inbound::Msg(env) = inbound {
            if let Envelope::Header(h) = env {
                if h.participant != self.options.partner {
                    return;
                }
                // The partner existed, even if it leaves before we look at the registry.
                self.seen_partner = true;
            }
            self.inbox.push(env);
        }
    }

    fn drain(&mut self) {
        while let Ok(inbound) = self.rx.try_recv() {
            self.accept(inbound);
        }
    }

    fn deregister(&mut self) {
        if !self.open {
            return;
        }
        self.open = false;
        let mut runs = self.bus.lock();
        let key = self.options.run_id.to_string();
        if let Some(members) = runs.get_mut(&key) {
            members.retain(|m| m.who != self.options.local);
            for m in members.iter() {
                let _ = m.tx.send(Inbound::Membership);
            }
            if members.is_empty() {
                runs.remove(&key);
            }
        }
    }
}

impl Link for InProcLink {
    fn backend(&self) -> &'static str {
        BACKEND
    }

    fn options(&self) -> &LinkOptions {
        &self.options
    }

    fn send<M: Message>(&mut self, msg: &M) -> Result<(), LinkError> {
        if !self.open {
            return Err(LinkError::Closed);
        }
        let env = Envelope::wrap(msg);
        let runs = self.bus.lock();
        if let Some(members) = runs.get(self.options.run_id.as_str()) {
            for m in members.iter().filter(|m| m.who != self.options.local) {
                // A receiver that has just dropped is the partner-loss path, not a send error.
                let _ = m.tx.send(Inbound::Msg(env));
            }
        }
        Ok(())
    }

    fn try_recv<M: Message>(&mut self) -> Result<Option<M>, LinkError> {
        if !self.open {
            return Err(LinkError::Closed);
        }
        self.drain();
        Ok(self.inbox.pop::<M>())
    }

    fn wait(&mut self, timeout: Duration) -> Result<(), LinkError> {
        match self.rx.recv_timeout(timeout) {
            Ok(inbound) => {
                self.accept(inbound);
                Ok(())
            }
            Err(RecvTimeoutError::Timeout) => Ok(()),
            // Our own sender lives in the registry while we are open; never disconnected then.
            Err(RecvTimeoutError::Disconnected) => Err(LinkError::Closed),
        }
    }

    fn partner_status(&mut self) -> PartnerStatus {
        let present = self
            .bus
            .lock()
            .get(self.options.run_id.as_str())
            .is_some_and(|ms| ms.iter().any(|m| m.who == self.options.partner));
        match (present, self.seen_partner) {
            (true, _) => {
                self.seen_partner = true;
                PartnerStatus::Alive
            }
            (false, true) => PartnerStatus::Lost("it closed its in-process link".into()),
            (false, false) => PartnerStatus::Unknown,
        }
    }

    fn spin_budget(&self) -> Duration {
        self.options.spin.unwrap_or(Duration::from_micros(20))
    }

    fn close(mut self) -> Result<(), LinkError> {
        self.deregister();
        Ok(())
    }
}

impl Drop for InProcLink {
    fn drop(&mut self) {
        self.deregister();
    }
}
