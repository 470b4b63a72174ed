//! iceoryx2 transport: zero-copy shared memory between processes on one host.
//!
//! Layout of one run (names from [`Topics`]):
//! - one publish-subscribe service per topic, `hemocosim/<run id>/<topic>`, carrying the `msgs`
//!   type itself (loaned, written in place, sent — no serialisation);
//! - one event service per participant, `hemocosim/<run id>/wake/<participant>`: a sender
//!   notifies its partner's service after each publication, so a blocked receiver wakes without
//!   polling;
//! - one node per participant, named `hemocosim/<run id>/<participant>`, whose liveness the
//!   partner watches: iceoryx2 tells a node whose process died (`NodeState::Dead`) from one that
//!   left (no longer listed).
//!
//! At start-up the link removes the stale resources of every dead node on the host, so a restart
//! after a crash opens clean services.

use super::{Link, LinkError, LinkOptions, PartnerStatus, LIVENESS_POLL};
use crate::msgs::{
    CouplingIteration, HeartLoad, HeartOutput, InterfaceState, LesionResponse, Message,
    Participant, RunHeader, StepTiming, Topic, Topics,
};
use ::iceoryx2::node::NodeView;
use ::iceoryx2::port::listener::Listener;
use ::iceoryx2::port::notifier::Notifier;
use ::iceoryx2::port::publisher::Publisher;
use ::iceoryx2::port::subscriber::Subscriber;
use ::iceoryx2::prelude::*;
use std::any::Any;
use std::time::{Duration, Instant};

const BACKEND: &str = "iceoryx2";

/// Subscriber queue depth per topic. The request/response topics never hold more than one
/// outstanding message; the side channels keep the newest `BUFFER` and overwrite older ones.
const BUFFER: usize = 64;

fn err(context: impl Into<String>, e: impl std::fmt::Display) -> LinkError {
    LinkError::backend(BACKEND, context, e)
}

/// The name of `who`'s node in the run with `topics`.
pub fn node_name(topics: &Topics, who: Participant) -> String {
    format!("{}/{}", topics.prefix(), who.name())
}

struct Ports<M: Message> {
    publisher: Publisher<ipc::Service, M, ()>,
    subscriber: Subscriber<ipc::Service, M, ()>,
}

impl<M: Message> Ports<M> {
    fn open(node: &Node<ipc::Service>, topics: &Topics) -> Result<Self, LinkError> {
        let name = topics.name(M::TOPIC);
        let service_name =
            ServiceName::new(&name).map_err(|e| err(format!("service name {name:?}"), e))?;
        let service = node
            .service_builder(&service_name)
            .publish_subscribe::<M>()
            .max_publishers(8)
            .max_subscribers(8)
            .max_nodes(8)
            .subscriber_max_buffer_size(BUFFER)
            .history_size(0)
            .enable_safe_overflow(true)
            .open_or_create()
            .map_err(|e| err(format!("opening service {name}"), e))?;
        let publisher = service
            .publisher_builder()
            .create()
            .map_err(|e| err(format!("creating the publisher of {name}"), e))?;
        let subscriber = service
            .subscriber_builder()
            .buffer_size(BUFFER)
            .create()
            .map_err(|e| err(format!("creating the subscriber of {name}"), e))?;
        Ok(Self {
            publisher,
            subscriber,
        })
    }

    fn send(&self, msg: &M) -> Result<(), LinkError> {
        let sample = self
            .publisher
            .loan_uninit()
            .map_err(|e| err(format!("loaning a {}", M::TYPE_NAME), e))?;
        sample
            .write_payload(*msg)
            .send()
            .map_err(|e| err(format!("sending a {}", M::TYPE_NAME), e))?;
        Ok(())
    }

    /// The next sample from another publisher than ours.
    fn receive(&self) -> Result<Option<M>, LinkError> {
        let own = self.publisher.id();
        loop {
            match self.subscriber.receive() {
                Ok(Some(sample)) => {
                    if sample.origin() == own {
                        continue;
                    }
                    return Ok(Some(*sample.payload()));
                }
                Ok(None) => return Ok(None),
                Err(e) => return Err(err(format!("receiving a {}", M::TYPE_NAME), e)),
            }
        }
    }
}

/// One participant's iceoryx2 link. Not `Send`: iceoryx2 ports stay on the thread that made them.
pub struct Iceoryx2Link {
    options: LinkOptions,
    partner_node: String,
    interface: Ports<InterfaceState>,
    response: Ports<LesionResponse>,
    header: Ports<RunHeader>,
    iteration: Ports<CouplingIteration>,
    timing: Ports<StepTiming>,
    heart_load: Ports<HeartLoad>,
    heart_output: Ports<HeartOutput>,
    listener: Listener<ipc::Service>,
    notifier: Notifier<ipc::Service>,
    status: PartnerStatus,
    seen_partner: bool,
    last_check: Option<Instant>,
    // Dropped last: the ports above belong to it.
    node: Node<ipc::Service>,
}

impl std::fmt::Debug for Iceoryx2Link {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Iceoryx2Link")
            .field("options", &self.options)
            .field("node", &self.node.name().as_str())
            .field("partner_node", &self.partner_node)
            .field("status", &self.status)
            .finish()
    }
}

impl Iceoryx2Link {
    /// Opens the link of `options.local` in `options.run_id`: creates the node (after removing
    /// dead nodes' stale resources), the topic services and the wake-up events.
    ///
    /// Fails if another live process already holds this participant's node in this run.
    pub fn open(options: LinkOptions) -> Result<Self, LinkError> {
        let topics = Topics::new(&options.run_id);
        let my_name = node_name(&topics, options.local);
        let partner_node = node_name(&topics, options.partner);

        let node_name =
            NodeName::new(&my_name).map_err(|e| err(format!("node name {my_name:?}"), e))?;
        let node = NodeBuilder::new()
            .name(&node_name)
            // Signals belong to the application (Ctrl-C finalises the MCAP file), not to us.
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|e| err(format!("creating node {my_name}"), e))?;
        let cleaned = node.try_cleanup_dead_nodes();
        if cleaned.cleanups > 0 || cleaned.failed_cleanups > 0 {
            tracing::info!(
                cleaned = cleaned.cleanups,
                failed = cleaned.failed_cleanups,
                "removed stale iceoryx2 resources of dead nodes"
            );
        }

        let mut duplicate = false;
        Node::<ipc::Service>::list(node.config(), |state| {
            if let NodeState::Alive(view) = &state {
                if view.id() != node.id()
                    && view
                        .details()
                        .as_ref()
                        .is_some_and(|d| d.name().as_str() == my_name)
                {
                    duplicate = true;
                    return CallbackProgression::Stop;
                }
            }
            CallbackProgression::Continue
        })
        .map_err(|e| err("listing nodes", e))?;
        if duplicate {
            return Err(err(
                format!("opening {} in run {}", options.local, options.run_id),
                "another live process already runs this participant in this run",
            ));
        }

        let wake = |who: Participant| -> Result<_, LinkError> {
            let name = format!("{}/wake/{}", topics.prefix(), who.name());
            let sn = ServiceName::new(&name).map_err(|e| err(format!("service {name:?}"), e))?;
            node.service_builder(&sn)
                .event()
                .max_notifiers(8)
                .max_listeners(2)
                .max_nodes(8)
                .open_or_create()
                .map_err(|e| err(format!("opening event service {name}"), e))
        };
        let listener = wake(options.local)?
            .listener_builder()
            .create()
            .map_err(|e| err("creating the wake-up listener", e))?;
        let notifier = wake(options.partner)?
            .notifier_builder()
            .create()
            .map_err(|e| err("creating the wake-up notifier", e))?;

        Ok(Self {
            interface: Ports::open(&node, &topics)?,
            response: Ports::open(&node, &topics)?,
            header: Ports::open(&node, &topics)?,
            iteration: Ports::open(&node, &topics)?,
            timing: Ports::open(&node, &topics)?,
            heart_load: Ports::open(&node, &topics)?,
            heart_output: Ports::open(&node, &topics)?,
            listener,
            notifier,
            status: PartnerStatus::Unknown,
            seen_partner: false,
            last_check: None,
            partner_node,
            options,
            node,
        })
    }

    fn ports<M: Message>(&self) -> &Ports<M> {
        let any: &dyn Any = match M::TOPIC {
            Topic::Interface => &self.interface,
            Topic::Response => &self.response,
            Topic::Header => &self.header,
            Topic::Iteration => &self.iteration,
            Topic::Timing => &self.timing,
            Topic::HeartLoad => &self.heart_load,
            Topic::HeartOutput => &self.heart_output,
        };
        any.downcast_ref()
            .expect("each topic's ports carry that topic's type")
    }

    /// Looks the partner's node up; removes its resources if its process died.
    fn refresh_status(&mut self) {
        let mut found: Option<NodeState<ipc::Service>> = None;
        let listed = Node::<ipc::Service>::list(self.node.config(), |state| {
            let name_matches = |d: &Option<::iceoryx2::node::NodeDetails>| {
                d.as_ref()
                    .is_some_and(|d| d.name().as_str() == self.partner_node)
            };
            let hit = match &state {
                NodeState::Alive(v) => name_matches(v.details()),
                NodeState::Dead(v) => name_matches(v.details()),
                NodeState::Inaccessible(_) | NodeState::Undefined(_) => false,
            };
            if hit {
                let alive = matches!(state, NodeState::Alive(_));
                found = Some(state);
                if alive {
                    return CallbackProgression::Stop;
                }
            }
            CallbackProgression::Continue
        });
        if listed.is_err() {
            // Listing failed transiently (e.g. interrupted): keep the last known status.
            return;
        }
        self.status = match (found, &self.status) {
            (Some(NodeState::Alive(_)), PartnerStatus::Lost(r)) => PartnerStatus::Lost(r.clone()),
            (Some(NodeState::Alive(_)), _) => PartnerStatus::Alive,
            (Some(NodeState::Dead(dead)), _) => {
                let pid = dead
                    .details()
                    .as_ref()
                    .map(|d| d.process_id().value())
                    .unwrap_or(0);
                // Free the dead partner's ports; another process may be doing the same.
                let _ = dead.try_remove_stale_resources();
                PartnerStatus::Lost(format!("its process (pid {pid}) died"))
            }
            (_, PartnerStatus::Alive) => PartnerStatus::Lost("it closed its link".into()),
            (None, PartnerStatus::Unknown) if self.seen_partner => {
                PartnerStatus::Lost("it closed its link".into())
            }
            (_, s) => s.clone(),
        };
    }
}

impl Link for Iceoryx2Link {
    fn backend(&self) -> &'static str {
        BACKEND
    }

    fn options(&self) -> &LinkOptions {
        &self.options
    }

    fn send<M: Message>(&mut self, msg: &M) -> Result<(), LinkError> {
        self.ports::<M>().send(msg)?;
        self.notifier
            .notify()
            .map_err(|e| err("waking the partner", e))?;
        Ok(())
    }

    fn try_recv<M: Message>(&mut self) -> Result<Option<M>, LinkError> {
        let partner = self.options.partner;
        loop {
            let Some(m) = self.ports::<M>().receive()? else {
                return Ok(None);
            };
            // Run headers are accepted from the partner only (a recorder or a heart model
            // publishes its own).
            if let Some(h) = (&m as &dyn Any).downcast_ref::<RunHeader>() {
                if h.participant != partner {
                    continue;
                }
                // The partner existed, even if it leaves before we list the nodes.
                self.seen_partner = true;
            }
            return Ok(Some(m));
        }
    }

    fn wait(&mut self, timeout: Duration) -> Result<(), LinkError> {
        self.listener
            .timed_wait(|_| {}, timeout)
            .map_err(|e| err("waiting for a wake-up", e))?;
        Ok(())
    }

    fn partner_status(&mut self) -> PartnerStatus {
        let due = self
            .last_check
            .is_none_or(|t| t.elapsed() >= LIVENESS_POLL / 2);
        if due {
            self.refresh_status();
            self.last_check = Some(Instant::now());
        }
        self.status.clone()
    }

    fn spin_budget(&self) -> Duration {
        self.options.spin.unwrap_or(Duration::from_micros(50))
    }

    fn close(self) -> Result<(), LinkError> {
        // Dropping the ports and then the node removes them from the services and the node list;
        // the partner sees the node disappear.
        drop(self);
        Ok(())
    }
}
