//! zenoh across two network namespaces: the participants run in their own namespaces joined
//! by a veth pair (made and removed by the test; needs root and iproute2, skipped otherwise).
//! A whole run works across the link; cutting the link mid-run is detected by both sides
//! (zenoh lease), which fail naming the lost partner instead of hanging.
#![cfg(feature = "zenoh")]

use crate::common::cosim::*;
use crate::common::{tmp_dir, EXE};
use hemocosim::cosim::Summary;
use hemocosim::msgs::InterfaceState;
use hemocosim::record::RecordedRun;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// Two namespaces `a` (10.231.x.1) and `b` (10.231.x.2) joined by a veth pair; removed on drop.
struct Namespaces {
    a: String,
    b: String,
    veth_a: String,
    ip_a: String,
}

fn ip(args: &[&str]) -> bool {
    Command::new("ip")
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

impl Namespaces {
    fn create() -> Option<Self> {
        let tag = std::process::id() % 100_000;
        let n = Namespaces {
            a: format!("hcns{tag}a"),
            b: format!("hcns{tag}b"),
            veth_a: format!("hcv{tag}a"),
            ip_a: format!("10.231.{}.1", tag % 250),
        };
        let veth_b = format!("hcv{tag}b");
        let ip_b = format!("10.231.{}.2", tag % 250);
        if !ip(&["netns", "add", &n.a]) {
            return None;
        }
        let ok = ip(&["netns", "add", &n.b])
            && ip(&[
                "link", "add", &n.veth_a, "type", "veth", "peer", "name", &veth_b,
            ])
            && ip(&["link", "set", &n.veth_a, "netns", &n.a])
            && ip(&["link", "set", &veth_b, "netns", &n.b])
            && ip(&[
                "-n",
                &n.a,
                "addr",
                "add",
                &format!("{}/24", n.ip_a),
                "dev",
                &n.veth_a,
            ])
            && ip(&[
                "-n",
                &n.b,
                "addr",
                "add",
                &format!("{ip_b}/24"),
                "dev",
                &veth_b,
            ])
            && ip(&["-n", &n.a, "link", "set", &n.veth_a, "up"])
            && ip(&["-n", &n.b, "link", "set", &veth_b, "up"])
            && ip(&["-n", &n.a, "link", "set", "lo", "up"])
            && ip(&["-n", &n.b, "link", "set", "lo", "up"]);
        assert!(ok, "could not set up the namespaces and the veth pair");
        Some(n)
    }

    /// Starts `hemocosim args…` inside namespace `ns`.
    fn spawn(&self, ns: &str, args: &[&str]) -> Child {
        Command::new("ip")
            .args(["netns", "exec", ns, EXE])
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("ip netns exec")
    }
}

impl Drop for Namespaces {
    fn drop(&mut self) {
        // Deleting a namespace removes its end of the veth pair, and with it the pair.
        ip(&["netns", "del", &self.a]);
        ip(&["netns", "del", &self.b]);
    }
}

fn participants(ns: &Namespaces, id: &str, scenario: &str, out: &str, port: u16) -> (Child, Child) {
    let listen = format!("tcp/{}:{port}", ns.ip_a);
    let net = ns.spawn(
        &ns.a,
        &[
            "net1d",
            "--couple",
            id,
            "--scenario",
            scenario,
            "--transport",
            "zenoh",
            "--zenoh-listen",
            &listen,
            "--out",
            out,
        ],
    );
    let local = ns.spawn(
        &ns.b,
        &[
            "local2d",
            "--couple",
            id,
            "--scenario",
            scenario,
            "--transport",
            "zenoh",
            "--zenoh-connect",
            &listen,
        ],
    );
    (net, local)
}

/// A run across the namespaces completes; then a second run whose link is cut mid-run ends
/// with both participants reporting the lost partner.
#[test]
fn zenoh_across_namespaces_works_and_a_cut_link_is_detected() {
    let Some(ns) = Namespaces::create() else {
        eprintln!("cannot create network namespaces (not root, or no iproute2): skipping");
        return;
    };
    let dir = tmp_dir("netns");
    let scenario = write_scenario(&dir, &fast_scenario());
    let (sc, out) = (scenario.to_str().unwrap(), dir.to_str().unwrap());
    let (net, local) = participants(&ns, &run_id("ns"), sc, out, 17447);
    let net = wait_with_timeout(net, Duration::from_secs(240));
    let local = wait_with_timeout(local, Duration::from_secs(60));
    assert!(net.status.success(), "net1d: {}", text(&net));
    assert!(local.status.success(), "local2d: {}", text(&local));
    let s = Summary::read(&dir.join("summary.json")).unwrap();
    assert_eq!((s.transport.as_str(), s.exchanges), ("zenoh", 1001));
    eprintln!("across namespaces: rtt median {:.1} µs", s.rtt_median_us);

    let dir = tmp_dir("netns-cut");
    let mut long = fast_scenario();
    long.run.cycles = 20;
    long.run.periodic_tol_mmhg = 0.0;
    let scenario = write_scenario(&dir, &long);
    let (sc, out) = (scenario.to_str().unwrap(), dir.to_str().unwrap());
    let (net, local) = participants(&ns, &run_id("cut"), sc, out, 17448);
    let start = Instant::now();
    loop {
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "coupling did not start"
        );
        std::thread::sleep(Duration::from_millis(250));
        if RecordedRun::open(dir.join("run.mcap"))
            .is_ok_and(|r| messages::<InterfaceState>(&r).len() >= 200)
        {
            break;
        }
    }
    assert!(ip(&["-n", &ns.a, "link", "set", &ns.veth_a, "down"]));
    let cut = Instant::now();
    let net = wait_with_timeout(net, Duration::from_secs(60));
    let local = wait_with_timeout(local, Duration::from_secs(60));
    eprintln!("link cut; both sides ended {:?} later", cut.elapsed());
    assert!(!net.status.success() && !local.status.success());
    let e1 = String::from_utf8_lossy(&net.stderr);
    let e2 = String::from_utf8_lossy(&local.stderr);
    assert!(
        e1.contains("the partner local2d was lost"),
        "{}",
        text(&net)
    );
    assert!(
        e2.contains("the partner net1d was lost"),
        "{}",
        text(&local)
    );
    // The 1D side finalised its recording on the loss.
    let rec = RecordedRun::open(dir.join("run.mcap")).unwrap();
    assert!(rec.damage().is_none());
}
