//! Tapered vessels: the tapering source term keeps a tapered vessel at uniform pressure at rest
//! (an exact equilibrium of the continuous equations), for both schemes.

use crate::scheme_options;
use hemocosim::network1d::boundary::{Inlet, Outlet, Waveform};
use hemocosim::network1d::network::NetworkSpec;
use hemocosim::network1d::tube::Blood;
use hemocosim::network1d::vessel::VesselSpec;
use hemocosim::network1d::{Network, SchemeKind, Solver};

fn tapered(p0: f64) -> Network {
    Network::new(NetworkSpec {
        name: "taper".into(),
        blood: Blood::default(),
        initial_pressure: Some(p0),
        inlet: Inlet::Flow {
            waveform: Waveform {
                t: vec![0.0, 1.0],
                v: vec![0.0, 0.0],
            },
        },
        vessels: vec![VesselSpec {
            name: "v".into(),
            from: 1,
            to: 2,
            length: 0.032,
            radius_in: 1.53e-3,
            radius_out: Some(0.75e-3),
            radius_table: None,
            wall_thickness: Some(2.3e-4),
            young_modulus: 8.6e5,
            stiffness: None,
            external_pressure: 0.0,
            profile: 2.0,
            points: None,
            stenosis: None,
            outlet: Some(Outlet::Reflection { rt: 0.0 }),
        }],
        links: vec![],
    })
    .unwrap()
}

/// A strongly tapered vessel (A0 falls 4×) at uniform pressure and Q = 0 stays at rest: the flow
/// after 0.2 s is small against the flow scale A0·c0 (< 1e-3 at 41 points) and shrinks at least
/// ∝ Δx² (measured at 11/21/41 points: LCG 1.9e-4, 2.6e-5, 3.4e-6; MUSCL 3.1e-3, 7.9e-4, 2.0e-4).
#[test]
fn tapered_vessel_at_rest_stays_at_rest() {
    for scheme in [SchemeKind::Lcg, SchemeKind::Muscl] {
        let mut errs = Vec::new();
        for n in [11usize, 21, 41] {
            let net = tapered(10_000.0);
            let mut solver = Solver::new(&net, &scheme_options(scheme, n)).unwrap();
            let mut st = solver.initial_state(&net);
            while st.t < 0.2 {
                let dt = solver.stable_dt(&net, &st);
                solver.step(&net, &mut st, dt).unwrap();
            }
            let qmax = st.q.iter().fold(0.0f64, |m, q| m.max(q.abs()));
            let (a0, b) = net.vessels[0].wall(0.0);
            let scale = a0 * hemocosim::network1d::tube::wave_speed(a0, b, 1060.0);
            errs.push(qmax / scale);
        }
        eprintln!("{scheme:?}: spurious |Q|/(A0 c0) at 11, 21, 41 points: {errs:?}");
        assert!(errs[2] < 1e-3, "{scheme:?}: {errs:?}");
        assert!(errs[2] < errs[0] / 10.0, "{scheme:?}: {errs:?}");
    }
}

/// The box scheme keeps the same vessel at rest to round-off (|Q| < 1e-15 m³/s, |ΔA/A| < 1e-12
/// after 1 s at 11 and 41 points): the rest-state residual is part of its cell equations.
#[test]
fn box_scheme_keeps_a_tapered_vessel_exactly_at_rest() {
    for n in [11usize, 41] {
        let net = tapered(10_000.0);
        let mut solver = Solver::new(&net, &scheme_options(SchemeKind::Box, n)).unwrap();
        let mut st = solver.initial_state(&net);
        let a0 = st.a.clone();
        while st.t < 1.0 - 1e-9 {
            let dt = solver.stable_dt(&net, &st);
            solver.step(&net, &mut st, dt).unwrap();
        }
        let qmax = st.q.iter().fold(0.0f64, |m, q| m.max(q.abs()));
        let da =
            st.a.iter()
                .zip(&a0)
                .fold(0.0f64, |m, (a, b)| m.max((a / b - 1.0).abs()));
        eprintln!("box, {n} points: |Q| ≤ {qmax:e} m³/s, |ΔA/A| ≤ {da:e}");
        assert!(qmax < 1e-15 && da < 1e-12, "{qmax} {da}");
    }
}

/// A 50 % (area) cosine stenosis in a tapered 15 mm proximal-LAD-like segment, driven by the
/// default sigmoid pressure into a non-reflecting outlet: at 81 points the two independent schemes
/// agree on the cycle-mean outlet flow (< 1 %) and the mean and peak throat velocity (< 3 %).
/// (At 9 points MUSCL's dissipation across the steep A0 gives spurious reverse flow; resolve a
/// stenosis with ≥ 40 points.)
#[test]
fn stenosis_resolved_schemes_agree() {
    use hemocosim::network1d::boundary::SigmoidPressure;
    use hemocosim::network1d::vessel::{CosineStenosis, SeverityKind};
    use hemocosim::network1d::VesselId;
    use hemocosim::network1d::{Probe, Quantity, RunConfig, Simulation, Site};
    let inlet = SigmoidPressure::default();
    let net = Network::new(NetworkSpec {
        name: "sten".into(),
        blood: Blood::default(),
        initial_pressure: Some(inlet.diastolic),
        inlet: Inlet::SigmoidPressure(inlet),
        vessels: vec![VesselSpec {
            name: "a".into(),
            from: 1,
            to: 2,
            length: 0.015,
            radius_in: 1.9e-3,
            radius_out: Some(1.533e-3),
            radius_table: None,
            wall_thickness: Some(3.4e-4),
            young_modulus: 8.6e5,
            stiffness: None,
            external_pressure: 0.0,
            profile: 2.0,
            points: None,
            stenosis: Some(CosineStenosis {
                centre: 0.0075,
                length: 0.01,
                severity: 0.5,
                kind: SeverityKind::Area,
            }),
            outlet: Some(Outlet::Reflection { rt: 0.0 }),
        }],
        links: vec![],
    })
    .unwrap();
    let probes = vec![
        Probe {
            vessel: VesselId(0),
            site: Site::Mid,
            quantity: Quantity::U,
        },
        Probe {
            vessel: VesselId(0),
            site: Site::Outlet,
            quantity: Quantity::Q,
        },
    ];
    let run = |scheme| {
        let mut sim = Simulation::new(net.clone(), &scheme_options(scheme, 81)).unwrap();
        let r = sim
            .run(
                &RunConfig {
                    max_cycles: 3,
                    tolerance: None,
                    samples_per_cycle: 200,
                    probes: probes.clone(),
                },
                |_, _| {},
            )
            .unwrap();
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        (
            mean(&r.samples[0]),
            r.samples[0].iter().cloned().fold(f64::MIN, f64::max),
            mean(&r.samples[1]),
        )
    };
    let (lu, lp, lq) = run(SchemeKind::Lcg);
    let (mu, mp, mq) = run(SchemeKind::Muscl);
    eprintln!("throat mean u {lu:.4}/{mu:.4} m/s, peak {lp:.4}/{mp:.4} m/s, mean Q {lq:.4e}/{mq:.4e} m³/s (LCG/MUSCL)");
    assert!((lq / mq - 1.0).abs() < 0.01);
    assert!((lu / mu - 1.0).abs() < 0.03);
    assert!((lp / mp - 1.0).abs() < 0.03);
}
