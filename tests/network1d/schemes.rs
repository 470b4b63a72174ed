//! LCG against the independent MUSCL finite-volume scheme (a second method) on the Boileau 2015
//! benchmark cases 2–4, and the observed order of convergence of both schemes on a smooth case.

use crate::scheme_options;
use hemocosim::network1d::boundary::{Inlet, Outlet};
use hemocosim::network1d::network::NetworkSpec;
use hemocosim::network1d::tube::Blood;
use hemocosim::network1d::vessel::VesselSpec;
use hemocosim::network1d::{builtin, Network, SchemeKind, Simulation, Solver, VesselId};
use hemocosim::network1d::{Probe, Quantity, RunConfig, Site};

fn last_cycle(
    name: &str,
    scheme: SchemeKind,
    points: usize,
    cycles: usize,
) -> (Vec<Vec<f64>>, usize) {
    let net = builtin::by_name(name).unwrap();
    let probes: Vec<Probe> = (0..net.vessels.len())
        .flat_map(|k| {
            [Quantity::P, Quantity::Q].map(|quantity| Probe {
                vessel: VesselId(k as u32),
                site: Site::Mid,
                quantity,
            })
        })
        .collect();
    let mut sim = Simulation::new(net, &scheme_options(scheme, points)).unwrap();
    let cfg = RunConfig {
        max_cycles: cycles,
        tolerance: Some(1e-2 * hemocosim::units::MMHG_PA),
        samples_per_cycle: 200,
        probes,
    };
    let r = sim.run(&cfg, |_, _| {}).unwrap();
    (r.samples, r.cycles_run)
}

fn rel_l2(a: &[f64], b: &[f64]) -> f64 {
    let num: f64 = a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum();
    let den: f64 = b.iter().map(|y| y * y).sum();
    (num / den).sqrt()
}

/// Relative L2 difference of mid-vessel pressure and flow over the last cycle < 1 % at 100
/// points per segment, LCG vs MUSCL, after both reached periodicity (cycle change < 0.01 mmHg
/// or 25 cycles), on boileau-cca, boileau-uta and boileau-aortic-bifurcation.
#[test]
fn lcg_and_muscl_agree_on_boileau_cases() {
    for name in ["boileau-cca", "boileau-uta", "boileau-aortic-bifurcation"] {
        let (l, nl) = last_cycle(name, SchemeKind::Lcg, 100, 25);
        let (m, nm) = last_cycle(name, SchemeKind::Muscl, 100, 25);
        for (k, (a, b)) in l.iter().zip(&m).enumerate() {
            let d = rel_l2(a, b);
            let what = if k % 2 == 0 { "p" } else { "q" };
            eprintln!(
                "{name} vessel {} {what}: rel L2 {:.4} % (cycles {nl}/{nm})",
                k / 2,
                100.0 * d
            );
            assert!(d < 0.01, "{name} vessel {} {what}: {d}", k / 2);
        }
    }
}

/// A smooth case: a 2 m tapered (r 4 → 3 mm) viscous vessel driven by a Gaussian inflow pulse,
/// non-reflecting outlet.
fn smooth_network() -> Network {
    smooth_network_with(2.0, Outlet::Reflection { rt: 0.0 })
}

/// The smooth case with another length [m] and outlet.
fn smooth_network_with(length: f64, outlet: Outlet) -> Network {
    Network::new(NetworkSpec {
        name: "smooth".into(),
        blood: Blood::default(),
        initial_pressure: None,
        inlet: Inlet::GaussianFlow {
            q_peak: 1e-5,
            t_peak: 0.1,
            width: 0.04,
            period: 1.0,
        },
        vessels: vec![VesselSpec {
            name: "v".into(),
            from: 1,
            to: 2,
            length,
            radius_in: 4e-3,
            radius_out: Some(3e-3),
            radius_table: None,
            wall_thickness: Some(4e-4),
            young_modulus: 4e5,
            stiffness: None,
            external_pressure: 0.0,
            profile: 2.0,
            points: None,
            stenosis: None,
            outlet: Some(outlet),
        }],
        links: vec![],
    })
    .unwrap()
}

/// Self-convergence: solutions on 41, 81, 161, 321 points with Δt ∝ Δx, compared on the
/// coarse points at t = 0.2 s (the pulse inside the vessel); observed order log2(e_h / e_h/2)
/// ≈ 2 for both schemes (measured: LCG 1.90, 1.96; MUSCL 2.01, 2.00).
#[test]
fn both_schemes_converge_at_second_order() {
    let net = smooth_network();
    for scheme in [SchemeKind::Lcg, SchemeKind::Muscl] {
        let mut sols = Vec::new();
        let dt0 = 2e-3;
        for (level, n) in [41usize, 81, 161, 321].into_iter().enumerate() {
            let mut solver = Solver::new(&net, &scheme_options(scheme, n)).unwrap();
            let mut st = solver.initial_state(&net);
            let dt = dt0 / (1 << level) as f64;
            let steps = (0.2 / dt).round() as usize;
            for _ in 0..steps {
                solver.step(&net, &mut st, dt).unwrap();
            }
            let stride = (n - 1) / 40;
            let q: Vec<f64> = (0..41).map(|i| st.q[i * stride]).collect();
            sols.push(q);
        }
        let err = |a: &[f64], b: &[f64]| {
            a.iter()
                .zip(b)
                .map(|(x, y)| (x - y).powi(2))
                .sum::<f64>()
                .sqrt()
        };
        let e: Vec<f64> = (0..3).map(|k| err(&sols[k], &sols[k + 1])).collect();
        let p1 = (e[0] / e[1]).log2();
        let p2 = (e[1] / e[2]).log2();
        eprintln!("{scheme:?}: differences {e:?}, observed orders {p1:.2}, {p2:.2}");
        assert!(p2 > 1.7 && p2 < 2.5, "{scheme:?}: order {p2}");
    }
}

/// Regression (issue #3: order ≈ 1 with a Windkessel outlet): the outgoing characteristic of a
/// tapered vessel missed the taper term of its source, which made every outlet of a tapered
/// vessel first order. A 0.5 m tapered (r 4 → 3 mm) viscous vessel with an RCR outlet
/// (R1 2e8, R2 1e9 Pa·s/m³, C 1e-10 m³/Pa), a Gaussian inflow pulse, compared at t = 0.16 s
/// while the pulse crosses the outlet, on 41, 81, 161, 321 points with Δt ∝ Δx (self-convergence):
/// LCG order ≈ 2 (measured 2.03, 1.99; before the fix 1.42, 1.21). MUSCL stays ≈ 1 there
/// (measured 1.31, 1.04: its second Runge–Kutta stage sees the end points at the old time), so
/// only LCG is asserted. The implicit box scheme (θ = ½, every boundary law implicit), at ten times
/// LCG's steps (4, 2, 1, 0.5 ms, Courant number ≈ 2.4): order ≈ 2 (measured 2.01, 1.99; 1.99, 1.74
/// before its backward-Euler start, when the inflow's jump at t = 0 excited θ = ½'s undamped mode).
#[test]
fn tapered_windkessel_outlet_is_second_order_lcg_and_box() {
    let net = smooth_network_with(
        0.5,
        Outlet::Windkessel3 {
            r1: 2e8,
            r2: 1e9,
            c: 1e-10,
            p_v: 0.0,
        },
    );
    for (scheme, dt0) in [(SchemeKind::Lcg, 4e-4), (SchemeKind::Box, 4e-3)] {
        let mut sols = Vec::new();
        for (level, n) in [41usize, 81, 161, 321].into_iter().enumerate() {
            let mut solver = Solver::new(&net, &scheme_options(scheme, n)).unwrap();
            let mut st = solver.initial_state(&net);
            let dt = dt0 / (1 << level) as f64;
            for _ in 0..(0.16 / dt).round() as usize {
                solver.step(&net, &mut st, dt).unwrap();
            }
            let stride = (n - 1) / 40;
            sols.push((0..41).map(|i| st.q[i * stride]).collect::<Vec<f64>>());
        }
        let err = |a: &[f64], b: &[f64]| {
            a.iter()
                .zip(b)
                .map(|(x, y)| (x - y).powi(2))
                .sum::<f64>()
                .sqrt()
        };
        let e: Vec<f64> = (0..3).map(|k| err(&sols[k], &sols[k + 1])).collect();
        let (p1, p2) = ((e[0] / e[1]).log2(), (e[1] / e[2]).log2());
        eprintln!("tapered RCR outlet, {scheme:?}: differences {e:?}, orders {p1:.2}, {p2:.2}");
        assert!(p1 > 1.7 && p2 > 1.7, "{scheme:?}: orders {p1} {p2}");
        assert!(p1 < 2.5 && p2 < 2.5, "{scheme:?}: orders {p1} {p2}");
    }
}
