//! The scenario's parsing and validation.

use super::*;

/// The default scenario validates and survives a TOML round trip unchanged.
#[test]
fn default_validates_and_round_trips() {
    let s = Scenario::default();
    s.validate().unwrap();
    let back = Scenario::parse(&s.to_toml()).unwrap();
    assert_eq!(back, s);
    assert_eq!(s.substeps_2d(), 1);
}

/// A bare severity is ambiguous; unknown keys and a window that is no multiple of the 2D
/// step are refused with the field named.
#[test]
fn bad_input_names_the_field() {
    // the error of a scenario that parses but does not validate
    let refused = |text: &str| {
        Scenario::parse(text)
            .unwrap()
            .validate()
            .unwrap_err()
            .to_string()
    };
    for (text, field) in [
        ("[lesion]\nseverity = 0.5\n", "lesion.severity_kind"),
        ("[lesion]\ndt_s = 0.0015\n", "lesion.dt_s"),
        (
            "[lesion]\nmesh = \"graded\"\nradial_cells = 8\n",
            "lesion.radial_cells",
        ),
        ("[lesion]\nthreads = 0\n", "lesion.threads"),
        (
            "[lesion]\nmesh = \"graded\"\nmesh_level = 0\n",
            "lesion.mesh_level",
        ),
        ("[lesion]\nmesh_level = 7\n", "lesion.mesh_level"),
        (
            "[run]\nperiodic_tol_mmhg = -1e-3\n",
            "run.periodic_tol_mmhg",
        ),
        (
            "[lesion]\nirregularity_reference = \"mla\"\n",
            "lesion.irregularity_reference",
        ),
        (
            "[network]\nhyperaemia_factor = 1.0\n",
            "network.hyperaemia_factor",
        ),
        (
            "[network]\nhyperaemia_factor = 0.5\n",
            "network.hyperaemia_factor",
        ),
        (
            "[network]\nhyperaemia_factor = nan\n",
            "network.hyperaemia_factor",
        ),
        (
            "[sensors]\np_d_distance_mm = -1\n",
            "sensors.p_d_distance_mm",
        ),
        ("[sensors]\nostium = \" \"\n", "sensors.ostium"),
        ("[lesion]\nstep_tol = 0.0\n", "lesion.step_tol"),
        ("[lesion]\nstep_tol = 0.1\n", "lesion.step_tol"),
    ] {
        let e = refused(text);
        assert!(e.contains(field), "{text}: {e}");
    }
    let e = Scenario::parse("[lesion]\nseverty = 0.5\n").unwrap_err();
    assert!(e.to_string().contains("severty"), "{e}");
    Scenario::parse("[lesion]\nmesh = \"graded\"\n")
        .unwrap()
        .validate()
        .unwrap();
    // the box scheme runs the network, with the heart at its inlet too
    for text in [
        "[network]\nscheme = \"box\"\n",
        "[network]\nscheme = \"box\"\n[inlet]\nkind = \"heart\"\n",
    ] {
        Scenario::parse(text).unwrap().validate().unwrap();
    }
}

fn refusal(text: &str) -> String {
    Scenario::parse(text)
        .unwrap()
        .validate()
        .expect_err("must be refused")
        .to_string()
}

/// `[transport.zenoh_tls]` and `tls/` endpoints come together, certificates with their
/// keys; each refusal names the field.
#[test]
fn zenoh_tls_comes_with_tls_endpoints() {
    let e = refusal("[transport]\nzenoh_listen = [\"tls/127.0.0.1:7447\"]\n");
    assert!(
        e.contains("transport.zenoh_tls ") && e.contains("tls/127.0.0.1"),
        "{e}"
    );
    let tls = "[transport.zenoh_tls]\nlisten_certificate = \"c.pem\"\n\
               listen_private_key = \"k.pem\"\n";
    let e = refusal(&format!(
        "[transport]\nzenoh_connect = [\"tcp/10.0.0.1:7447\"]\n{tls}"
    ));
    assert!(
        e.contains("transport.zenoh_listen/zenoh_connect") && e.contains("tcp/"),
        "{e}"
    );
    let e = refusal("[transport.zenoh_tls]\nlisten_certificate = \"c.pem\"\n");
    assert!(e.contains("transport.zenoh_tls.listen_private_key"), "{e}");
    let e = refusal("[transport.zenoh_tls]\nconnect_private_key = \"k.pem\"\n");
    assert!(e.contains("transport.zenoh_tls.connect_certificate"), "{e}");
    let e = Scenario::parse("[transport.zenoh_tls]\nroot_ca = \"ca.pem\"\n").unwrap_err();
    assert!(e.to_string().contains("root_ca"), "{e}");

    let s = Scenario::parse(&format!(
        "[transport]\nkind = \"zenoh\"\nzenoh_listen = [\"tls/0.0.0.0:7447\"]\n{tls}"
    ))
    .unwrap();
    s.validate().unwrap();
    assert_eq!(Scenario::parse(&s.to_toml()).unwrap(), s);
    let z = s.transport.zenoh_tls.as_ref().unwrap().to_zenoh();
    assert_eq!(
        z,
        serde_json::json!({
            "listen_certificate": "c.pem", "listen_private_key": "k.pem",
            "enable_mtls": false, "verify_name_on_connect": true
        })
    );
}

/// A certificate file that is missing or holds no PEM block is refused naming the field.
#[test]
fn zenoh_tls_files_must_be_pem() {
    let dir = std::env::temp_dir().join(format!("hemocosim-tls-files-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let pem = dir.join("ca.pem");
    std::fs::write(
        &pem,
        "-----BEGIN CERTIFICATE-----\nMIIB\n-----END CERTIFICATE-----\n",
    )
    .unwrap();
    let der = dir.join("ca.der");
    std::fs::write(&der, [0x30, 0x82, 0x01, 0x0a]).unwrap();
    let mut tls = ZenohTlsInput {
        root_ca_certificate: Some(pem),
        ..ZenohTlsInput::default()
    };
    tls.check_files().unwrap();
    tls.listen_certificate = Some(dir.join("missing.pem"));
    tls.listen_private_key = Some(der.clone());
    let e = tls.check_files().unwrap_err().to_string();
    assert!(
        e.contains("transport.zenoh_tls.listen_certificate") && e.contains("missing.pem"),
        "{e}"
    );
    tls.listen_certificate = tls.root_ca_certificate.clone();
    let e = tls.check_files().unwrap_err().to_string();
    assert!(
        e.contains("transport.zenoh_tls.listen_private_key") && e.contains("PEM"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// With `[transport.zenoh_tls]` and `loopback_protocol = "tls"` the loopback default
/// speaks TLS, and each side gets the settings; explicit endpoints still replace the
/// default.
#[cfg(feature = "zenoh")]
#[test]
fn zenoh_tls_loopback_protocol_tls() {
    use crate::msgs::{Participant, RunId};
    let id = RunId::new("tls-loopback").unwrap();
    let mut s = Scenario::default();
    s.transport.zenoh_tls = Some(ZenohTlsInput {
        loopback_protocol: SecureLink::Tls,
        ..ZenohTlsInput::default()
    });
    let port = crate::transport::zenoh::loopback_port(&id);
    let net = crate::cosim::zenoh_options(&s, &id, Participant::Net1d).unwrap();
    assert_eq!(net.listen, vec![format!("tls/127.0.0.1:{port}")]);
    assert_eq!(net.tls, Some(ZenohTlsInput::default().to_zenoh()));
    let les = crate::cosim::zenoh_options(&s, &id, Participant::Local2d).unwrap();
    assert_eq!(les.connect, vec![format!("tls/127.0.0.1:{port}")]);
    s.transport.zenoh_connect = vec!["tls/10.0.0.1:7447".into()];
    let les = crate::cosim::zenoh_options(&s, &id, Participant::Local2d).unwrap();
    assert_eq!(les.connect, s.transport.zenoh_connect);
}

/// `quic/` endpoints take `[transport.zenoh_tls]` as `tls/` ones do, and may sit beside
/// them; without the table they are refused naming it, and `tcp/` beside the table stays
/// refused.
#[test]
fn zenoh_quic_endpoints_take_the_tls_table() {
    let e = refusal("[transport]\nzenoh_connect = [\"quic/127.0.0.1:7447\"]\n");
    assert!(
        e.contains("transport.zenoh_tls ") && e.contains("quic/127.0.0.1"),
        "{e}"
    );
    let tls = "[transport.zenoh_tls]\nroot_ca_certificate = \"ca.pem\"\n\
               loopback_protocol = \"tls\"\n";
    let s = Scenario::parse(&format!(
        "[transport]\nkind = \"zenoh\"\nzenoh_listen = [\"quic/0.0.0.0:7447\"]\n\
         zenoh_connect = [\"tls/hosta:7447\", \"quic/hosta:7447\"]\n{tls}"
    ))
    .unwrap();
    s.validate().unwrap();
    assert_eq!(Scenario::parse(&s.to_toml()).unwrap(), s);
    let t = s.transport.zenoh_tls.as_ref().unwrap();
    assert_eq!(t.loopback_protocol, SecureLink::Tls);
    assert_eq!(
        t.to_zenoh(),
        serde_json::json!({
            "root_ca_certificate": "ca.pem",
            "enable_mtls": false, "verify_name_on_connect": true
        })
    );
    let e = refusal(&format!(
        "[transport]\nzenoh_listen = [\"quic/0.0.0.0:7447\", \"tcp/0.0.0.0:7448\"]\n{tls}"
    ));
    assert!(
        e.contains("transport.zenoh_listen/zenoh_connect") && e.contains("tcp/0.0.0.0:7448"),
        "{e}"
    );
    let e = Scenario::parse("[transport.zenoh_tls]\nloopback_protocol = \"udp\"\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("udp") && e.contains("quic"), "{e}");
}

/// With `[transport.zenoh_tls]` the loopback default is QUIC, `quic/127.0.0.1:<port>` on
/// both sides; a side with endpoints of its own keeps them.
#[cfg(feature = "zenoh")]
#[test]
fn zenoh_tls_loopback_default_is_quic() {
    use crate::msgs::{Participant, RunId};
    let id = RunId::new("quic-loopback").unwrap();
    let mut s = Scenario::default();
    s.transport.zenoh_tls = Some(ZenohTlsInput::default());
    assert_eq!(
        Scenario::parse("[transport.zenoh_tls]\n")
            .unwrap()
            .transport
            .zenoh_tls,
        s.transport.zenoh_tls
    );
    let port = crate::transport::zenoh::loopback_port(&id);
    let net = crate::cosim::zenoh_options(&s, &id, Participant::Net1d).unwrap();
    assert_eq!(net.listen, vec![format!("quic/127.0.0.1:{port}")]);
    net.validate().expect_err("the listener has no certificate");
    let les = crate::cosim::zenoh_options(&s, &id, Participant::Local2d).unwrap();
    assert_eq!(les.connect, vec![format!("quic/127.0.0.1:{port}")]);
    les.validate().unwrap();
    s.transport.zenoh_listen = vec!["tls/0.0.0.0:7447".into()];
    let net = crate::cosim::zenoh_options(&s, &id, Participant::Net1d).unwrap();
    assert_eq!(net.listen, s.transport.zenoh_listen);
}
