//! Transport and recorder benchmarks (`cargo bench --bench transport`).
//!
//! - round trip per coupling exchange (1D sends an `InterfaceState`, waits for the
//!   `LesionResponse`), median and p99, per backend (zenoh also over TLS and over QUIC, with
//!   certificates made here), the two participants in two threads;
//! - partner-loss detection: time from the partner closing its link to `PartnerLost`;
//! - MCAP recording cost per message.
//!
//! Goals from issue #6: iceoryx2 ≤ 10 µs median, zenoh on loopback ≤ 100 µs median.
//! `--exchanges N` sets the measured exchanges per backend (default 20000).

use hemocosim::msgs::{flags, InterfaceState, LesionResponse, Participant, RunId};
use hemocosim::record::{Recorder, RecorderOptions};
use hemocosim::transport::{Link, LinkError, LinkOptions};
use std::time::{Duration, Instant};

/// The test certificates (a CA, a listener certificate for 127.0.0.1) for zenoh over TLS and
/// QUIC.
#[cfg(feature = "zenoh")]
#[path = "../tests/common/tls.rs"]
#[allow(dead_code)]
mod tls;

const NET: Participant = Participant::Net1d;
const LES: Participant = Participant::Local2d;
const WARMUP: u64 = 1000;

fn state(k: u64) -> InterfaceState {
    InterfaceState {
        step: k,
        time_s: k as f64 * 1e-3,
        dt_s: 1e-3,
        q_in_m3_s: 1.2e-6,
        p_proximal_pa: 12_000.0,
        p_distal_pa: 9_000.0,
        iteration: 0,
        flags: 0,
    }
}

fn respond(s: &InterfaceState) -> LesionResponse {
    LesionResponse {
        step: s.step,
        time_s: s.time_s,
        iteration: s.iteration,
        flags: flags::CONVERGED | (s.flags & flags::FINAL),
        p_proximal_pa: s.p_proximal_pa,
        dp_pa: 1000.0,
        ddp_dq_pa_s_m3: 1e9,
        p_probe_pa: s.p_distal_pa,
        wss_max_pa: 3.0,
        residual: 1e-9,
    }
}

fn run_id(tag: &str) -> RunId {
    RunId::new(&format!("b{}-{tag}", std::process::id())).expect("run id")
}

fn percentile(sorted: &[Duration], p: f64) -> Duration {
    let i = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[i]
}

/// Measures `n` exchanges; `open` makes a link for (local, partner) on the calling thread.
fn round_trip<L, F>(name: &str, n: u64, open: F) -> Result<(), LinkError>
where
    L: Link,
    F: Fn(Participant, Participant) -> Result<L, LinkError> + Send + Sync + Clone + 'static,
{
    let open2 = open.clone();
    let server = std::thread::spawn(move || -> Result<(), LinkError> {
        let mut link = open2(LES, NET)?;
        link.handshake(Duration::from_secs(30))?;
        loop {
            let s = link.recv::<InterfaceState>(Duration::from_secs(30))?;
            link.send(&respond(&s))?;
            if s.flags & flags::FINAL != 0 {
                break;
            }
        }
        link.close()
    });
    let mut link = open(NET, LES)?;
    link.handshake(Duration::from_secs(30))?;
    let mut rtts = Vec::with_capacity(n as usize);
    for k in 0..WARMUP + n {
        let mut s = state(k);
        if k + 1 == WARMUP + n {
            s.flags |= flags::FINAL;
        }
        let t = Instant::now();
        link.exchange(&s, Duration::from_secs(30))?;
        if k >= WARMUP {
            rtts.push(t.elapsed());
        }
    }
    server.join().expect("server thread")?;
    link.close()?;
    rtts.sort();
    println!(
        "{name:<12} round trip  median {:>9.2} µs   p99 {:>9.2} µs   max {:>9.2} µs   (n = {n})",
        percentile(&rtts, 0.5).as_secs_f64() * 1e6,
        percentile(&rtts, 0.99).as_secs_f64() * 1e6,
        rtts[rtts.len() - 1].as_secs_f64() * 1e6,
    );
    Ok(())
}

/// Time from the partner dropping its link to `PartnerLost` on the waiting side, 5 repetitions.
fn loss_detection<L, F>(name: &str, open: F) -> Result<(), LinkError>
where
    L: Link,
    F: Fn(Participant, Participant) -> Result<L, LinkError> + Send + Sync + Clone + 'static,
{
    let mut lat = Vec::new();
    for _ in 0..5 {
        let open2 = open.clone();
        let (tx, rx) = std::sync::mpsc::channel();
        let partner = std::thread::spawn(move || -> Result<(), LinkError> {
            let mut link = open2(LES, NET)?;
            link.handshake(Duration::from_secs(30))?;
            let _ = link.recv::<InterfaceState>(Duration::from_secs(30))?;
            std::thread::sleep(Duration::from_millis(50));
            drop(link);
            let _ = tx.send(Instant::now());
            Ok(())
        });
        let mut link = open(NET, LES)?;
        link.handshake(Duration::from_secs(30))?;
        let e = link.exchange(&state(0), Duration::from_secs(30));
        let noticed = Instant::now();
        partner.join().expect("partner")?;
        let left = rx.recv().expect("left");
        assert!(matches!(e, Err(LinkError::PartnerLost { .. })), "{e:?}");
        lat.push(noticed.saturating_duration_since(left));
        drop(link);
        // Let the backend settle before the next repetition.
        std::thread::sleep(Duration::from_millis(100));
    }
    lat.sort();
    println!(
        "{name:<12} partner loss detected after  median {:>8.2} ms   max {:>8.2} ms",
        percentile(&lat, 0.5).as_secs_f64() * 1e3,
        lat[lat.len() - 1].as_secs_f64() * 1e3
    );
    Ok(())
}

fn recording(n: u64) {
    let path = std::env::temp_dir().join(format!("hemocosim-bench-{}.mcap", std::process::id()));
    let id = run_id("rec");
    let mut rec = Recorder::create(&path, &id, &Default::default(), &RecorderOptions::default())
        .expect("recorder");
    let t = Instant::now();
    for k in 0..n {
        let s = state(k);
        rec.record(&s, k).expect("record");
        rec.record(&respond(&s), k).expect("record");
    }
    rec.finish().expect("finish");
    let per = t.elapsed().as_secs_f64() / (2 * n) as f64;
    let size = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
    println!(
        "{:<12} recording   {:>9.3} µs per message ({} messages, {:.1} bytes per message on disk)",
        "mcap",
        per * 1e6,
        2 * n,
        size as f64 / (2 * n) as f64
    );
    let _ = std::fs::remove_file(&path);
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n = args
        .iter()
        .position(|a| a == "--exchanges")
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(20_000u64);
    if args.iter().any(|a| a == "--list") {
        return;
    }
    // `--only NAME` runs one backend (in-process, iceoryx2, zenoh, zenoh-tls, zenoh-quic, mcap).
    let only = args
        .iter()
        .position(|a| a == "--only")
        .and_then(|i| args.get(i + 1))
        .cloned();
    let want = |name: &str| only.as_deref().is_none_or(|o| o == name);

    if want("in-process") {
        let bus = hemocosim::transport::inproc::Bus::new();
        let id = run_id("inproc");
        let b = bus.clone();
        round_trip("in-process", n, move |l, p| {
            b.open(LinkOptions::new(id, l, p))
        })
        .expect("in-process");
        let id = run_id("inproc-loss");
        loss_detection("in-process", move |l, p| {
            bus.open(LinkOptions::new(id, l, p))
        })
        .expect("in-process loss");
    }

    #[cfg(feature = "iceoryx2")]
    if want("iceoryx2") {
        use hemocosim::transport::iceoryx2::Iceoryx2Link;
        let id = run_id("iox");
        round_trip("iceoryx2", n, move |l, p| {
            Iceoryx2Link::open(LinkOptions::new(id, l, p))
        })
        .expect("iceoryx2");
        let id = run_id("iox-loss");
        loss_detection("iceoryx2", move |l, p| {
            Iceoryx2Link::open(LinkOptions::new(id, l, p))
        })
        .expect("iceoryx2 loss");
    }

    #[cfg(feature = "zenoh")]
    {
        use hemocosim::transport::zenoh::{ZenohLink, ZenohOptions};
        // `tls`: zenoh's transport/link/tls settings, over `scheme` endpoints (tls or quic).
        let zopen =
            |id: RunId, low_latency: bool, scheme: &'static str, tls: Option<serde_json::Value>| {
                // A free port of the link's own kind: QUIC listens on UDP, TCP and TLS on TCP.
                let port = if scheme == "quic" {
                    std::net::UdpSocket::bind("127.0.0.1:0").and_then(|l| l.local_addr())
                } else {
                    std::net::TcpListener::bind("127.0.0.1:0").and_then(|l| l.local_addr())
                }
                .expect("free port")
                .port();
                move |l: Participant, p: Participant| {
                    let mut o = ZenohOptions::loopback(&id, l);
                    o.low_latency = low_latency;
                    o.tls = tls.clone();
                    let ep = format!("{scheme}/127.0.0.1:{port}");
                    if l == NET {
                        o.listen = vec![ep];
                    } else {
                        o.connect = vec![ep];
                    }
                    ZenohLink::open(LinkOptions::new(id, l, p), &o)
                }
            };
        if want("zenoh") {
            let tcp = |id| zopen(id, true, "tcp", None);
            round_trip("zenoh", n.min(10_000), tcp(run_id("zen"))).expect("zenoh");
            round_trip(
                "zenoh-queued",
                n.min(10_000),
                zopen(run_id("zenq"), false, "tcp", None),
            )
            .expect("zenoh without low-latency transport");
            loss_detection("zenoh", tcp(run_id("zen-loss"))).expect("zenoh loss");
        }
        for (name, scheme, tag) in [("zenoh-tls", "tls", "zent"), ("zenoh-quic", "quic", "zenu")] {
            if !want(name) {
                continue;
            }
            let dir = std::env::temp_dir()
                .join(format!("hemocosim-bench-{scheme}-{}", std::process::id()));
            let tls = tls::Pki::generate(&dir, "bench")
                .scenario_input(false)
                .to_zenoh();
            let secure = |id| zopen(id, true, scheme, Some(tls.clone()));
            round_trip(name, n.min(10_000), secure(run_id(tag)))
                .unwrap_or_else(|e| panic!("{name}: {e}"));
            loss_detection(name, secure(run_id(&format!("{tag}-loss"))))
                .unwrap_or_else(|e| panic!("{name} loss: {e}"));
            let _ = std::fs::remove_dir_all(&dir);
        }
    }

    if want("mcap") {
        recording(50_000);
    }
}
