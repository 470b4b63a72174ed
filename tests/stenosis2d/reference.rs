//! Comparison with the steady scikit-fem reference (tests/data/stenosis2d/skfem, an independent
//! Taylor–Hood Newton solver): Varghese cosine stenosis, Re 500, nondimensional D = U = ρ = 1,
//! μ = 1/Re, domain −3 D … 20 D around the lesion centre. Tolerances from the issue:
//! reattachment within 5 %, inlet–outlet Δp within 2 %, peak centreline velocity within 2 %.
//!
//! The default suite runs the 75 % case on mesh level 1 (10 cells/D, 12 radial), which already
//! meets the strict tolerances. The full set (40/50/70/75 % on level 1, and all four on level 2
//! = the reference's own n20_24 mesh) is `#[ignore]`d:
//! `cargo test --release --test stenosis2d -- --ignored reference::`.

use crate::common::data;
use hemocosim::stenosis2d::assembly::Physics;
use hemocosim::stenosis2d::*;
use std::f64::consts::PI;

struct Reference {
    separation: f64,
    reattachment: f64,
    u_max: f64,
    dp: f64,
}

fn reference(case: &str) -> Reference {
    let text = std::fs::read_to_string(data("stenosis2d/skfem/summary.json")).unwrap();
    let all: serde_json::Value = serde_json::from_str(&text).unwrap();
    let c = all
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["case"] == case)
        .unwrap();
    let f = |k: &str| c[k].as_f64().unwrap();
    Reference {
        separation: f("separation_x"),
        reattachment: f("reattachment_x"),
        u_max: f("max_centerline_u_over_U"),
        dp: f("p_inlet_minus_p_outlet_over_rhoU2"),
    }
}

fn compare(case: &str, s0: f64, level: u32) {
    let re = 500.0;
    let v = Vessel {
        radius: 0.5,
        outlet_radius: 0.5,
        upstream: 2.0,
        lesion_length: 2.0,
        downstream: 19.0,
        severity: 1.0 - (1.0 - 2.0 * s0) * (1.0 - 2.0 * s0),
        severity_kind: SeverityKind::Area,
        shape: LesionShape::Cosine,
    };
    let mesh = Mesh::build(&v, &MeshSpec::level(level)).unwrap();
    let phys = Physics {
        density: 1.0,
        rheology: Rheology::Newtonian { mu: 1.0 / re },
        backflow_beta: 1.0,
    };
    let model = LesionModel::new(v, mesh, phys, InletProfile::Parabolic, 13.0);
    let mut solver =
        LesionSolver::new(&model, 0.0, NewtonParams::default(), faer::Par::Seq).unwrap();
    let (state, _) = solver.solve_steady(&model, PI * 0.25, 0.0, 0.0).unwrap();
    let out = model.outputs(&state.x);
    let (sep, reat) = model.separation(&state.x);
    let zc = 3.0;
    let r = reference(case);
    let reat = reat.expect("a reattachment point") - zc;
    let e_reat = (reat - r.reattachment).abs() / r.reattachment;
    let e_dp = (out.dp - r.dp).abs() / r.dp;
    let e_u = (out.u_axis_max - r.u_max).abs() / r.u_max;
    eprintln!(
        "{case} level {level} ({} dofs): reattachment {reat:.4} (ref {:.4}, {:.2} %), dp {:.4} (ref {:.4}, {:.2} %), u_max {:.4} (ref {:.4}, {:.2} %), separation {:.4} (ref {:.4})",
        model.dofs(),
        r.reattachment,
        100.0 * e_reat,
        out.dp,
        r.dp,
        100.0 * e_dp,
        out.u_axis_max,
        r.u_max,
        100.0 * e_u,
        sep.unwrap_or(f64::NAN) - zc,
        r.separation
    );
    assert!(e_reat < 0.05, "reattachment {reat} vs {}", r.reattachment);
    assert!(e_dp < 0.02, "dp {} vs {}", out.dp, r.dp);
    assert!(e_u < 0.02, "u_max {} vs {}", out.u_axis_max, r.u_max);
}

/// Varghese 75 % area, Re 500, level 1 (default suite).
#[test]
fn varghese_75_re500_level1() {
    compare("Re500_n20_24", 0.25, 1);
}

/// 70/50/40 % area, Re 500, level 1.
/// Slow (~30 s): `cargo test --release --test stenosis2d -- --ignored reference::`.
#[test]
#[ignore]
fn varghese_70_50_40_re500_level1() {
    compare("Re500_s0.2261", 0.2261, 1);
    compare("Re500_s0.1464", 0.1464, 1);
    compare("Re500_s0.1127", 0.1127, 1);
}

/// All four severities on level 2, the reference's own mesh layout (n20_24, 58 025 dofs).
/// Slow (minutes): `cargo test --release --test stenosis2d -- --ignored reference::`.
#[test]
#[ignore]
fn varghese_all_re500_level2() {
    compare("Re500_n20_24", 0.25, 2);
    compare("Re500_s0.2261", 0.2261, 2);
    compare("Re500_s0.1464", 0.1464, 2);
    compare("Re500_s0.1127", 0.1127, 2);
}
