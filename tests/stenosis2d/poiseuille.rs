//! Straight-pipe checks of the steady 2D solver against closed-form Poiseuille solutions.

use hemocosim::stenosis2d::assembly::Physics;
use hemocosim::stenosis2d::{
    InletProfile, LesionModel, LesionShape, LesionSolver, Mesh, MeshSpec, NewtonParams, Rheology,
    SeverityKind, UniformSpec, Vessel,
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
    let spec = MeshSpec::Uniform(UniformSpec {
        cells_per_d: 4,
        radial_cells: 8,
        refine_from_d: 0.0,
        refine_to_d: 20.0,
        ..UniformSpec::level(1)
    });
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

/// Shear rate γ̇ [1/s] of the clipped power law at shear stress τ [Pa]: the inverse of
/// τ = μ(γ̇) γ̇ with μ = clamp(k γ̇^(n−1), μ_min, μ_max) (rheology.md).
fn power_law_shear_rate(tau: f64, k: f64, n: f64, mu_min: f64, mu_max: f64) -> f64 {
    let g1 = (mu_max / k).powf(1.0 / (n - 1.0)); // μ = μ_max below this shear rate
    let g2 = (mu_min / k).powf(1.0 / (n - 1.0)); // μ = μ_min above
    if tau <= mu_max * g1 {
        tau / mu_max
    } else if tau >= mu_min * g2 {
        tau / mu_min
    } else {
        (tau / k).powf(1.0 / n)
    }
}

/// Exact developed profile for the pressure gradient G [Pa/m]: u(r) = ∫_r^R γ̇(G s / 2) ds,
/// integrated by composite Simpson with 4000 panels.
fn power_law_profile(g: f64, r: f64) -> f64 {
    let n = 4000;
    let h = (R - r) / n as f64;
    let f = |s: f64| power_law_shear_rate(0.5 * g * s, 0.017, 0.708, 1e-4, 0.056);
    let mut acc = f(r) + f(R);
    for i in 1..n {
        acc += f(r + i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
    }
    acc * h / 3.0
}

fn power_law_flow(g: f64) -> f64 {
    let n = 400;
    let h = R / n as f64;
    (0..n)
        .map(|i| {
            let r = (i as f64 + 0.5) * h;
            2.0 * PI * r * power_law_profile(g, r) * h
        })
        .sum()
}

/// Power-law (clipped, rheology.md parameters) Poiseuille: after the entrance length, the
/// computed axial profile and pressure gradient match the exact developed solution (closed-form
/// constitutive inverse, quadrature) within 0.5 %. Exercises the dμ/dγ̇ Newton term.
#[test]
fn power_law_poiseuille_matches_exact_profile() {
    let q = 0.5e-6;
    let l = 40.0 * R;
    let spec = MeshSpec::Uniform(UniformSpec {
        cells_per_d: 3,
        radial_cells: 10,
        refine_from_d: 0.0,
        refine_to_d: 20.0,
        ..UniformSpec::level(1)
    });
    let (model, x, iterations) = solve(Rheology::power_law(), q, l, spec);
    assert!(iterations < 40, "{iterations}");
    // the exact gradient for this Q, by bisection on Q(G)
    let (mut lo, mut hi) = (1.0f64, 1e6f64);
    for _ in 0..60 {
        let mid = (lo * hi).sqrt();
        if power_law_flow(mid) < q {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let g = 0.5 * (lo + hi);
    let m = &model.mesh;
    let nn = m.nodes.len();
    // gradient from the axis pressures at z = 10 D and 18 D (vertex columns)
    let col = |zt: f64| {
        let i = m.z_vertices.iter().position(|&z| z >= zt - 1e-12).unwrap();
        let n = m.node(2 * i, 0);
        (m.nodes[n][1], x[2 * nn + m.vertex_index[n]])
    };
    let (za, pa) = col(10.0 * 2.0 * R);
    let (zb, pb) = col(18.0 * 2.0 * R);
    let g_num = (pa - pb) / (zb - za);
    let e_g = (g_num - g).abs() / g;
    assert!(e_g < 5e-3, "gradient {g_num} vs exact {g}: {e_g}");
    let ic = m
        .z_vertices
        .iter()
        .position(|&z| z >= 14.0 * 2.0 * R)
        .unwrap();
    let u0 = power_law_profile(g, 0.0);
    let mut worst: f64 = 0.0;
    for j in 0..=2 * m.nr {
        let n = m.node(2 * ic, j);
        let r = m.nodes[n][0];
        worst = worst.max((x[2 * n + 1] - power_law_profile(g, r)).abs() / u0);
    }
    assert!(worst < 5e-3, "profile error {worst}");
    eprintln!("power law: gradient error {e_g:e}, profile error {worst:e}");
}
