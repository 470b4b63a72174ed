//! Certificates for the zenoh-over-TLS tests, made by the test itself: a fresh CA and, signed
//! by it, a listener certificate naming `127.0.0.1` and `localhost` (zenoh checks the name it
//! dialled) and a connector certificate for mutual TLS, written as PEM files.
//!
//! Self-contained (the crate and `rcgen` only): `benches/transport.rs` includes this file too.

use hemocosim::cosim::{SecureLink, ZenohTlsInput};
use rcgen::{
    BasicConstraints, CertificateParams, DnType, ExtendedKeyUsagePurpose, IsCa, Issuer, KeyPair,
    KeyUsagePurpose,
};
use std::path::{Path, PathBuf};

/// One CA and the two certificates it signed, as PEM files in one folder.
#[derive(Debug, Clone)]
pub struct Pki {
    /// The CA certificate.
    pub root_ca_certificate: PathBuf,
    /// The listening side's certificate (SAN 127.0.0.1, localhost).
    pub listen_certificate: PathBuf,
    /// Its private key (PKCS#8).
    pub listen_private_key: PathBuf,
    /// The connecting side's certificate (client authentication).
    pub connect_certificate: PathBuf,
    /// Its private key (PKCS#8).
    pub connect_private_key: PathBuf,
}

fn write(path: &Path, pem: &str) {
    std::fs::write(path, pem).unwrap_or_else(|e| panic!("writing {}: {e}", path.display()));
}

fn leaf(
    issuer: &Issuer<'_, KeyPair>,
    name: &str,
    sans: &[&str],
    usage: ExtendedKeyUsagePurpose,
) -> (String, String) {
    let mut params = CertificateParams::new(sans.iter().map(|s| s.to_string()).collect::<Vec<_>>())
        .expect("valid subject alternative names");
    params.distinguished_name.push(DnType::CommonName, name);
    params.use_authority_key_identifier_extension = true;
    params.key_usages.push(KeyUsagePurpose::DigitalSignature);
    params.extended_key_usages.push(usage);
    let key = KeyPair::generate().expect("generate a key pair");
    let cert = params
        .signed_by(&key, issuer)
        .expect("sign the certificate");
    (cert.pem(), key.serialize_pem())
}

impl Pki {
    /// A fresh CA named `name` and its two certificates, written into `dir` (created).
    pub fn generate(dir: &Path, name: &str) -> Self {
        std::fs::create_dir_all(dir).expect("create the certificate folder");
        let mut ca = CertificateParams::new(Vec::new()).expect("no names");
        ca.is_ca = IsCa::Ca(BasicConstraints::Unconstrained);
        ca.distinguished_name
            .push(DnType::CommonName, format!("{name} test CA"));
        ca.key_usages.push(KeyUsagePurpose::KeyCertSign);
        ca.key_usages.push(KeyUsagePurpose::DigitalSignature);
        let ca_key = KeyPair::generate().expect("generate the CA key");
        let ca_cert = ca.self_signed(&ca_key).expect("self-sign the CA");
        let issuer = Issuer::new(ca, ca_key);
        let pki = Self {
            root_ca_certificate: dir.join(format!("{name}-ca.pem")),
            listen_certificate: dir.join(format!("{name}-listen.pem")),
            listen_private_key: dir.join(format!("{name}-listen-key.pem")),
            connect_certificate: dir.join(format!("{name}-connect.pem")),
            connect_private_key: dir.join(format!("{name}-connect-key.pem")),
        };
        write(&pki.root_ca_certificate, &ca_cert.pem());
        let (cert, key) = leaf(
            &issuer,
            "net1d",
            &["127.0.0.1", "localhost"],
            ExtendedKeyUsagePurpose::ServerAuth,
        );
        write(&pki.listen_certificate, &cert);
        write(&pki.listen_private_key, &key);
        let (cert, key) = leaf(
            &issuer,
            "local2d",
            &["localhost"],
            ExtendedKeyUsagePurpose::ClientAuth,
        );
        write(&pki.connect_certificate, &cert);
        write(&pki.connect_private_key, &key);
        pki
    }

    /// The scenario's `[transport.zenoh_tls]` with every file of this PKI (loopback over TLS).
    pub fn scenario_input(&self, enable_mtls: bool) -> ZenohTlsInput {
        ZenohTlsInput {
            root_ca_certificate: Some(self.root_ca_certificate.clone()),
            listen_certificate: Some(self.listen_certificate.clone()),
            listen_private_key: Some(self.listen_private_key.clone()),
            enable_mtls,
            connect_certificate: Some(self.connect_certificate.clone()),
            connect_private_key: Some(self.connect_private_key.clone()),
            verify_name_on_connect: true,
            loopback_protocol: SecureLink::Tls,
        }
    }
}

/// A fresh folder for certificates: `<tmp>/hemocosim-tls-<pid>-<tag>`.
pub fn cert_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hemocosim-tls-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}
