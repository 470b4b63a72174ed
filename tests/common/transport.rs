//! Shared pieces of the transport tests (and of the replay and recorder tests): one `Backend`
//! per transport, unique run ids, free loopback ports, and the message values the conformance
//! tests check bit for bit. The test certificates are in [`super::tls`].

#[cfg(feature = "zenoh")]
use super::tls;
use hemocosim::msgs::{flags, InterfaceState, LesionResponse, Participant, RunId};
use hemocosim::transport::inproc::{Bus, InProcLink};
use hemocosim::transport::{Link, LinkError, LinkOptions};
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::Arc;

/// Everything a participant needs to join one test run.
#[derive(Debug, Clone)]
pub struct Run {
    /// Unique per test and process.
    pub id: RunId,
    /// Loopback port the 1D side listens on (zenoh; TCP, or UDP for QUIC).
    pub port: u16,
}

impl Run {
    /// A fresh run: the id holds the process id and a counter, the port is free now.
    pub fn new(tag: &str) -> Self {
        static COUNTER: AtomicU32 = AtomicU32::new(0);
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let id = format!("t{}-{}-{}", std::process::id(), n, tag);
        let id = RunId::new(&id[..id.len().min(32)]).expect("valid test run id");
        Self {
            id,
            port: free_port(),
        }
    }
}

/// A loopback port nobody uses right now, over TCP nor over UDP (QUIC listens on UDP).
pub fn free_port() -> u16 {
    for _ in 0..100 {
        let l =
            std::net::TcpListener::bind("127.0.0.1:0").expect("bind an ephemeral loopback port");
        let port = l.local_addr().expect("local address").port();
        if std::net::UdpSocket::bind(("127.0.0.1", port)).is_ok() {
            return port;
        }
    }
    panic!("no loopback port free over both TCP and UDP in 100 tries");
}

/// A transport under test. `open` is called on the thread that uses the link.
pub trait Backend: Clone + Send + Sync + 'static {
    /// The link type.
    type L: Link;
    /// Opens `local`'s link in `run`, talking to `partner`.
    fn open(
        &self,
        run: &Run,
        local: Participant,
        partner: Participant,
    ) -> Result<Self::L, LinkError>;
}

/// The in-process reference transport.
#[derive(Debug, Clone, Default)]
pub struct InProc(pub Bus);

impl Backend for InProc {
    type L = InProcLink;
    fn open(
        &self,
        run: &Run,
        local: Participant,
        partner: Participant,
    ) -> Result<InProcLink, LinkError> {
        self.0.open(LinkOptions::new(run.id, local, partner))
    }
}

/// iceoryx2 shared memory.
#[cfg(feature = "iceoryx2")]
#[derive(Debug, Clone, Default)]
pub struct Iox;

#[cfg(feature = "iceoryx2")]
impl Backend for Iox {
    type L = hemocosim::transport::iceoryx2::Iceoryx2Link;
    fn open(
        &self,
        run: &Run,
        local: Participant,
        partner: Participant,
    ) -> Result<Self::L, LinkError> {
        hemocosim::transport::iceoryx2::Iceoryx2Link::open(LinkOptions::new(run.id, local, partner))
    }
}

/// zenoh peer mode on loopback, multicast scouting off.
#[cfg(feature = "zenoh")]
#[derive(Debug, Clone, Default)]
pub struct Zen;

#[cfg(feature = "zenoh")]
pub fn zenoh_options(run: &Run, local: Participant) -> hemocosim::transport::zenoh::ZenohOptions {
    let mut o = hemocosim::transport::zenoh::ZenohOptions::loopback(&run.id, local);
    let endpoint = format!("tcp/127.0.0.1:{}", run.port);
    if local == Participant::Net1d {
        o.listen = vec![endpoint];
    } else {
        o.connect = vec![endpoint];
    }
    o
}

/// How a zenoh backend sets up a participant's session; every setup is a [`Backend`].
#[cfg(feature = "zenoh")]
pub trait ZenohSetup: Clone + Send + Sync + 'static {
    /// The zenoh options of `local` in `run`.
    fn options(&self, run: &Run, local: Participant) -> hemocosim::transport::zenoh::ZenohOptions;
}

#[cfg(feature = "zenoh")]
impl ZenohSetup for Zen {
    fn options(&self, run: &Run, local: Participant) -> hemocosim::transport::zenoh::ZenohOptions {
        zenoh_options(run, local)
    }
}

#[cfg(feature = "zenoh")]
impl<Z: ZenohSetup> Backend for Z {
    type L = hemocosim::transport::zenoh::ZenohLink;
    fn open(
        &self,
        run: &Run,
        local: Participant,
        partner: Participant,
    ) -> Result<Self::L, LinkError> {
        hemocosim::transport::zenoh::ZenohLink::open(
            LinkOptions::new(run.id, local, partner),
            &self.options(run, local),
        )
    }
}

/// zenoh over TLS or QUIC on loopback (`tls/127.0.0.1:<port>` or `quic/127.0.0.1:<port>`),
/// multicast scouting off. The 1D side listens with `listener`'s certificate (and with `mtls`
/// demands a connector certificate signed by `listener`'s CA); the 2D side trusts `trusted`'s
/// CA and shows `shown`'s connector certificate.
#[cfg(feature = "zenoh")]
#[derive(Debug, Clone)]
pub struct ZenTls {
    /// The PKI of the listening side.
    pub listener: Arc<tls::Pki>,
    /// The PKI whose CA the connecting side trusts.
    pub trusted: Arc<tls::Pki>,
    /// The PKI whose connector certificate the connecting side shows.
    pub shown: Arc<tls::Pki>,
    /// Mutual TLS.
    pub mtls: bool,
    /// The endpoint scheme: `tls` (TCP) or `quic` (UDP).
    pub protocol: &'static str,
}

#[cfg(feature = "zenoh")]
impl ZenTls {
    /// One PKI for both sides, made once per test binary; mutual TLS off; over TLS.
    pub fn shared() -> Self {
        static PKI: std::sync::OnceLock<Arc<tls::Pki>> = std::sync::OnceLock::new();
        let pki = PKI
            .get_or_init(|| Arc::new(tls::Pki::generate(&tls::cert_dir("shared"), "shared")))
            .clone();
        Self {
            listener: pki.clone(),
            trusted: pki.clone(),
            shown: pki,
            mtls: false,
            protocol: "tls",
        }
    }

    /// As [`ZenTls::shared`], over QUIC.
    pub fn shared_quic() -> Self {
        Self {
            protocol: "quic",
            ..Self::shared()
        }
    }
}

#[cfg(feature = "zenoh")]
impl ZenohSetup for ZenTls {
    fn options(&self, run: &Run, local: Participant) -> hemocosim::transport::zenoh::ZenohOptions {
        let mut o = zenoh_options(run, local);
        let scheme = format!("{}/", self.protocol);
        for e in o.listen.iter_mut().chain(o.connect.iter_mut()) {
            *e = e.replacen("tcp/", &scheme, 1);
        }
        let tls = if local == Participant::Net1d {
            self.listener.scenario_input(self.mtls)
        } else {
            let mut t = self.shown.scenario_input(self.mtls);
            t.root_ca_certificate = Some(self.trusted.root_ca_certificate.clone());
            t
        };
        o.tls = Some(tls.to_zenoh());
        o
    }
}

/// The interface state of step `k` in a run tagged `tag`: values that are not round in binary
/// and differ per step and per run, so any mix-up or rounding shows.
pub fn state(k: u64, tag: f64) -> InterfaceState {
    let kf = k as f64;
    InterfaceState {
        step: k,
        time_s: kf * 1e-3 + 1.0 / 3.0,
        dt_s: 1e-3,
        q_in_m3_s: 1.1e-6 * (1.0 + 0.1 * (kf * 0.7).sin()) + tag * 1e-9,
        p_proximal_pa: 12_000.0 + kf * std::f64::consts::PI,
        p_distal_pa: 9_000.0 - kf / 7.0 + tag,
        iteration: (k % 3) as u32,
        flags: if k.is_multiple_of(5) {
            flags::CONVERGED
        } else {
            0
        },
    }
}

/// The 2D side's deterministic answer to `s`.
pub fn respond(s: &InterfaceState) -> LesionResponse {
    LesionResponse {
        step: s.step,
        time_s: s.time_s,
        iteration: s.iteration,
        flags: flags::CONVERGED | (s.flags & flags::FINAL),
        p_proximal_pa: s.p_proximal_pa - 0.5,
        dp_pa: (s.p_proximal_pa - s.p_distal_pa) * 0.25 + s.q_in_m3_s * 1e9,
        ddp_dq_pa_s_m3: 1.0e9 + s.step as f64,
        p_probe_pa: s.p_distal_pa + 1.0 / 7.0,
        wss_max_pa: s.q_in_m3_s * 1e7,
        residual: 1e-10 / (1.0 + s.step as f64),
    }
}
