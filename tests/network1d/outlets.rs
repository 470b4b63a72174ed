//! Outlet conditions against analytic answers: the reflection coefficient of a linear pulse, and
//! the steady states of the resistance and three-element Windkessel outlets.

use hemocosim::network1d::boundary::{Inlet, Outlet, Waveform};
use hemocosim::network1d::io::parse_toml;
use hemocosim::network1d::network::NetworkSpec;
use hemocosim::network1d::tube::Blood;
use hemocosim::network1d::vessel::VesselSpec;
use hemocosim::network1d::{builtin, Network, SchemeKind, Simulation, SolverOptions, VesselId};
use hemocosim::network1d::{Probe, Quantity, RunConfig, Site, StepStats};

fn peak_mid_p(text: &str, cycles: usize) -> Vec<f64> {
    let net = parse_toml(text, |_| unreachable!()).unwrap();
    let mut sim = Simulation::new(net, &SolverOptions::default()).unwrap();
    let probe = Probe {
        vessel: VesselId(0),
        site: Site::Mid,
        quantity: Quantity::P,
    };
    let cfg = RunConfig {
        max_cycles: 1,
        tolerance: None,
        samples_per_cycle: 2000,
        probes: vec![probe],
    };
    (0..cycles)
        .map(|_| {
            sim.run(&cfg, |_, _| {}).unwrap().samples[0]
                .iter()
                .cloned()
                .fold(f64::MIN, f64::max)
        })
        .collect()
}

/// Boileau case 1 geometry with R_t = 0.5: the pulse reflected at the outlet passes the middle
/// (after 15 m of travel) with R_t × the amplitude of the same pulse after 15 m of travel in a
/// non-reflecting 30 m tube (linear theory: p_reflected = R_t p_incident; inviscid, tiny
/// amplitude; comparing at equal travel removes the scheme's own damping), within 1 %.
#[test]
fn reflection_coefficient_scales_the_reflected_pulse() {
    let base = builtin::single_pulse_toml().replace("points = 1001", "points = 2001");
    let reflected = peak_mid_p(&base.replace("rt = 0.0", "rt = 0.5"), 2)[1];
    let long = base
        .replace("length = 10.0", "length = 30.0")
        .replace("points = 2001", "points = 6001");
    let travelled = peak_mid_p(&long, 2).into_iter().fold(f64::MIN, f64::max);
    let ratio = reflected / travelled;
    eprintln!("R_t = 0.5: reflected / travelled = {ratio:.4}");
    assert!((ratio - 0.5).abs() < 0.005, "{ratio}");
}

fn one_vessel(outlet: Outlet) -> Network {
    Network::new(NetworkSpec {
        name: "steady".into(),
        blood: Blood::default(),
        initial_pressure: None,
        inlet: Inlet::Flow {
            waveform: Waveform {
                t: vec![0.0, 1.0],
                v: vec![5e-6, 5e-6],
            },
        },
        vessels: vec![VesselSpec {
            name: "v".into(),
            from: 1,
            to: 2,
            length: 0.1,
            radius_in: 3e-3,
            radius_out: None,
            radius_table: None,
            wall_thickness: Some(3e-4),
            young_modulus: 7e5,
            stiffness: None,
            external_pressure: 0.0,
            profile: 2.0,
            points: Some(21),
            stenosis: None,
            outlet: Some(outlet),
        }],
        links: vec![],
    })
    .unwrap()
}

/// Steady Q = 5 ml/s: the outlet pressure is p_out + R Q (resistance) and p_v + (R1 + R2) Q
/// (Windkessel, capacitor charged), to 1e-6 relative (analytic), with LCG and the box scheme.
#[test]
fn resistance_and_windkessel_steady_states() {
    let q = 5e-6;
    for (outlet, expected, t_end) in [
        (
            Outlet::Resistance {
                r: 1e9,
                p_out: 500.0,
            },
            500.0 + 1e9 * q,
            2.0,
        ),
        (
            Outlet::Windkessel3 {
                r1: 2e8,
                r2: 2e9,
                c: 1e-11,
                p_v: 300.0,
            },
            300.0 + 2.2e9 * q,
            3.0,
        ),
    ] {
        for scheme in [SchemeKind::Lcg, SchemeKind::Box] {
            let opts = SolverOptions {
                scheme,
                ..Default::default()
            };
            let mut sim = Simulation::new(one_vessel(outlet.clone()), &opts).unwrap();
            let mut acc = StepStats::default();
            sim.advance_to(t_end, &mut acc).unwrap();
            let n = sim.solver.grid(VesselId(0)).n;
            let p = sim.solver.pressure_at(&sim.state, VesselId(0), n - 1);
            assert!(
                (p / expected - 1.0).abs() < 1e-6,
                "{scheme:?}: {p} vs {expected}"
            );
        }
    }
}
