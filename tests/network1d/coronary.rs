//! The open-loop coronary outlet (Kim et al. 2010) in a network: at steady inflow and constant
//! intramyocardial pressure the analytic steady state of the circuit (series resistances,
//! capacitors charged) must be reached.

use hemocosim::network1d::boundary::{Coronary, Inlet, Outlet, Waveform};
use hemocosim::network1d::network::NetworkSpec;
use hemocosim::network1d::tube::Blood;
use hemocosim::network1d::vessel::VesselSpec;
use hemocosim::network1d::StepStats;
use hemocosim::network1d::{Network, SchemeKind, Simulation, SolverOptions, VesselId};

/// Steady Q = 1 ml/s into R_a, R_am, R_v to p_v: end pressure p_v + Q (R_a + R_am + R_v) to 1e-6
/// (analytic), P1 = p_v + Q (R_am + R_v), P2 = p_v + Q R_v; with LCG and the box scheme.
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
            radius_table: None,
            wall_thickness: Some(2e-4),
            young_modulus: 8e5,
            stiffness: None,
            external_pressure: 0.0,
            profile: 2.0,
            points: Some(11),
            stenosis: None,
            outlet: Some(Outlet::Coronary(k.clone())),
        }],
        links: vec![],
    })
    .unwrap();
    for scheme in [SchemeKind::Lcg, SchemeKind::Box] {
        let opts = SolverOptions {
            scheme,
            ..Default::default()
        };
        let mut sim = Simulation::new(net.clone(), &opts).unwrap();
        let mut acc = StepStats::default();
        sim.advance_to(1.0, &mut acc).unwrap(); // time constants ≤ 0.02 s
        let n = sim.solver.grid(VesselId(0)).n;
        let p_end = sim.solver.pressure_at(&sim.state, VesselId(0), n - 1);
        let q = 1e-6;
        let expected = k.p_v + q * (k.ra + k.ram + k.rv);
        assert!(
            (p_end / expected - 1.0).abs() < 1e-6,
            "{scheme:?}: {p_end} vs {expected}"
        );
        assert!((sim.state.pc[0] / (k.p_v + q * (k.ram + k.rv)) - 1.0).abs() < 1e-6);
        assert!((sim.state.pc2[0] / (k.p_v + q * k.rv) - 1.0).abs() < 1e-6);
    }
}

/// Distal-LAD velocity of `arterial61-coronary-kim` over the last of `cycles` cycles (LCG, 41
/// points per segment), sampled 200 times a cycle, with the sample times within the cycle.
fn lad_velocity(drive: Option<f64>, cycles: usize) -> (Vec<f64>, Vec<f64>, f64) {
    use hemocosim::network1d::builtin;
    use hemocosim::network1d::{Probe, Quantity, RunConfig, Site};
    let net = builtin::by_name("arterial61-coronary-kim").unwrap();
    let mut sim = Simulation::new(
        net,
        &SolverOptions {
            points: Some(41),
            ..Default::default()
        },
    )
    .unwrap();
    if let Some(p) = drive {
        sim.solver.set_intramyocardial_pressure(Some(p));
    }
    let lad = sim.network.vessel_id("lad_distal").unwrap();
    let probes = [Quantity::U, Quantity::Q].map(|quantity| Probe {
        vessel: lad,
        site: Site::Mid,
        quantity,
    });
    let cfg = RunConfig {
        max_cycles: cycles,
        tolerance: None,
        samples_per_cycle: 200,
        probes: probes.to_vec(),
    };
    let r = sim.run(&cfg, |_, _| {}).unwrap();
    let period = sim.period();
    let tau: Vec<f64> = r.times.iter().map(|t| t.rem_euclid(period)).collect();
    let mean_q = r.samples[1].iter().sum::<f64>() / r.samples[1].len() as f64;
    (tau, r.samples[0].clone(), mean_q)
}

/// Physiological coronary flow with Kim et al. 2010 outlets (`arterial61-coronary-kim`, P_im =
/// LV pressure): the distal LAD flow is diastolic-dominant. Asserted: the diastolic-to-systolic
/// peak velocity ratio (DSVR, systole = the inlet's ejection phase t_on–t_off = 0.08–0.33 s) in
/// 1.2–3.4, i.e. above 1 and within 2 SD of the normal-LAD value 2.08 ± 0.64 measured by
/// transthoracic Doppler in the mid–distal LAD of patients without significant LAD stenosis
/// (PMID 16932084, which found < 1.6 in 91 % of those with ≥ 70 % stenosis); mean LAD flow
/// positive. Second method: the same network with P_im held at 0 through the solver hook
/// (`set_intramyocardial_pressure(Some(0))`) loses the diastolic dominance (DSVR < 1.2), so the
/// shape comes from the intramyocardial pressure, as Kim et al. describe. Measured: DSVR 1.49
/// (diastolic peak 54.7 cm/s at 0.55 s, early-systolic 36 cm/s), with P_im = 0: 0.71; mean
/// distal-LAD flow 1.83 ml/s.
#[test]
fn kim_outlets_give_diastolic_dominant_lad_flow() {
    let dsvr = |tau: &[f64], u: &[f64]| {
        let (mut sys, mut dia) = (f64::MIN, f64::MIN);
        for (&t, &v) in tau.iter().zip(u) {
            if (0.08..=0.33).contains(&t) {
                sys = sys.max(v);
            } else {
                dia = dia.max(v);
            }
        }
        dia / sys
    };
    let (tau, u, mean_q) = lad_velocity(None, 3);
    let r = dsvr(&tau, &u);
    let (tau0, u0, _) = lad_velocity(Some(0.0), 3);
    let r0 = dsvr(&tau0, &u0);
    let umax = u.iter().cloned().fold(f64::MIN, f64::max);
    eprintln!(
        "LAD: DSVR {r:.2} (P_im = 0: {r0:.2}), mean flow {:.3} ml/s, peak velocity {:.1} cm/s",
        mean_q * 1e6,
        umax * 100.0
    );
    assert!((1.2..=3.4).contains(&r), "DSVR {r}");
    assert!(mean_q > 0.0);
    assert!(r0 < 1.2, "without P_im: DSVR {r0}");
}
