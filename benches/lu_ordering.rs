//! Fill and cost of the sparse LU of the 2D lesion Jacobian under several column orderings
//! (`cargo bench --bench lu_ordering`): for each case the steady flow is solved, its Jacobian
//! is factorised under each ordering, and the bench prints the symbolic time, the fill (the
//! storage of L that the symbolic factorisation reserves), the numeric factorisation time
//! (best of 3), the solve time (best of 10) and the relative residual of a solve.
//!
//! Orderings: COLAMD (faer's own), AMD on A + Aᵀ (up to 30 000 dofs), axial (the dofs sorted by z, then r: a
//! banded matrix) and nested dissection along the axis (the dofs of `sep` node lines around
//! the middle vertex line last, recursively, down to blocks of 8 lines).
//!
//! Environment: `LU_CASES` (comma list of 1, 2, 3; default all): 1 the steady coronary lesion
//! (50 % area, Carreau–Yasuda, graded default mesh), 2 the irregular 70 % diameter lesion
//! (Newtonian, 50 D downstream), 3 the coronary lesion on the uniform level 0 mesh.

use hemocosim::stenosis2d::lu::{Ordering, SparseLu};
use hemocosim::stenosis2d::*;
use std::path::Path;
use std::time::Instant;

/// The axial node line (P2 index along z) of every dof.
fn dof_lines(model: &LesionModel) -> Vec<(usize, f64)> {
    let mesh = &model.mesh;
    let per_line = 2 * mesh.nr + 1;
    let n_nodes = mesh.nodes.len();
    let mut out = vec![(0, 0.0); model.dofs()];
    for (i, node) in mesh.nodes.iter().enumerate() {
        out[2 * i] = (i / per_line, node[0]);
        out[2 * i + 1] = (i / per_line, node[0]);
        let v = mesh.vertex_index[i];
        if v != usize::MAX {
            out[2 * n_nodes + v] = (i / per_line, node[0]);
        }
    }
    out
}

fn axial(lines: &[(usize, f64)]) -> Vec<usize> {
    let mut p: Vec<usize> = (0..lines.len()).collect();
    p.sort_by(|&a, &b| {
        lines[a]
            .0
            .cmp(&lines[b].0)
            .then(lines[a].1.total_cmp(&lines[b].1))
    });
    p
}

/// Nested dissection by axial lines: `lo..hi` (line indices), separator `sep` lines wide
/// centred on a vertex (even) line.
fn dissect(lo: usize, hi: usize, sep: usize, out: &mut Vec<usize>) {
    if hi - lo <= 8 + sep {
        out.extend(lo..hi);
        return;
    }
    let mut mid = (lo + hi) / 2;
    mid -= mid % 2;
    let s0 = mid - sep / 2;
    let s1 = s0 + sep;
    dissect(lo, s0, sep, out);
    dissect(s1, hi, sep, out);
    out.extend(s0..s1);
}

fn nested(lines: &[(usize, f64)], sep: usize) -> Vec<usize> {
    let n_lines = lines.iter().map(|l| l.0).max().unwrap_or(0) + 1;
    let mut order = Vec::new();
    dissect(0, n_lines, sep, &mut order);
    let mut rank = vec![0; n_lines];
    for (k, &l) in order.iter().enumerate() {
        rank[l] = k;
    }
    let mut p: Vec<usize> = (0..lines.len()).collect();
    p.sort_by(|&a, &b| {
        rank[lines[a].0]
            .cmp(&rank[lines[b].0])
            .then(lines[a].1.total_cmp(&lines[b].1))
    });
    p
}

fn measure(name: &str, model: &LesionModel, jac: &[f64], ordering: &Ordering) {
    let pat = &model.asm.pattern;
    let t0 = Instant::now();
    let mut lu = match SparseLu::new(&pat.col_ptr, &pat.row_idx, ordering, faer::Par::Seq) {
        Ok(lu) => lu,
        Err(e) => {
            println!("  {name:<22} failed: {e}");
            return;
        }
    };
    let t_sym = t0.elapsed().as_secs_f64();
    let mut t_fac = f64::INFINITY;
    for _ in 0..3 {
        let t0 = Instant::now();
        if let Err(e) = lu.factor(jac) {
            println!("  {name:<22} failed: {e}");
            return;
        }
        t_fac = t_fac.min(t0.elapsed().as_secs_f64());
    }
    let n = pat.n;
    let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
    let mut b = vec![0.0; n];
    for (c, xc) in x.iter().enumerate() {
        for k in pat.col_ptr[c]..pat.col_ptr[c + 1] {
            b[pat.row_idx[k]] += jac[k] * xc;
        }
    }
    let mut t_sol = f64::INFINITY;
    let mut y = b.clone();
    for _ in 0..10 {
        y.copy_from_slice(&b);
        let t0 = Instant::now();
        lu.solve_in_place(&mut y);
        t_sol = t_sol.min(t0.elapsed().as_secs_f64());
    }
    let err = y
        .iter()
        .zip(&x)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    println!(
        "  {name:<22} symbolic {t_sym:6.3} s  fill(L) {:6.2} M ({:5.1}× nnz A)  factor {t_fac:6.3} s  solve {:6.2} ms  max error {err:.1e}",
        lu.fill_bound() as f64 / 1e6,
        lu.fill_bound() as f64 / pat.nnz() as f64,
        t_sol * 1e3
    );
}

fn case(title: &str, text: &str) {
    let case = CaseFile::parse(text)
        .unwrap()
        .validate(Path::new("."))
        .unwrap();
    let model = case.spec.model(&case.spec.mesh).unwrap();
    let mut solver = LesionSolver::new(&model, 0.0, case.spec.newton, faer::Par::Seq).unwrap();
    solver.solve_steady(&model, 2e-6, 0.0, 0.0).unwrap();
    let jac = solver.jacobian().to_vec();
    println!(
        "{title}\n  dofs {}  nnz {}  axial lines {}  radial cells {}",
        model.dofs(),
        model.asm.pattern.nnz(),
        model.mesh.nodes.len() / (2 * model.mesh.nr + 1),
        model.mesh.nr
    );
    let lines = dof_lines(&model);
    measure("COLAMD (faer)", &model, &jac, &Ordering::Colamd);
    if model.dofs() <= 30_000 {
        measure("AMD (A + Aᵀ)", &model, &jac, &Ordering::Amd);
    } else {
        // its fill is 10× COLAMD's at 24k dofs; at 48k it exhausts the memory of a 2-core CI
        // machine
        println!("  AMD (A + Aᵀ)           skipped above 30 000 dofs");
    }
    measure(
        "axial (banded)",
        &model,
        &jac,
        &Ordering::Given(axial(&lines)),
    );
    for sep in [1, 3, 5] {
        measure(
            &format!("nested, separator {sep}"),
            &model,
            &jac,
            &Ordering::Given(nested(&lines, sep)),
        );
    }
}

fn main() {
    let cases: String = std::env::var("LU_CASES").unwrap_or_else(|_| "1,2,3".into());
    if cases.contains('1') {
        case(
            "1. steady coronary lesion, 50 % area, Carreau-Yasuda, 2 ml/s (graded default)",
            "[lesion]\nseverity = 0.5\nseverity_kind = \"area\"\n[blood]\nrheology = \"carreau-yasuda\"\n[flow]\nflow_ml_s = 2.0\n",
        );
    }
    if cases.contains('2') {
        case(
            "2. steady irregular 70 % diameter, Newtonian, 2 ml/s, 50 D downstream (graded default)",
            "[vessel]\ndownstream_d = 50.0\n[lesion]\nseverity = 0.7\nseverity_kind = \"diameter\"\nshape = \"irregular\"\n[flow]\nflow_ml_s = 2.0\n",
        );
    }
    if cases.contains('3') {
        case(
            "3. steady coronary lesion, uniform level 0",
            "[lesion]\nseverity = 0.5\nseverity_kind = \"area\"\n[blood]\nrheology = \"carreau-yasuda\"\n[flow]\nflow_ml_s = 2.0\n[mesh]\nlevel = 0\n",
        );
    }
}
