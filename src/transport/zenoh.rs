//! zenoh transport: peer-to-peer TCP, TLS or QUIC between processes on one host or on two hosts.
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
//! `listen` / `connect` endpoints. Over TLS (`tls/` endpoints, TCP) or QUIC (`quic/` endpoints,
//! UDP, TLS 1.3 inside) the settings are handed to zenoh's `transport/link/tls` unchanged (both
//! links read the same keys); [`ZenohOptions::validate`] checks that each side has the keys its
//! endpoints need (the listener its certificate and key, with mutual TLS the connector too).
//! QUIC links run on one QUIC stream (`multistream=0`): zenoh 1.10's stream per priority drops
//! links now and then.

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
    /// Endpoints to listen on, e.g. `tcp/127.0.0.1:7447`, `tls/10.0.0.1:7447` or
    /// `quic/10.0.0.1:7447`.
    pub listen: Vec<String>,
    /// Endpoints of peers to connect to; connection is retried in the background.
    pub connect: Vec<String>,
    /// Link lease [s]: a peer that is silent this long (cut cable, frozen host) is dropped,
    /// which the partner sees as loss. Keep-alives go out four times per lease. Range 0.1–60 s.
    pub lease: Duration,
    /// TLS settings of `tls/` and `quic/` links: a JSON object handed unchanged to zenoh's
    /// `transport/link/tls`, which both links read. Its keys
    /// (zenoh 1.10): `root_ca_certificate` (PEM file of the CA that signed the partner's
    /// certificate; the connector also trusts the public Web PKI roots), `listen_certificate`
    /// and `listen_private_key` (PEM files of the listening side), `enable_mtls` (bool: the
    /// listener demands a client certificate too), `connect_certificate` and
    /// `connect_private_key` (PEM files of the connecting side, for mutual TLS),
    /// `verify_name_on_connect` (bool, default true: the listener's certificate must name the
    /// address dialled, IP or DNS name), `close_link_on_expiration` (bool); each file key also
    /// has a `…_base64` variant that holds the PEM text in base64 instead of a path. Given
    /// exactly when every endpoint is a `tls/` or `quic/` one.
    pub tls: Option<serde_json::Value>,
    /// zenoh's low-latency unicast transport (no batching queues, no QoS priorities). Both
    /// ends of a link must agree. Default on. Not used over TLS or QUIC: with zenoh 1.10 the
    /// low-latency transport loses its framing on a TLS link under traffic both ways (the
    /// receiver reads a message as a length, "Batch len is invalid", and drops the link; seen
    /// in about one in three runs of the TLS conformance tests), so TLS links keep zenoh's
    /// batching transport; QUIC links keep it too, the configuration their reliability was
    /// measured with.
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
        self.validate_tls()
    }

    /// TLS settings given exactly with `tls/` or `quic/` endpoints, holding the keys those
    /// endpoints need.
    fn validate_tls(&self) -> Result<(), LinkError> {
        let bad = |field: &str, why: String| Err(err(format!("zenoh option {field}"), why));
        let mut endpoints = self.listen.iter().chain(&self.connect);
        let Some(tls) = &self.tls else {
            return match endpoints.find(|e| is_secure(e)) {
                Some(e) => bad(
                    "tls",
                    format!(
                        "the endpoint {e:?} needs TLS settings (listen_certificate and \
                         listen_private_key to listen, root_ca_certificate to trust a private CA)"
                    ),
                ),
                None => Ok(()),
            };
        };
        let Some(keys) = tls.as_object() else {
            return bad(
                "tls",
                format!("must be an object of zenoh's transport/link/tls keys, got {tls}"),
            );
        };
        if let Some(e) = endpoints.find(|e| !is_secure(e)) {
            return bad(
                "tls",
                format!("is given, so every endpoint must be a tls/ or quic/ one, got {e:?}"),
            );
        }
        let has = |key: &str| keys.contains_key(key) || keys.contains_key(&format!("{key}_base64"));
        let mtls = keys.get("enable_mtls") == Some(&serde_json::Value::Bool(true));
        let mut needed: Vec<(&str, &str)> = Vec::new();
        if !self.listen.is_empty() {
            needed.push((
                "listen_certificate",
                "a tls/ or quic/ endpoint to listen on",
            ));
            needed.push((
                "listen_private_key",
                "a tls/ or quic/ endpoint to listen on",
            ));
            if mtls {
                needed.push(("root_ca_certificate", "enable_mtls on a listening side"));
            }
        }
        if !self.connect.is_empty() && mtls {
            needed.push(("connect_certificate", "enable_mtls on a connecting side"));
            needed.push(("connect_private_key", "enable_mtls on a connecting side"));
        }
        match needed.into_iter().find(|(key, _)| !has(key)) {
            Some((key, why)) => bad(
                &format!("tls.{key}"),
                format!("{why} needs it (a PEM file path, or {key}_base64)"),
            ),
            None => Ok(()),
        }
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
        let endpoints = |e: &[String]| {
            let e: Vec<String> = e.iter().map(|e| single_stream(e)).collect();
            serde_json::to_string(&e).unwrap_or_default()
        };
        set("listen/endpoints", endpoints(&self.listen))?;
        set("connect/endpoints", endpoints(&self.connect))?;
        set(
            "transport/link/tx/lease",
            (self.lease.as_millis() as u64).to_string(),
        )?;
        set("transport/link/tx/keep_alive", "4".into())?;
        if self.low_latency && self.tls.is_none() {
            set("transport/unicast/lowlatency", "true".into())?;
            set("transport/unicast/qos/enabled", "false".into())?;
        } else {
            // The batching transport drops a droppable message (timings, heartbeats, beacons)
            // when no batch frees up within 1 ms; every express message takes a batch, and with
            // zenoh's default of 2 a busy machine drops timings. 16 is zenoh's maximum.
            set("transport/link/tx/queue/size/data", "16".into())?;
        }
        if let Some(tls) = &self.tls {
            set("transport/link/tls", tls.to_string())?;
        }
        Ok(c)
    }
}

/// `endpoint` as handed to zenoh: a `quic/` endpoint that does not choose its `multistream`
/// mode gets `multistream=0`, one QUIC stream for every priority. zenoh 1.10's default (one
/// QUIC stream per priority) loses the link now and then: in 7 of 10 runs of the QUIC
/// conformance tests a response never arrived, a partner was reported lost or closing the
/// session timed out; with one stream, none in 22 runs.
fn single_stream(endpoint: &str) -> String {
    if !endpoint.starts_with("quic/") || endpoint.contains("multistream=") {
        return endpoint.to_string();
    }
    let (address, config) = endpoint.split_at(endpoint.find('#').unwrap_or(endpoint.len()));
    let sep = if address.contains('?') { ';' } else { '?' };
    format!("{address}{sep}multistream=0{config}")
}

/// A `tls/` (TCP) or `quic/` (UDP) endpoint: a link that takes the TLS settings.
fn is_secure(endpoint: &str) -> bool {
    endpoint.starts_with("tls/") || endpoint.starts_with("quic/")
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

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn options(local: Participant, endpoint: &str) -> ZenohOptions {
        let mut o = ZenohOptions::loopback(&RunId::new("tls-validate").unwrap(), local);
        if local == Participant::Net1d {
            o.listen = vec![endpoint.into()];
        } else {
            o.connect = vec![endpoint.into()];
        }
        o
    }

    fn refusal(o: &ZenohOptions) -> String {
        o.validate().expect_err("must be refused").to_string()
    }

    /// TLS settings come exactly with `tls/` endpoints; the refusal names the endpoint.
    #[test]
    fn tls_settings_come_with_tls_endpoints() {
        let mut o = options(Participant::Net1d, "tls/127.0.0.1:7447");
        let e = refusal(&o);
        assert!(
            e.contains("zenoh option tls") && e.contains("tls/127.0.0.1:7447"),
            "{e}"
        );
        o.tls = Some(json!({"listen_certificate": "c.pem", "listen_private_key": "k.pem"}));
        o.validate().unwrap();
        o.listen.push("tcp/127.0.0.1:7448".into());
        let e = refusal(&o);
        assert!(
            e.contains("every endpoint must be a tls/") && e.contains("tcp/"),
            "{e}"
        );
        o.listen.pop();
        o.tls = Some(json!(["listen_certificate"]));
        assert!(refusal(&o).contains("must be an object"));
    }

    /// `quic/` endpoints take the TLS settings as `tls/` ones do: refused without them, or
    /// beside a `tcp/` endpoint, or without the keys their side needs; they may sit beside
    /// `tls/` endpoints; and the session keeps the batching transport.
    #[test]
    fn quic_endpoints_take_the_tls_settings() {
        let mut l = options(Participant::Net1d, "quic/127.0.0.1:7447");
        let e = refusal(&l);
        assert!(
            e.contains("zenoh option tls") && e.contains("quic/127.0.0.1:7447"),
            "{e}"
        );
        l.tls = Some(json!({"listen_certificate": "c.pem"}));
        let e = refusal(&l);
        assert!(
            e.contains("tls.listen_private_key") && e.contains("quic/"),
            "{e}"
        );
        l.tls = Some(json!({"listen_certificate": "c.pem", "listen_private_key": "k.pem"}));
        l.validate().unwrap();
        l.listen.push("tls/127.0.0.1:7448".into());
        l.validate().unwrap();
        l.listen.push("tcp/127.0.0.1:7449".into());
        let e = refusal(&l);
        assert!(
            e.contains("tls/ or quic/") && e.contains("tcp/127.0.0.1:7449"),
            "{e}"
        );

        let mut c = options(Participant::Local2d, "quic/127.0.0.1:7447");
        c.tls = Some(json!({"root_ca_certificate": "ca.pem", "enable_mtls": true}));
        assert!(refusal(&c).contains("tls.connect_certificate"));
        c.tls = Some(json!({"root_ca_certificate": "ca.pem"}));
        let config = c.to_config().unwrap();
        let connect = config.get_json("connect/endpoints").unwrap();
        assert!(
            connect.contains("quic/127.0.0.1:7447?multistream=0"),
            "{connect}"
        );
        for (given, handed) in [
            (
                "quic/127.0.0.1:7448?mixed_rel=0#iface=lo",
                "quic/127.0.0.1:7448?mixed_rel=0;multistream=0#iface=lo",
            ),
            (
                "quic/127.0.0.1:7449?multistream=1",
                "quic/127.0.0.1:7449?multistream=1",
            ),
            ("tls/127.0.0.1:7450", "tls/127.0.0.1:7450"),
        ] {
            assert_eq!(single_stream(given), handed);
        }
        assert_eq!(
            config.get_json("transport/unicast/lowlatency").unwrap(),
            "false"
        );
        assert_eq!(
            config
                .get_json("transport/link/tls/root_ca_certificate")
                .unwrap(),
            "\"ca.pem\""
        );
    }

    /// Each side needs its own keys: the listener its certificate and key (as a path or
    /// `…_base64`), with mutual TLS also the CA, and the connector then its certificate and key.
    #[test]
    fn each_side_needs_its_own_keys() {
        let mut l = options(Participant::Net1d, "tls/127.0.0.1:7447");
        l.tls = Some(json!({"listen_certificate": "c.pem"}));
        assert!(refusal(&l).contains("tls.listen_private_key"));
        l.tls = Some(json!({"listen_certificate": "c.pem", "listen_private_key_base64": "LS0t"}));
        l.validate().unwrap();
        l.tls = Some(json!({
            "listen_certificate": "c.pem", "listen_private_key": "k.pem", "enable_mtls": true
        }));
        assert!(refusal(&l).contains("tls.root_ca_certificate"));

        let mut c = options(Participant::Local2d, "tls/127.0.0.1:7447");
        c.tls = Some(json!({"root_ca_certificate": "ca.pem"}));
        c.validate().unwrap();
        c.tls = Some(json!({"root_ca_certificate": "ca.pem", "enable_mtls": true}));
        let e = refusal(&c);
        assert!(
            e.contains("tls.connect_certificate") && e.contains("enable_mtls"),
            "{e}"
        );
    }

    /// Regression: the low-latency transport loses its framing over TLS links (zenoh 1.10),
    /// so a TLS session keeps the batching transport; a TCP session uses the low-latency one.
    #[test]
    fn tls_links_keep_the_batching_transport() {
        let lowlatency = |o: &ZenohOptions| {
            o.to_config()
                .unwrap()
                .get_json("transport/unicast/lowlatency")
                .unwrap()
        };
        let mut o = options(Participant::Local2d, "tcp/127.0.0.1:7447");
        assert_eq!(lowlatency(&o), "true");
        o.connect = vec!["tls/127.0.0.1:7447".into()];
        o.tls = Some(json!({"root_ca_certificate": "ca.pem"}));
        assert!(o.low_latency);
        assert_eq!(lowlatency(&o), "false");
        let queue = o
            .to_config()
            .unwrap()
            .get_json("transport/link/tx/queue/size/data");
        assert_eq!(queue.unwrap(), "16");
    }
}
