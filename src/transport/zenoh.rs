//! zenoh transport: peer-to-peer TCP between processes on one host or on two hosts.
//!
//! Layout of one run (key expressions from [`Topics`]):
//! - one publisher and one subscriber per topic on `hemocosim/<run id>/<topic>`; messages travel
//!   as their JSON form (the same bytes the recorder stores); subscribers accept remote
//!   publications only, so a participant never reads back its own;
//! - one liveliness token per participant, `hemocosim/<run id>/alive/<participant>`; the partner
//!   subscribes to it with history, so it sees the token appear, and disappear when the partner
//!   closes its session, its process dies (the TCP connection drops) or the link lease expires;
//! - one liveness beacon per participant, `hemocosim/<run id>/beacon/<participant>`, an empty
//!   put every 100 ms from a background thread. zenoh can withdraw one route to a token that
//!   is still alive (seen on loopback when a connection is replaced), so a vanished token counts
//!   as loss only once the beacon has been silent for 350 ms as well. Loss of a killed partner is
//!   noticed in about 0.35 s.
//!
//! The session runs in peer mode with multicast scouting off. By default it stays on the
//! loopback interface: the 1D network listens on `tcp/127.0.0.1:<port of the run id>` and every
//! other participant connects there (see [`ZenohOptions::loopback`]); two hosts give explicit
//! `listen` / `connect` endpoints. TLS settings are handed to zenoh's `transport/link/tls`
//! unchanged.

use super::{Envelope, Inbox, Link, LinkError, LinkOptions, PartnerStatus};
use crate::msgs::{Message, Participant, RunId, Topic, Topics};
use ::zenoh::liveliness::LivelinessToken;
use ::zenoh::pubsub::{Publisher, Subscriber};
use ::zenoh::qos::CongestionControl;
use ::zenoh::sample::{Locality, SampleKind};
use ::zenoh::{Session, Wait};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender};
use std::sync::Arc;
use std::time::Duration;

const BACKEND: &str = "zenoh";

/// Interval of the liveness beacon each link publishes from a background thread [s].
const BEACON_PERIOD: Duration = Duration::from_millis(100);
/// A vanished liveliness token means loss only once the partner's beacon has also been silent
/// this long [s]; zenoh may withdraw one route to a token that is still alive.
const BEACON_SILENCE: Duration = Duration::from_millis(350);

fn err(context: impl Into<String>, e: impl std::fmt::Display) -> LinkError {
    LinkError::backend(BACKEND, context, e)
}

/// Session settings of a zenoh link.
#[derive(Debug, Clone, PartialEq)]
pub struct ZenohOptions {
    /// Endpoints to listen on, e.g. `tcp/127.0.0.1:7447` or `tcp/10.0.0.1:7447`.
    pub listen: Vec<String>,
    /// Endpoints of peers to connect to; connection is retried in the background.
    pub connect: Vec<String>,
    /// Link lease [s]: a peer that is silent this long (cut cable, frozen host) is dropped,
    /// which the partner sees as loss. Keep-alives go out four times per lease. Range 0.1–60 s.
    pub lease: Duration,
    /// TLS settings, handed unchanged to zenoh's `transport/link/tls` (keys such as
    /// `root_ca_certificate`, `listen_private_key`, `listen_certificate`, `enable_mtls`,
    /// `connect_private_key`, `connect_certificate`); use `tls/` endpoints with it.
    pub tls: Option<serde_json::Value>,
    /// zenoh's low-latency unicast transport (no batching queues, no QoS priorities). Both
    /// ends of a link must agree. Default on.
    pub low_latency: bool,
}

impl ZenohOptions {
    /// Loopback-only defaults for `local` in run `run_id`: the 1D network listens on
    /// `tcp/127.0.0.1:<loopback_port(run_id)>`, every other participant connects to it.
    pub fn loopback(run_id: &RunId, local: Participant) -> Self {
        let endpoint = format!("tcp/127.0.0.1:{}", loopback_port(run_id));
        let (listen, connect) = if local == Participant::Net1d {
            (vec![endpoint], vec![])
        } else {
            (vec![], vec![endpoint])
        };
        Self {
            listen,
            connect,
            lease: Duration::from_secs(2),
            tls: None,
            low_latency: true,
        }
    }

    /// Checks the settings; the error names the field and the broken constraint.
    pub fn validate(&self) -> Result<(), LinkError> {
        let bad = |field: &str, why: String| Err(err(format!("zenoh option {field}"), why));
        if !(0.1..=60.0).contains(&self.lease.as_secs_f64()) {
            return bad(
                "lease",
                format!("must be 0.1 to 60 s, got {:?}", self.lease),
            );
        }
        if self.listen.is_empty() && self.connect.is_empty() {
            return bad(
                "listen/connect",
                "give at least one endpoint to listen on or connect to".into(),
            );
        }
        for e in self.listen.iter().chain(&self.connect) {
            if !e.contains('/') {
                return bad(
                    "listen/connect",
                    format!("{e:?} is not an endpoint such as tcp/127.0.0.1:7447"),
                );
            }
        }
        Ok(())
    }

    /// The zenoh configuration: peer mode, these endpoints, no multicast scouting.
    pub fn to_config(&self) -> Result<::zenoh::Config, LinkError> {
        self.validate()?;
        let mut c = ::zenoh::Config::default();
        let mut set = |key: &str, value: String| {
            c.insert_json5(key, &value)
                .map_err(|e| err(format!("zenoh config {key} = {value}"), e))
        };
        set("mode", "\"peer\"".into())?;
        set("scouting/multicast/enabled", "false".into())?;
        set(
            "listen/endpoints",
            serde_json::to_string(&self.listen).unwrap_or_default(),
        )?;
        set(
            "connect/endpoints",
            serde_json::to_string(&self.connect).unwrap_or_default(),
        )?;
        set(
            "transport/link/tx/lease",
            (self.lease.as_millis() as u64).to_string(),
        )?;
        set("transport/link/tx/keep_alive", "4".into())?;
        if self.low_latency {
            set("transport/unicast/lowlatency", "true".into())?;
            set("transport/unicast/qos/enabled", "false".into())?;
        }
        if let Some(tls) = &self.tls {
            set("transport/link/tls", tls.to_string())?;
        }
        Ok(c)
    }
}

/// The default loopback TCP port of a run: 20000–29999, derived from the run id (FNV-1a), so
/// that two runs on one host use different ports.
pub fn loopback_port(run_id: &RunId) -> u16 {
    let mut h: u32 = 0x811c_9dc5;
    for b in run_id.as_str().bytes() {
        h ^= u32::from(b);
        h = h.wrapping_mul(0x0100_0193);
    }
    20_000 + (h % 10_000) as u16
}

#[derive(Debug)]
enum Inbound {
    Msg(Envelope),
    PartnerUp,
    PartnerDown,
    Undecodable(String),
}

/// One participant's zenoh link.
pub struct ZenohLink {
    options: LinkOptions,
    rx: Receiver<Inbound>,
    inbox: Inbox,
    status: PartnerStatus,
    /// The partner's token was reported gone; believed once its beacon is silent too.
    suspect: bool,
    /// When the partner's last beacon arrived [ns since the Unix epoch], 0 before the first.
    last_beacon_ns: Arc<AtomicU64>,
    beacon_stop: Arc<AtomicBool>,
    beacon_thread: Option<std::thread::JoinHandle<()>>,
    _beacon_sub: Subscriber<()>,
    decode_error: Option<String>,
    buf: Vec<u8>,
    publishers: Vec<Publisher<'static>>,
    _subscribers: Vec<Subscriber<()>>,
    _alive_sub: Subscriber<()>,
    token: Option<LivelinessToken>,
    session: Session,
}

impl std::fmt::Debug for ZenohLink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ZenohLink")
            .field("options", &self.options)
            .field("zid", &self.session.zid())
            .field("status", &self.status)
            .finish()
    }
}

impl ZenohLink {
    /// Opens a session with `zenoh` settings and declares this participant's publishers,
    /// subscribers and liveliness token in run `options.run_id`.
    pub fn open(options: LinkOptions, zenoh: &ZenohOptions) -> Result<Self, LinkError> {
        let config = zenoh.to_config()?;
        let session = ::zenoh::open(config)
            .wait()
            .map_err(|e| err("opening the session", e))?;
        let topics = Topics::new(&options.run_id);
        let (tx, rx) = mpsc::channel();

        let mut publishers = Vec::with_capacity(Topic::ALL.len());
        let mut subscribers = Vec::with_capacity(Topic::ALL.len());
        for topic in Topic::ALL {
            let key = topics.name(topic);
            let lossless = matches!(
                topic,
                Topic::Interface | Topic::Response | Topic::HeartLoad | Topic::HeartOutput
            );
            let publisher = session
                .declare_publisher(key.clone())
                .express(true)
                .congestion_control(if lossless {
                    CongestionControl::Block
                } else {
                    CongestionControl::Drop
                })
                .wait()
                .map_err(|e| err(format!("declaring the publisher of {key}"), e))?;
            publishers.push(publisher);
            let tx: Sender<Inbound> = tx.clone();
            let subscriber = session
                .declare_subscriber(key.clone())
                .allowed_origin(Locality::Remote)
                .callback(move |sample| {
                    let bytes = sample.payload().to_bytes();
                    let inbound = match Envelope::from_json(topic, &bytes) {
                        Ok(env) => Inbound::Msg(env),
                        Err(e) => Inbound::Undecodable(e.to_string()),
                    };
                    let _ = tx.send(inbound);
                })
                .wait()
                .map_err(|e| err(format!("declaring the subscriber of {key}"), e))?;
            subscribers.push(subscriber);
        }

        let alive_key = |who: Participant| format!("{}/alive/{}", topics.prefix(), who.name());
        let partner_key = alive_key(options.partner);
        let alive_sub = session
            .liveliness()
            .declare_subscriber(partner_key.as_str())
            .history(true)
            .callback(move |sample| {
                let _ = tx.send(match sample.kind() {
                    SampleKind::Put => Inbound::PartnerUp,
                    SampleKind::Delete => Inbound::PartnerDown,
                });
            })
            .wait()
            .map_err(|e| err(format!("watching the liveliness of {partner_key}"), e))?;
        let beacon_key = |who: Participant| format!("{}/beacon/{}", topics.prefix(), who.name());
        let last_beacon_ns = Arc::new(AtomicU64::new(0));
        let last = last_beacon_ns.clone();
        let partner_beacon = beacon_key(options.partner);
        let beacon_sub = session
            .declare_subscriber(partner_beacon.as_str())
            .allowed_origin(Locality::Remote)
            .callback(move |_| last.store(super::unix_now_ns(), Ordering::Relaxed))
            .wait()
            .map_err(|e| err(format!("subscribing to {partner_beacon}"), e))?;
        let my_beacon = beacon_key(options.local);
        let beacon_pub = session
            .declare_publisher(my_beacon.clone())
            .express(true)
            .wait()
            .map_err(|e| err(format!("declaring the publisher of {my_beacon}"), e))?;
        let beacon_stop = Arc::new(AtomicBool::new(false));
        let stop = beacon_stop.clone();
        let beacon_thread = std::thread::Builder::new()
            .name(format!("zenoh-beacon-{}", options.local))
            .spawn(move || {
                while !stop.load(Ordering::Relaxed) {
                    let _ = beacon_pub.put(&[][..]).wait();
                    std::thread::sleep(BEACON_PERIOD);
                }
            })
            .map_err(|e| err("starting the beacon thread", e))?;
        let my_key = alive_key(options.local);
        let token = session
            .liveliness()
            .declare_token(my_key.clone())
            .wait()
            .map_err(|e| err(format!("declaring the liveliness token {my_key}"), e))?;

        Ok(Self {
            options,
            rx,
            inbox: Inbox::default(),
            status: PartnerStatus::Unknown,
            suspect: false,
            last_beacon_ns,
            beacon_stop,
            beacon_thread: Some(beacon_thread),
            _beacon_sub: beacon_sub,
            decode_error: None,
            buf: Vec::with_capacity(512),
            publishers,
            _subscribers: subscribers,
            _alive_sub: alive_sub,
            token: Some(token),
            session,
        })
    }

    fn accept(&mut self, inbound: Inbound) {
        match inbound {
            Inbound::Msg(env) => {
                if let Envelope::Header(h) = env {
                    if h.participant != self.options.partner {
                        return;
                    }
                }
                self.inbox.push(env);
            }
            Inbound::PartnerUp => {
                if !matches!(self.status, PartnerStatus::Lost(_)) {
                    self.status = PartnerStatus::Alive;
                }
            }
            Inbound::PartnerDown => self.suspect = true,
            Inbound::Undecodable(e) => self.decode_error = Some(e),
        }
    }

    fn stop_beacon(&mut self) {
        self.beacon_stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.beacon_thread.take() {
            let _ = t.join();
        }
    }

    fn drain(&mut self) -> Result<(), LinkError> {
        while let Ok(inbound) = self.rx.try_recv() {
            self.accept(inbound);
        }
        match self.decode_error.take() {
            Some(detail) => Err(err("receiving", detail)),
            None => Ok(()),
        }
    }
}

impl Drop for ZenohLink {
    fn drop(&mut self) {
        self.stop_beacon();
    }
}

impl Link for ZenohLink {
    fn backend(&self) -> &'static str {
        BACKEND
    }

    fn options(&self) -> &LinkOptions {
        &self.options
    }

    fn send<M: Message>(&mut self, msg: &M) -> Result<(), LinkError> {
        self.buf.clear();
        serde_json::to_writer(&mut self.buf, msg).map_err(|e| LinkError::Codec {
            op: "encode",
            type_name: M::TYPE_NAME,
            detail: e.to_string(),
        })?;
        let publisher = &self.publishers[super::topic_index(M::TOPIC)];
        publisher
            .put(self.buf.as_slice())
            .wait()
            .map_err(|e| err(format!("publishing a {}", M::TYPE_NAME), e))
    }

    fn try_recv<M: Message>(&mut self) -> Result<Option<M>, LinkError> {
        self.drain()?;
        Ok(self.inbox.pop::<M>())
    }

    fn wait(&mut self, timeout: Duration) -> Result<(), LinkError> {
        match self.rx.recv_timeout(timeout) {
            Ok(inbound) => {
                self.accept(inbound);
                Ok(())
            }
            Err(RecvTimeoutError::Timeout) => Ok(()),
            Err(RecvTimeoutError::Disconnected) => Err(LinkError::Closed),
        }
    }

    fn partner_status(&mut self) -> PartnerStatus {
        let _ = self.drain();
        if self.suspect && !matches!(self.status, PartnerStatus::Lost(_)) {
            let last = self.last_beacon_ns.load(Ordering::Relaxed);
            let silent = super::unix_now_ns().saturating_sub(last);
            if silent >= BEACON_SILENCE.as_nanos() as u64 {
                self.status = PartnerStatus::Lost(
                    "its liveliness token vanished (it closed its session, its process died or \
                     the network link was cut)"
                        .into(),
                );
            }
        }
        self.status.clone()
    }

    fn spin_budget(&self) -> Duration {
        self.options.spin.unwrap_or(Duration::from_micros(50))
    }

    fn close(mut self) -> Result<(), LinkError> {
        self.stop_beacon();
        if let Some(token) = self.token.take() {
            token
                .undeclare()
                .wait()
                .map_err(|e| err("withdrawing the liveliness token", e))?;
        }
        self.session
            .close()
            .wait()
            .map_err(|e| err("closing the session", e))
    }
}
