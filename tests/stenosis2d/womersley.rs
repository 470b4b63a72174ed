//! Pulsatile solver (BDF2 + modified Newton, step-at-a-time API) against the analytic
//! Womersley solution in a straight rigid pipe, and the checkpoint/restore contract.

use hemocosim::stenosis2d::assembly::Physics;
use hemocosim::stenosis2d::womersley::Womersley;
use hemocosim::stenosis2d::*;
use std::f64::consts::PI;

const R: f64 = 1.5e-3;
const T: f64 = 0.8;

fn setup(steps: u32) -> (LesionModel, LesionSolver, Womersley) {
    let l = 8.0 * R;
    let v = Vessel {
        radius: R,
        outlet_radius: R,
        upstream: 0.0,
        lesion_length: l,
        downstream: 0.0,
        severity: 0.5,
        severity_kind: SeverityKind::Area,
        shape: LesionShape::Table(vec![(0.0, R), (l, R)]),
    };
    let spec = MeshSpec::Uniform(UniformSpec {
        cells_per_d: 2,
        radial_cells: 8,
        refine_from_d: 0.0,
        refine_to_d: 4.0,
        ..UniformSpec::level(0)
    });
    let mesh = Mesh::build(&v, &spec).unwrap();
    let mu = 0.00345;
    let w = Womersley::new(
        R,
        1060.0,
        mu,
        2.0 * PI / T,
        1.0e-6,
        &[faer::c64::new(0.8e-6, -0.4e-6), faer::c64::new(0.0, 0.3e-6)],
    );
    let phys = Physics {
        density: 1060.0,
        rheology: Rheology::Newtonian { mu },
        backflow_beta: 1.0,
    };
    let model = LesionModel::new(
        v,
        mesh,
        phys,
        InletProfile::Womersley(Box::new(w.clone())),
        0.5 * l,
    );
    let solver = LesionSolver::new(
        &model,
        T / steps as f64,
        NewtonParams::default(),
        faer::Par::Seq,
    )
    .unwrap();
    (model, solver, w)
}

/// The exact Womersley velocity at time t on every node (pressure left at zero).
fn exact_state(model: &LesionModel, w: &Womersley, t: f64, x: &mut [f64]) {
    for (n, p) in model.mesh.nodes.iter().enumerate() {
        x[2 * n] = 0.0;
        x[2 * n + 1] = w.velocity(p[0], t);
    }
}

/// Womersley (analytic, two harmonics, α ≈ 2.3 and 3.3): over one period with 100 BDF2 steps,
/// ΔP(t) between inlet and outlet matches −∂p/∂z · L within 1 % of its peak, and the axial
/// velocity profile at mid-length within 1 % of the peak velocity. The run starts from the
/// exact velocity at t = 0 and t = −dt so that BDF2 is used from the first step.
#[test]
fn womersley_pipe_within_one_percent() {
    let steps = 100;
    let (model, mut solver, w) = setup(steps);
    let dt = T / steps as f64;
    let mut state = model.zero_state(0.0);
    exact_state(&model, &w, 0.0, &mut state.x);
    exact_state(&model, &w, -dt, &mut state.x_prev);
    state.steps = 1;
    let l = model.vessel.length();
    let m = &model.mesh;
    let peak_dp = (0..200)
        .map(|k| (w.pressure_gradient(k as f64 * T / 200.0) * l).abs())
        .fold(0.0, f64::max);
    let peak_u = (0..200)
        .map(|k| w.velocity(0.0, k as f64 * T / 200.0).abs())
        .fold(0.0, f64::max);
    let (mut e_dp, mut e_u): (f64, f64) = (0.0, 0.0);
    let mut iterations = 0;
    for k in 1..=steps {
        let t = k as f64 * dt;
        let rep = solver.step(&model, &mut state, w.flow(t), 0.0).unwrap();
        iterations += rep.stats.iterations;
        let exact = w.pressure_gradient(t) * l;
        e_dp = e_dp.max((rep.outputs.dp - exact).abs() / peak_dp);
        for j in 0..=2 * m.nr {
            let n = m.node(m.nz, j);
            e_u = e_u.max((state.x[2 * n + 1] - w.velocity(m.nodes[n][0], t)).abs() / peak_u);
        }
    }
    eprintln!("Womersley: dp error {:.3} % of peak, velocity error {:.3} % of peak, {iterations} Newton iterations in {steps} steps", 100.0 * e_dp, 100.0 * e_u);
    assert!(e_dp < 0.01, "dp error {e_dp}");
    assert!(e_u < 0.01, "velocity error {e_u}");
}

/// Checkpoint/restore (the implicit-coupling contract): restoring a cloned state and repeating
/// a step with the same inputs reproduces ΔP to 1e-9 (the solver may reuse another LU, so not
/// bit for bit), a different Q gives a different
/// ΔP, and ∂ΔP/∂Q from the sensitivity solve agrees with a finite difference of two restored
/// steps (independent check) within 2 %.
#[test]
fn checkpoint_restore_and_derivative() {
    let (model, mut solver, w) = setup(50);
    let dt = T / 50.0;
    let mut state = model.zero_state(0.0);
    exact_state(&model, &w, 0.0, &mut state.x);
    exact_state(&model, &w, -dt, &mut state.x_prev);
    state.steps = 1;
    for k in 1..=3 {
        solver
            .step(&model, &mut state, w.flow(k as f64 * dt), 0.0)
            .unwrap();
    }
    let checkpoint = state.clone();
    let q = w.flow(4.0 * dt);
    let a = solver.step(&model, &mut state, q, 0.0).unwrap();
    let after_a = state.clone();
    state.clone_from(&checkpoint);
    let b = solver.step(&model, &mut state, q, 0.0).unwrap();
    assert_eq!(state.t, after_a.t);
    assert!(
        (a.outputs.dp - b.outputs.dp).abs() <= 1e-9 * a.outputs.dp.abs(),
        "{} {}",
        a.outputs.dp,
        b.outputs.dp
    );
    let h = 1e-3 * q;
    state.clone_from(&checkpoint);
    let p = solver.step(&model, &mut state, q + h, 0.0).unwrap();
    state.clone_from(&checkpoint);
    let mneg = solver.step(&model, &mut state, q - h, 0.0).unwrap();
    let fd = (p.outputs.dp - mneg.outputs.dp) / (2.0 * h);
    assert!(
        (fd - a.ddp_dq).abs() < 0.02 * fd.abs(),
        "fd {fd} vs {}",
        a.ddp_dq
    );
    assert!((p.outputs.dp - a.outputs.dp).abs() > 0.0);
    let msg = a.to_response(4, 0);
    assert_eq!(msg.dp_pa, a.outputs.dp);
    assert_eq!(msg.ddp_dq_pa_s_m3, a.ddp_dq);
    assert!(msg.residual <= NewtonParams::default().step_tol);
}
