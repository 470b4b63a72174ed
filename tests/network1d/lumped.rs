//! Junction mass conservation (a physical invariant), the Young–Tsai link against svOneDSolver's
//! closed form (reference file `tests/data/network1d/tube_stenosis_r.in`), and the coupled
//! interface of issue #6 (external lesion) against its prescribed linear law.

use hemocosim::network1d::boundary::{Inlet, Outlet, Waveform};
use hemocosim::network1d::lumped::{ExternalLesion, YoungTsai};
use hemocosim::network1d::network::{LinkSpec, NetworkSpec};
use hemocosim::network1d::tube::Blood;
use hemocosim::network1d::vessel::VesselSpec;
use hemocosim::network1d::{builtin, Network, SchemeKind, Simulation, SolverOptions, VesselId};
use hemocosim::network1d::{RunConfig, StepStats};
use hemocosim::units::DYN_PER_CM2_PA;

/// ADAN56 (77 segments, 40 junctions incl. the subclavian/axillary ones): every junction conserves
/// mass to round-off (relative imbalance < 1e-11: the round-off of u = W ∓ 4c in the
/// characteristic closure) over one cycle, Newton never fails.
#[test]
fn junctions_conserve_mass_on_adan56() {
    let net = builtin::by_name("adan56").unwrap();
    assert!(net.junction_count() >= 30);
    let mut sim = Simulation::new(
        net,
        &SolverOptions {
            points: Some(7),
            ..Default::default()
        },
    )
    .unwrap();
    let r = sim
        .run(
            &RunConfig {
                max_cycles: 1,
                tolerance: None,
                samples_per_cycle: 20,
                probes: vec![],
            },
            |_, _| {},
        )
        .unwrap();
    eprintln!(
        "adan56: max junction iterations {}, max mass imbalance {:.2e}",
        r.max_junction_iterations, r.max_junction_mass_error
    );
    assert!(
        r.max_junction_mass_error < 1e-11,
        "{}",
        r.max_junction_mass_error
    );
    assert!(r.max_junction_iterations < 20);
}

/// The svOneDSolver geometry: S0 = 10 cm², S1 = 5 cm², L = 10 cm, Q = 100 cm³/s, in SI.
fn stenosis_tube(with_link: bool) -> Network {
    let r0 = (10e-4 / std::f64::consts::PI).sqrt();
    let vessel = |name: &str, from, to, outlet| VesselSpec {
        name: name.into(),
        from,
        to,
        length: 0.10,
        radius_in: r0,
        radius_out: None,
        radius_table: None,
        wall_thickness: Some(2e-3),
        young_modulus: 5e7,
        stiffness: None,
        external_pressure: 0.0,
        profile: 2.0,
        points: Some(21),
        stenosis: None,
        outlet,
    };
    let links = if with_link {
        vec![LinkSpec {
            node: 2,
            model: YoungTsai {
                reference_area: 10e-4,
                throat_area: 5e-4,
                length: 0.10,
                kt: 1.52,
                ku: 1.2,
            },
        }]
    } else {
        vec![]
    };
    Network::new(NetworkSpec {
        name: "tube_stenosis".into(),
        blood: Blood {
            density: 1060.0,
            viscosity: 4e-3,
        },
        initial_pressure: None,
        inlet: Inlet::Flow {
            waveform: Waveform {
                t: vec![0.0, 0.1],
                v: vec![100e-6, 100e-6],
            },
        },
        vessels: vec![
            vessel("seg0", 1, 2, None),
            vessel(
                "seg2",
                2,
                3,
                Some(Outlet::Resistance {
                    r: 1e7,
                    p_out: 1000.0,
                }),
            ),
        ],
        links,
    })
    .unwrap()
}

/// Options for `scheme`; the box scheme with θ = 0.6: these tests wait for a steady state, and
/// at θ = ½ the box scheme adds no damping to the start-up oscillation of this stiff, nearly
/// inviscid tube (0.8 % of ΔP left after 1.5 s, 0.01 % after 6 s), where LCG's own dissipation
/// settles it within 1.5 s. The steady state does not depend on θ.
fn with(scheme: SchemeKind) -> SolverOptions {
    SolverOptions {
        scheme,
        theta: (scheme == SchemeKind::Box).then_some(0.6),
        ..Default::default()
    }
}

fn steady(sim: &mut Simulation) {
    let mut acc = StepStats::default();
    // flow start-up transient (a slow mode decaying over ~1 s), then steady
    sim.advance_to(1.5, &mut acc).unwrap();
}

/// Young–Tsai link in a network reproduces svOneDSolver's closed-form ΔP = 130.576 dyn/cm²
/// (`tests/data/network1d/tube_stenosis_r.in`) at steady flow, to 0.01 %, with LCG and the box
/// scheme.
#[test]
fn young_tsai_link_reproduces_svonedsolver_dp() {
    let input = include_str!("../data/network1d/tube_stenosis_r.in");
    assert!(input.contains("STENOSIS") && input.contains("1.06 0.04"));
    for scheme in [SchemeKind::Lcg, SchemeKind::Box] {
        let mut sim = Simulation::new(stenosis_tube(true), &with(scheme)).unwrap();
        steady(&mut sim);
        let s = sim.solver.interface_state(&sim.network, &sim.state, 0);
        assert!((s.q_in_m3_s - 100e-6).abs() < 1e-9, "q {}", s.q_in_m3_s);
        let dp = (s.p_proximal_pa - s.p_distal_pa) / DYN_PER_CM2_PA;
        eprintln!(
            "{scheme:?}: Young–Tsai link: Q = {:.6e} m³/s, ΔP = {dp:.4} dyn/cm²",
            s.q_in_m3_s
        );
        assert!((dp - 130.576).abs() < 0.013, "{scheme:?}: {dp}");
    }
}

/// The coupled interface: a link driven by an external linearised lesion
/// ΔP = ΔP0 + dΔP/dQ (Q − Q0) gives exactly that drop at steady flow, and restoring the
/// network's own model restores the Young–Tsai drop (LCG and the box scheme).
#[test]
fn external_lesion_drives_the_link() {
    for scheme in [SchemeKind::Lcg, SchemeKind::Box] {
        external_lesion_case(scheme);
    }
}

fn external_lesion_case(scheme: SchemeKind) {
    let mut sim = Simulation::new(stenosis_tube(true), &with(scheme)).unwrap();
    let ext = ExternalLesion::from_response(
        &hemocosim::msgs::LesionResponse {
            dp_pa: 40.0,
            ddp_dq_pa_s_m3: 2e5,
            ..Default::default()
        },
        50e-6,
    );
    sim.solver.set_external_lesion(0, Some(ext));
    steady(&mut sim);
    let s = sim.solver.interface_state(&sim.network, &sim.state, 0);
    let expected = 40.0 + 2e5 * (s.q_in_m3_s - 50e-6);
    assert!(
        (s.p_proximal_pa - s.p_distal_pa - expected).abs() < 1e-6 * expected,
        "{} vs {expected}",
        s.p_proximal_pa - s.p_distal_pa
    );
    sim.solver.set_external_lesion(0, None);
    let mut acc = StepStats::default();
    sim.advance_to(3.0, &mut acc).unwrap();
    let s = sim.solver.interface_state(&sim.network, &sim.state, 0);
    assert!(((s.p_proximal_pa - s.p_distal_pa) / DYN_PER_CM2_PA - 130.576).abs() < 0.013);
}

/// Without the link the two identical vessels join through a plain junction: no pressure jump
/// (total pressure continuity with equal areas), so the ΔP above is the link's alone.
#[test]
fn plain_junction_has_no_drop() {
    let mut sim = Simulation::new(stenosis_tube(false), &SolverOptions::default()).unwrap();
    steady(&mut sim);
    let g0 = sim.solver.grid(VesselId(0)).n;
    let p_up = sim.solver.pressure_at(&sim.state, VesselId(0), g0 - 1);
    let p_down = sim.solver.pressure_at(&sim.state, VesselId(1), 0);
    assert!((p_up - p_down).abs() < 1e-6, "{}", p_up - p_down);
}

/// The coupled inlet: a flow set by a partner replaces the network's inlet from the next step,
/// and restoring it brings the network's waveform back (mass: inlet flow equals the set value);
/// LCG and the box scheme.
#[test]
fn coupled_inlet_overrides_the_waveform() {
    for scheme in [SchemeKind::Lcg, SchemeKind::Box] {
        coupled_inlet_case(scheme);
    }
}

fn coupled_inlet_case(scheme: SchemeKind) {
    use hemocosim::network1d::boundary::InletValue;
    let mut sim = Simulation::new(stenosis_tube(false), &with(scheme)).unwrap();
    let mut acc = StepStats::default();
    sim.solver.set_inlet_override(Some(InletValue::Flow(40e-6)));
    sim.advance_to(0.01, &mut acc).unwrap();
    assert!((sim.state.q[0] - 40e-6).abs() < 1e-15);
    sim.solver
        .set_inlet_override(Some(InletValue::Pressure(2000.0)));
    sim.advance_to(0.02, &mut acc).unwrap();
    assert!((sim.solver.pressure_at(&sim.state, VesselId(0), 0) - 2000.0).abs() < 1e-6);
    sim.solver.set_inlet_override(None);
    sim.advance_to(0.03, &mut acc).unwrap();
    assert!((sim.state.q[0] - 100e-6).abs() < 1e-15);
}
