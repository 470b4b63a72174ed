//! Straight-pipe checks of the steady 2D solver against closed-form Poiseuille solutions.

use hemocosim::stenosis2d::assembly::Physics;
use hemocosim::stenosis2d::{
    InletProfile, LesionModel, LesionShape, LesionSolver, Mesh, MeshSpec, NewtonParams, Rheology,
    SeverityKind, Vessel,
};
use std::f64::consts::PI;

const R: f64 = 1.5e-3;

fn pipe(length: f64) -> Vessel {
    Vessel {
        radius: R,
        outlet_radius: R,
        upstream: 0.0,
        lesion_length: length,
        downstream: 0.0,
        severity: 0.5,
        severity_kind: SeverityKind::Area,
        shape: LesionShape::Table(vec![(0.0, R), (length, R)]),
    }
}

fn solve(rheology: Rheology, q: f64, length: f64, spec: MeshSpec) -> (LesionModel, Vec<f64>, u32) {
    let v = pipe(length);
    let mesh = Mesh::build(&v, &spec).unwrap();
    let phys = Physics {
        density: 1060.0,
        rheology,
        backflow_beta: 1.0,
    };
    let model = LesionModel::new(v, mesh, phys, InletProfile::Parabolic, 0.5 * length);
    let mut solver =
        LesionSolver::new(&model, 0.0, NewtonParams::default(), faer::Par::Seq).unwrap();
    let t0 = std::time::Instant::now();
    let (state, stats) = solver.solve_steady(&model, q, 0.0, 0.0).unwrap();
    eprintln!(
        "{stats:?} {} dofs wall {:?} asm {} fac {} sol {} sym {}",
        model.dofs(),
        t0.elapsed(),
        solver.time_assembly,
        solver.time_factor,
        solver.time_solve,
        solver.time_symbolic
    );
    (model, state.x, stats.iterations)
}

/// Newtonian Poiseuille (analytic): ΔP = 8μQL/(πR⁴), u_z = 2Q/(πR²)(1 − r²/R²) at mid-length,
/// WSS = 4μQ/(πR³); all within 0.1 %. Re ≈ 260, so convection is active in the discrete system.
#[test]
fn newtonian_poiseuille_dp_profile_wss() {
    let q = 2e-6;
    let l = 20.0 * R;
    let spec = MeshSpec {
        cells_per_d: 4,
        radial_cells: 8,
        refine_from_d: 0.0,
        refine_to_d: 20.0,
        ..MeshSpec::level(1)
    };
    let (model, x, _) = solve(Rheology::newtonian(), q, l, spec);
    let mu = 0.00345;
    let dp_exact = 8.0 * mu * q * l / (PI * R.powi(4));
    let out = model.outputs(&x);
    let e_dp = (out.dp - dp_exact).abs() / dp_exact;
    assert!(e_dp < 1e-3, "dp error {e_dp}");
    let umax = 2.0 * q / (PI * R * R);
    let m = &model.mesh;
    let mut worst: f64 = 0.0;
    for j in 0..=2 * m.nr {
        let n = m.node(m.nz, j);
        let r = m.nodes[n][0];
        let exact = umax * (1.0 - (r / R).powi(2));
        worst = worst.max((x[2 * n + 1] - exact).abs() / umax);
    }
    assert!(worst < 1e-3, "profile error {worst}");
    let wss_exact = 4.0 * mu * q / (PI * R.powi(3));
    for (z, w, _) in model.wall_shear(&x) {
        assert!(
            (w - wss_exact).abs() < 1e-3 * wss_exact,
            "wss {w} vs {wss_exact} at {z}"
        );
    }
    eprintln!("Poiseuille: dp error {e_dp:e}, profile error {worst:e}");
}
