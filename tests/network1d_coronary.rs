//! The open-loop coronary outlet (Kim et al. 2010) in a network: at steady inflow and constant
//! intramyocardial pressure the analytic steady state of the circuit (series resistances,
//! capacitors charged) must be reached.

use hemocosim::network1d::boundary::{Coronary, Inlet, Outlet, Waveform};
use hemocosim::network1d::network::{Blood, NetworkSpec};
use hemocosim::network1d::solver::StepStats;
use hemocosim::network1d::vessel::VesselSpec;
use hemocosim::network1d::{Network, Simulation, SolverOptions, VesselId};

/// Steady Q = 1 ml/s into R_a, R_am, R_v to p_v: end pressure p_v + Q (R_a + R_am + R_v) to 1e-6
/// (analytic), P1 = p_v + Q (R_am + R_v), P2 = p_v + Q R_v.
#[test]
fn coronary_outlet_reaches_analytic_steady_state() {
    let k = Coronary {
        ra: 2e9,
        ram: 3e9,
        rv: 1e9,
        ca: 1e-12,
        cim: 4e-12,
        p_v: 1000.0,
        p_im: Some(Waveform {
            t: vec![0.0, 1.0],
            v: vec![3000.0, 3000.0],
        }),
    };
    let net = Network::new(NetworkSpec {
        name: "coronary".into(),
        blood: Blood::default(),
        initial_pressure: Some(5000.0),
        inlet: Inlet::Flow {
            waveform: Waveform {
                t: vec![0.0, 1.0],
                v: vec![1e-6, 1e-6],
            },
        },
        vessels: vec![VesselSpec {
            name: "lad".into(),
            from: 1,
            to: 2,
            length: 0.03,
            radius_in: 1.5e-3,
            radius_out: None,
            wall_thickness: Some(2e-4),
            young_modulus: 8e5,
            external_pressure: 0.0,
            profile: 2.0,
            points: Some(11),
            stenosis: None,
            outlet: Some(Outlet::Coronary(k.clone())),
        }],
        links: vec![],
    })
    .unwrap();
    let mut sim = Simulation::new(net, &SolverOptions::default()).unwrap();
    let mut acc = StepStats::default();
    sim.advance_to(1.0, &mut acc).unwrap(); // time constants ≤ 0.02 s
    let n = sim.solver.grid(VesselId(0)).n;
    let p_end = sim.solver.pressure_at(&sim.state, VesselId(0), n - 1);
    let q = 1e-6;
    let expected = k.p_v + q * (k.ra + k.ram + k.rv);
    assert!(
        (p_end / expected - 1.0).abs() < 1e-6,
        "{p_end} vs {expected}"
    );
    assert!((sim.state.pc[0] / (k.p_v + q * (k.ram + k.rv)) - 1.0).abs() < 1e-6);
    assert!((sim.state.pc2[0] / (k.p_v + q * k.rv) - 1.0).abs() < 1e-6);
}
