//! Boileau et al. 2015 benchmark case 1 (single pulse in a 10 m inviscid tube): the analytic
//! answer is a pulse travelling at the linear wave speed c0 = √(β√A0/(2ρ)) without reflection.

use crate::scheme_options;
use hemocosim::network1d::{builtin, tube, SchemeKind, Simulation, VesselId};
use hemocosim::network1d::{Probe, Quantity, RunConfig, Site};

struct Pulse {
    t_peak_mid: f64,
    expected: f64,
    reflected: f64,
}

fn run(scheme: SchemeKind, points: usize) -> Pulse {
    let net = builtin::by_name("boileau-single-pulse").unwrap();
    let v = &net.vessels[0];
    let (a0, beta) = v.wall(0.0);
    let c0 = tube::wave_speed(a0, beta, net.blood.density);
    let mut sim = Simulation::new(net, &scheme_options(scheme, points)).unwrap();
    let probe = Probe {
        vessel: VesselId(0),
        site: Site::Mid,
        quantity: Quantity::P,
    };
    let s = 4000;
    let cfg = RunConfig {
        max_cycles: 1,
        tolerance: None,
        samples_per_cycle: s,
        probes: vec![probe],
    };
    let first = sim.run(&cfg, |_, _| {}).unwrap();
    // second "cycle": no inflow any more; a reflection from the outlet would pass the middle at
    // t ≈ 0.05 + 15 m / c0 ≈ 2.5 s
    let second = sim.run(&cfg, |_, _| {}).unwrap();
    let p = &first.samples[0];
    let (k, &pmax) = p
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))
        .unwrap();
    // parabolic refinement of the peak time
    let h = first.times[1] - first.times[0];
    let (ym, y0, yp) = (p[k - 1], p[k], p[k + 1]);
    let t_peak_mid = first.times[k] + 0.5 * h * (ym - yp) / (ym - 2.0 * y0 + yp);
    let reflected = second.samples[0].iter().fold(0.0f64, |m, x| m.max(x.abs())) / pmax;
    Pulse {
        t_peak_mid,
        expected: 0.05 + 5.0 / c0,
        reflected,
    }
}

/// Arrival time at x = 5 m within 1 % of the linear wave speed's (analytic), and the R_t = 0
/// outlet reflects < 1 % of the amplitude (Boileau 2015 case 1), for both schemes.
#[test]
fn single_pulse_arrival_and_no_reflection() {
    for scheme in [SchemeKind::Lcg, SchemeKind::Muscl] {
        let r = run(scheme, 2001);
        let travel_err = (r.t_peak_mid - r.expected).abs() / (r.expected - 0.05);
        eprintln!(
            "{scheme:?}: arrival {:.5} s, expected {:.5} s, error {:.3} %, reflected {:.4} %",
            r.t_peak_mid,
            r.expected,
            100.0 * travel_err,
            100.0 * r.reflected
        );
        assert!(travel_err < 0.01, "{scheme:?}: arrival error {travel_err}");
        assert!(r.reflected < 0.01, "{scheme:?}: reflection {}", r.reflected);
    }
}
