//! `[transport]` of a scenario: which bus connects the participants, its time-outs, and for
//! zenoh the endpoints and the TLS 1.3 keys of encrypted links (`[transport.zenoh_tls]`, over
//! TCP or QUIC).

use super::{bad, ScenarioError};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// A zenoh endpoint of an encrypted link, `tls/` or `quic/`: it needs `[transport.zenoh_tls]`.
fn is_secure_endpoint(endpoint: &str) -> bool {
    endpoint.starts_with("tls/") || endpoint.starts_with("quic/")
}

/// Transport name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum TransportKind {
    /// Shared memory between processes on one host (default).
    #[default]
    Iceoryx2,
    /// TCP between processes or hosts.
    Zenoh,
    /// Two threads of one process (the reference).
    InProcess,
}

impl TransportKind {
    /// The name as on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            TransportKind::Iceoryx2 => "iceoryx2",
            TransportKind::Zenoh => "zenoh",
            TransportKind::InProcess => "in-process",
        }
    }

    /// Parses a command-line name.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "iceoryx2" => Some(TransportKind::Iceoryx2),
            "zenoh" => Some(TransportKind::Zenoh),
            "in-process" => Some(TransportKind::InProcess),
            _ => None,
        }
    }
}

/// `[transport]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TransportInput {
    /// `iceoryx2` (default), `zenoh` or `in-process`.
    pub kind: TransportKind,
    /// How long a participant waits for its partner to appear [s], in (0, 3600] (default 30).
    pub handshake_timeout_s: f64,
    /// How long one exchange may take before it is a time-out [s], in (0, 3600] (default 60).
    pub exchange_timeout_s: f64,
    /// zenoh endpoints the 1D side listens on (default: loopback, port from the run id).
    pub zenoh_listen: Vec<String>,
    /// zenoh endpoints the 2D side connects to (default: loopback, port from the run id).
    pub zenoh_connect: Vec<String>,
    /// `[transport.zenoh_tls]`: zenoh over TLS or QUIC. When given, every zenoh endpoint is a
    /// `tls/` or `quic/` one (the loopback default too: `<loopback_protocol>/127.0.0.1:<port>`);
    /// a `tls/` or `quic/` endpoint needs it.
    pub zenoh_tls: Option<ZenohTlsInput>,
}

/// The encrypted zenoh link of the loopback default endpoints.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SecureLink {
    /// TLS 1.3 over TCP, `tls/` endpoints. zenoh 1.10's TLS link drops now and then under load
    /// (eclipse-zenoh/zenoh#2557).
    Tls,
    /// QUIC over UDP (TLS 1.3 inside), `quic/` endpoints (default).
    #[default]
    Quic,
}

impl SecureLink {
    /// The endpoint scheme, `tls` or `quic`.
    pub fn as_str(self) -> &'static str {
        match self {
            SecureLink::Tls => "tls",
            SecureLink::Quic => "quic",
        }
    }
}

/// `[transport.zenoh_tls]`: TLS 1.3 for zenoh, over TCP (`tls/` endpoints) or QUIC (`quic/`
/// endpoints). The keys but `loopback_protocol` are zenoh's `transport/link/tls` keys (both
/// links read them) and reach it unchanged. Paths are PEM files, relative to the working
/// directory; each side needs only its own: the listening side (the 1D network) its
/// certificate and key, the connecting side (the 2D model) the CA, and with `enable_mtls` each
/// side both.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ZenohTlsInput {
    /// CA certificate(s) that signed the partner's certificate. The connecting side checks
    /// the listener's certificate against it (and the public Web PKI roots); with
    /// `enable_mtls` the listening side checks the connector's.
    pub root_ca_certificate: Option<PathBuf>,
    /// Certificate of the listening side; with `verify_name_on_connect` its subject
    /// alternative names must hold the address the partner dials (IP address or DNS name).
    pub listen_certificate: Option<PathBuf>,
    /// Private key of `listen_certificate` (PKCS#8, RSA or SEC1).
    pub listen_private_key: Option<PathBuf>,
    /// Mutual TLS: the listener demands a certificate signed by `root_ca_certificate` from
    /// the connector (default false).
    pub enable_mtls: bool,
    /// Certificate of the connecting side (mutual TLS).
    pub connect_certificate: Option<PathBuf>,
    /// Private key of `connect_certificate`.
    pub connect_private_key: Option<PathBuf>,
    /// The connector checks that the listener's certificate names the address it dialled
    /// (default true).
    pub verify_name_on_connect: bool,
    /// The link of a side that has no endpoints of its own and so uses the loopback default:
    /// `quic` (default, `quic/127.0.0.1:<port>`, UDP) or `tls` (`tls/127.0.0.1:<port>`, TCP).
    /// Explicit endpoints name their link themselves. Not a zenoh key.
    pub loopback_protocol: SecureLink,
}

impl Default for ZenohTlsInput {
    fn default() -> Self {
        Self {
            root_ca_certificate: None,
            listen_certificate: None,
            listen_private_key: None,
            enable_mtls: false,
            connect_certificate: None,
            connect_private_key: None,
            verify_name_on_connect: true,
            loopback_protocol: SecureLink::Quic,
        }
    }
}

impl ZenohTlsInput {
    /// The files given, each with its scenario field.
    fn files(&self) -> impl Iterator<Item = (&'static str, &Path)> {
        [
            (
                "transport.zenoh_tls.root_ca_certificate",
                &self.root_ca_certificate,
            ),
            (
                "transport.zenoh_tls.listen_certificate",
                &self.listen_certificate,
            ),
            (
                "transport.zenoh_tls.listen_private_key",
                &self.listen_private_key,
            ),
            (
                "transport.zenoh_tls.connect_certificate",
                &self.connect_certificate,
            ),
            (
                "transport.zenoh_tls.connect_private_key",
                &self.connect_private_key,
            ),
        ]
        .into_iter()
        .filter_map(|(field, p)| p.as_deref().map(|p| (field, p)))
    }

    /// Certificates and keys come in pairs, and paths are UTF-8 (zenoh takes strings).
    fn validate(&self) -> Result<(), ScenarioError> {
        for (cert, key, a, b) in [
            (
                "transport.zenoh_tls.listen_certificate",
                "transport.zenoh_tls.listen_private_key",
                &self.listen_certificate,
                &self.listen_private_key,
            ),
            (
                "transport.zenoh_tls.connect_certificate",
                "transport.zenoh_tls.connect_private_key",
                &self.connect_certificate,
                &self.connect_private_key,
            ),
        ] {
            match (a, b) {
                (Some(_), None) => return Err(bad(key, format!("given with {cert}"), "nothing")),
                (None, Some(_)) => return Err(bad(cert, format!("given with {key}"), "nothing")),
                _ => {}
            }
        }
        match self.files().find(|(_, p)| p.to_str().is_none()) {
            Some((field, p)) => Err(bad(field, "a UTF-8 path", p.display())),
            None => Ok(()),
        }
    }

    /// Checks that every file given is a PEM file that can be read; the error names the field.
    pub fn check_files(&self) -> Result<(), ScenarioError> {
        for (field, path) in self.files() {
            let pem = std::fs::read(path).map_err(|e| {
                bad(
                    field,
                    "a readable PEM file",
                    format!("{} ({e})", path.display()),
                )
            })?;
            if !pem.windows(11).any(|w| w == b"-----BEGIN ") {
                return Err(bad(
                    field,
                    "a PEM file (-----BEGIN …)",
                    format!("{} (no PEM block)", path.display()),
                ));
            }
        }
        Ok(())
    }

    /// zenoh's `transport/link/tls` object: the keys given, under their own names
    /// (`loopback_protocol` is not one).
    pub fn to_zenoh(&self) -> serde_json::Value {
        let mut keys = serde_json::Map::new();
        for (field, path) in self.files() {
            let key = field.trim_start_matches("transport.zenoh_tls.");
            keys.insert(key.into(), path.to_string_lossy().into_owned().into());
        }
        keys.insert("enable_mtls".into(), self.enable_mtls.into());
        keys.insert(
            "verify_name_on_connect".into(),
            self.verify_name_on_connect.into(),
        );
        serde_json::Value::Object(keys)
    }
}

impl Default for TransportInput {
    fn default() -> Self {
        Self {
            kind: TransportKind::Iceoryx2,
            handshake_timeout_s: 30.0,
            exchange_timeout_s: 60.0,
            zenoh_listen: Vec::new(),
            zenoh_connect: Vec::new(),
            zenoh_tls: None,
        }
    }
}

impl TransportInput {
    /// Checks the time-outs, the endpoints and the TLS keys; the error names the field.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        let t = self;
        for (field, v) in [
            ("transport.handshake_timeout_s", t.handshake_timeout_s),
            ("transport.exchange_timeout_s", t.exchange_timeout_s),
        ] {
            if !(v.is_finite() && v > 0.0 && v <= 3600.0) {
                return Err(bad(field, "in (0, 3600] s", v));
            }
        }
        for e in t.zenoh_listen.iter().chain(&t.zenoh_connect) {
            if !e.contains('/') {
                return Err(bad(
                    "transport.zenoh_listen/zenoh_connect",
                    "endpoints such as tcp/127.0.0.1:7447",
                    format!("{e:?}"),
                ));
            }
        }
        let mut endpoints = t.zenoh_listen.iter().chain(&t.zenoh_connect);
        match &t.zenoh_tls {
            Some(tls) => {
                tls.validate()?;
                if let Some(e) = endpoints.find(|e| !is_secure_endpoint(e)) {
                    return Err(bad(
                        "transport.zenoh_listen/zenoh_connect",
                        "tls/ or quic/ endpoints such as tls/127.0.0.1:7447 when \
                             [transport.zenoh_tls] is given",
                        format!("{e:?}"),
                    ));
                }
            }
            None => {
                if let Some(e) = endpoints.find(|e| is_secure_endpoint(e)) {
                    return Err(bad(
                        "transport.zenoh_tls",
                        format!("given (certificates and keys) for the endpoint {e:?}"),
                        "nothing",
                    ));
                }
            }
        }
        Ok(())
    }

    /// The handshake time-out.
    pub fn handshake_timeout(&self) -> Duration {
        Duration::from_secs_f64(self.handshake_timeout_s)
    }

    /// The exchange time-out.
    pub fn exchange_timeout(&self) -> Duration {
        Duration::from_secs_f64(self.exchange_timeout_s)
    }
}
