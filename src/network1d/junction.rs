//! Junctions: any number of vessel ends meeting at a node, closed by mass conservation
//! `Σ s_k A_k u_k = 0`, continuity of total pressure `p_k + ½ρu_k²` and each end's outgoing
//! characteristic `u_k = W_k − 4 s_k c(A_k)` (s = +1 for a vessel's outlet end, where W1 is
//! known; −1 for an inlet end, where W2 is known). The unknowns are the end areas; the system is
//! solved by Newton with a backtracking line search on stack matrices (nalgebra `SMatrix`), and a
//! failure is an error that names the node, the time and the residual — never a silent divergence.
//!
//! Lumped links ([`super::lumped`]) are closed the same way with two ends and `p_in − p_out = ΔP(Q)`.

use nalgebra::{SMatrix, SVector};

use super::boundary::End;
use super::lumped::PressureDrop;
use super::network::NodeId;
use super::state::JunctionError;
use super::tube::{self, Blood};

/// Iteration statistics of one junction solve.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JunctionStats {
    /// Newton iterations used.
    pub iterations: u32,
    /// Final scaled residual (∞-norm, dimensionless).
    pub residual: f64,
    /// Line-search step reductions taken in total.
    pub backtracks: u32,
}

const TOL: f64 = 1e-12;
/// A scaled residual this small is round-off: accepted when the line search finds no descent.
const ROUND_OFF: f64 = 1e-9;

/// Gaussian elimination with partial pivoting on a stack matrix; `None` if singular.
fn gauss_solve<const N: usize>(
    mut m: SMatrix<f64, N, N>,
    mut b: SVector<f64, N>,
) -> Option<SVector<f64, N>> {
    for col in 0..N {
        let mut piv = col;
        for r in col + 1..N {
            if m[(r, col)].abs() > m[(piv, col)].abs() {
                piv = r;
            }
        }
        if m[(piv, col)].abs().is_nan() || m[(piv, col)].abs() == 0.0 {
            return None;
        }
        if piv != col {
            m.swap_rows(piv, col);
            b.swap_rows(piv, col);
        }
        let d = m[(col, col)];
        for r in col + 1..N {
            let f = m[(r, col)] / d;
            if f != 0.0 {
                for c in col..N {
                    m[(r, c)] -= f * m[(col, c)];
                }
                b[r] -= f * b[col];
            }
        }
    }
    let mut x = SVector::<f64, N>::zeros();
    for r in (0..N).rev() {
        let mut s = b[r];
        for c in r + 1..N {
            s -= m[(r, c)] * x[c];
        }
        x[r] = s / m[(r, r)];
    }
    Some(x)
}
const MAX_IT: u32 = 60;

#[inline]
fn end_state(e: &End, a: f64, rho: f64) -> (f64, f64, f64) {
    let c = tube::wave_speed(a, e.beta, rho);
    let u = e.w - 4.0 * e.sign * c;
    (
        u,
        c,
        e.p_ext + tube::transmural_pressure(a, e.a0, e.beta) + 0.5 * rho * u * u,
    )
}

fn residual<const N: usize>(
    ends: &[End],
    x: &SVector<f64, N>,
    rho: f64,
    qs: f64,
    ps: f64,
) -> Option<SVector<f64, N>> {
    let mut f = SVector::<f64, N>::zeros();
    let mut p0 = 0.0;
    for k in 0..N {
        let a = x[k] * ends[k].a0;
        if a.is_nan() || a <= 0.0 {
            return None;
        }
        let (u, _, p) = end_state(&ends[k], a, rho);
        f[0] += ends[k].sign * a * u / qs;
        if k == 0 {
            p0 = p;
        } else {
            f[k] = (p0 - p) / ps;
        }
    }
    Some(f)
}

/// Scale of the mass equation [m³/s]: the flows at the initial guess (so the tolerance is relative
/// to the actual flows), at least 10⁻³ of the ends' A0·c0 (below that the round-off of
/// u = W ∓ 4c dominates).
fn flow_scale(ends: &[End], rho: f64) -> f64 {
    let mut q = 0.0;
    let mut floor = 0.0;
    for e in ends {
        let c = tube::wave_speed(e.a_guess, e.beta, rho);
        q += (e.a_guess * (e.w - 4.0 * e.sign * c)).abs();
        floor += e.a0 * tube::wave_speed(e.a0, e.beta, rho);
    }
    q.max(1e-3 * floor)
}

/// Jacobian of [`residual`] in the scaled unknowns x_k = A_k / A0_k.
fn jacobian<const N: usize>(
    ends: &[End],
    x: &SVector<f64, N>,
    rho: f64,
    qs: f64,
    ps: f64,
) -> SMatrix<f64, N, N> {
    let mut j = SMatrix::<f64, N, N>::zeros();
    let mut dp0 = 0.0;
    for k in 0..N {
        let e = &ends[k];
        let a = x[k] * e.a0;
        let (u, c, _) = end_state(e, a, rho);
        let du = -e.sign * c / a;
        j[(0, k)] = e.sign * (u + a * du) * e.a0 / qs;
        let dp = (e.beta / (2.0 * a.sqrt()) + rho * u * du) * e.a0 / ps;
        if k == 0 {
            dp0 = dp;
        } else {
            j[(k, 0)] = dp0;
            j[(k, k)] = -dp;
        }
    }
    j
}

/// Damped Newton on `N` scaled unknowns, shared by junctions and links: each full step is halved
/// until the scaled residual (∞-norm) falls by the factor 1 − 1e-4·α, then one polishing step
/// takes the residual to round-off, so mass is conserved to round-off. `eval` returns the
/// residual and its Jacobian, or `None` where the state is not physical.
fn damped_newton<const N: usize>(
    mut x: SVector<f64, N>,
    eval: impl Fn(&SVector<f64, N>) -> Option<(SVector<f64, N>, SMatrix<f64, N, N>)>,
    fail: impl Fn(f64, u32) -> JunctionError,
) -> Result<(SVector<f64, N>, JunctionStats), JunctionError> {
    let (mut f, mut j) = eval(&x).ok_or_else(|| fail(f64::INFINITY, 0))?;
    let mut stats = JunctionStats {
        residual: f.amax(),
        ..Default::default()
    };
    while stats.residual > TOL {
        if stats.iterations >= MAX_IT {
            return Err(fail(stats.residual, stats.iterations));
        }
        stats.iterations += 1;
        let Some(dx) = gauss_solve(j, -f) else {
            return Err(fail(stats.residual, stats.iterations));
        };
        let mut alpha = 1.0;
        loop {
            let trial = x + dx * alpha;
            if let Some((ft, jt)) = eval(&trial) {
                if ft.amax() < (1.0 - 1e-4 * alpha) * stats.residual || ft.amax() <= TOL {
                    x = trial;
                    f = ft;
                    j = jt;
                    stats.residual = f.amax();
                    break;
                }
            }
            alpha *= 0.5;
            stats.backtracks += 1;
            if alpha < 1e-10 {
                if stats.residual < ROUND_OFF {
                    break; // converged to round-off: no descent left
                }
                return Err(fail(stats.residual, stats.iterations));
            }
        }
        if (dx * alpha).amax() < 1e-15 || alpha < 1e-10 {
            break;
        }
    }
    // one polishing Newton step
    if stats.residual > 0.0 {
        if let Some(dx) = gauss_solve(j, -f) {
            if let Some((ft, _)) = eval(&(x + dx)) {
                if ft.amax() <= stats.residual {
                    x += dx;
                    stats.residual = ft.amax();
                }
            }
        }
    }
    Ok((x, stats))
}

fn solve_n<const N: usize>(
    ends: &[End],
    rho: f64,
    node: NodeId,
    t: f64,
    out: &mut [(f64, f64)],
) -> Result<JunctionStats, JunctionError> {
    let qs = flow_scale(ends, rho);
    let ps: f64 = ends
        .iter()
        .map(|e| e.beta * e.a0.sqrt())
        .fold(0.0, f64::max);
    let x = SVector::<f64, N>::from_fn(|k, _| ends[k].a_guess / ends[k].a0);
    let fail = |residual, iterations| JunctionError::NoConvergence {
        node,
        t,
        residual,
        iterations,
    };
    let eval = |x: &SVector<f64, N>| {
        residual::<N>(ends, x, rho, qs, ps).map(|f| (f, jacobian::<N>(ends, x, rho, qs, ps)))
    };
    let (x, stats) = damped_newton(x, eval, fail)?;
    for k in 0..N {
        if !(1e-3..=1e3).contains(&x[k]) {
            return Err(JunctionError::Collapse {
                node,
                t,
                end: k,
                ratio: x[k],
            });
        }
        let a = x[k] * ends[k].a0;
        out[k] = (a, end_state(&ends[k], a, rho).0);
    }
    Ok(stats)
}

/// Solves a junction; writes (A [m²], u [m/s]) of each end into `out` (same order as `ends`).
pub fn solve_junction(
    ends: &[End],
    rho: f64,
    node: NodeId,
    t: f64,
    out: &mut [(f64, f64)],
) -> Result<JunctionStats, JunctionError> {
    match ends.len() {
        1 => solve_n::<1>(ends, rho, node, t, out),
        2 => solve_n::<2>(ends, rho, node, t, out),
        3 => solve_n::<3>(ends, rho, node, t, out),
        4 => solve_n::<4>(ends, rho, node, t, out),
        5 => solve_n::<5>(ends, rho, node, t, out),
        6 => solve_n::<6>(ends, rho, node, t, out),
        7 => solve_n::<7>(ends, rho, node, t, out),
        8 => solve_n::<8>(ends, rho, node, t, out),
        count => Err(JunctionError::TooManyEnds { node, count }),
    }
}

/// Solves a lumped link between the outlet end `up` of one vessel and the inlet end `down` of the
/// next: `Q_up = Q_down`, `p_up − p_down = ΔP(Q) + L_I (Q − q_prev)/dt`. Returns
/// ((A, u) upstream, (A, u) downstream) and the statistics.
#[allow(clippy::too_many_arguments)]
pub fn solve_link(
    up: &End,
    down: &End,
    model: &dyn PressureDrop,
    blood: &Blood,
    q_prev: f64,
    dt: f64,
    node: NodeId,
    t: f64,
) -> Result<([(f64, f64); 2], JunctionStats), JunctionError> {
    let rho = blood.density;
    let ends = [*up, *down];
    let qs = flow_scale(&ends, rho);
    let ps: f64 = ends
        .iter()
        .map(|e| e.beta * e.a0.sqrt())
        .fold(0.0, f64::max);
    let inert = model.inertance(blood);
    let eval = |x: &SVector<f64, 2>| -> Option<(SVector<f64, 2>, SMatrix<f64, 2, 2>)> {
        let mut f = SVector::<f64, 2>::zeros();
        let mut j = SMatrix::<f64, 2, 2>::zeros();
        let mut q = [0.0; 2];
        let mut dq = [0.0; 2];
        let mut p = [0.0; 2];
        let mut dp = [0.0; 2];
        for k in 0..2 {
            let e = &ends[k];
            let a = x[k] * e.a0;
            if a.is_nan() || a <= 0.0 {
                return None;
            }
            let c = tube::wave_speed(a, e.beta, rho);
            let u = e.w - 4.0 * e.sign * c;
            q[k] = a * u;
            dq[k] = (u - e.sign * c) * e.a0;
            p[k] = e.p_ext + tube::transmural_pressure(a, e.a0, e.beta);
            dp[k] = e.beta / (2.0 * a.sqrt()) * e.a0;
        }
        let dq_dt = (q[0] - q_prev) / dt;
        let (drop, ddrop) = model.pressure_drop(q[0], dq_dt, blood);
        let ddrop = ddrop + inert / dt;
        f[0] = (q[0] - q[1]) / qs;
        f[1] = (p[0] - p[1] - drop) / ps;
        j[(0, 0)] = dq[0] / qs;
        j[(0, 1)] = -dq[1] / qs;
        j[(1, 0)] = (dp[0] - ddrop * dq[0]) / ps;
        j[(1, 1)] = -dp[1] / ps;
        Some((f, j))
    };
    let fail = |residual, iterations| JunctionError::NoConvergence {
        node,
        t,
        residual,
        iterations,
    };
    let x = SVector::<f64, 2>::new(up.a_guess / up.a0, down.a_guess / down.a0);
    let (x, stats) = damped_newton(x, eval, fail)?;
    let mut out = [(0.0, 0.0); 2];
    for k in 0..2 {
        if !(1e-3..=1e3).contains(&x[k]) {
            return Err(JunctionError::Collapse {
                node,
                t,
                end: k,
                ratio: x[k],
            });
        }
        let a = x[k] * ends[k].a0;
        out[k] = (
            a,
            ends[k].w - 4.0 * ends[k].sign * tube::wave_speed(a, ends[k].beta, rho),
        );
    }
    Ok((out, stats))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn end(sign: f64, a0: f64, u: f64, a: f64) -> End {
        let beta = tube::beta(4e5, 1e-3, a0);
        let (w1, w2) = tube::characteristics(a, u, beta, 1060.0);
        End {
            w: if sign > 0.0 { w1 } else { w2 },
            sign,
            a0,
            beta,
            p_ext: 0.0,
            a_guess: a0,
        }
    }

    /// Physical invariants: a 1→3 split conserves mass to round-off and equalises total pressure.
    #[test]
    fn split_conserves_mass_and_total_pressure() {
        let rho = 1060.0;
        let ends = [
            end(1.0, 3e-4, 0.4, 3.3e-4),
            end(-1.0, 1e-4, 0.0, 1e-4),
            end(-1.0, 1.2e-4, -0.1, 1.2e-4),
            end(-1.0, 0.5e-4, 0.05, 0.52e-4),
        ];
        let mut out = [(0.0, 0.0); 4];
        let st = solve_junction(&ends, rho, NodeId(3), 0.0, &mut out).unwrap();
        assert!(st.iterations < 20);
        let qin = out[0].0 * out[0].1;
        let mass: f64 = ends
            .iter()
            .zip(&out)
            .map(|(e, (a, u))| e.sign * a * u)
            .sum();
        assert!(mass.abs() < 1e-14 * qin.abs(), "{mass} vs {qin}");
        let ptot = |k: usize| {
            tube::transmural_pressure(out[k].0, ends[k].a0, ends[k].beta)
                + 0.5 * rho * out[k].1.powi(2)
        };
        for k in 1..4 {
            assert!((ptot(k) - ptot(0)).abs() < 1e-8 * ptot(0).abs().max(1.0));
        }
    }

    /// No silent divergence: an end whose outgoing characteristic admits no state with zero net
    /// flow (W1 < 0 at an outlet end: u = W1 − 4c < 0 for every area, so only A → 0 zeroes the
    /// flow) is an error naming the node and the time.
    #[test]
    fn impossible_junction_is_an_error() {
        let mut e = end(1.0, 1e-4, 0.0, 1e-4);
        e.w = -1.0;
        let mut out = [(0.0, 0.0); 1];
        match solve_junction(&[e], 1060.0, NodeId(7), 0.25, &mut out) {
            Err(JunctionError::NoConvergence { node, t, .. })
            | Err(JunctionError::Collapse { node, t, .. }) => {
                assert_eq!(node, NodeId(7));
                assert_eq!(t, 0.25);
            }
            other => panic!("expected an error, got {other:?}"),
        }
        let msg = solve_junction(&[e], 1060.0, NodeId(7), 0.25, &mut out)
            .unwrap_err()
            .to_string();
        assert!(
            msg.contains("node 7") && msg.contains("0.250000 s"),
            "{msg}"
        );
    }

    /// A 2-end junction between identical vessels at rest returns the rest state (trivial solution).
    #[test]
    fn identical_vessels_pass_the_state_through() {
        let (a0, a, u) = (2e-4, 2.2e-4, 0.3);
        let ends = [end(1.0, a0, u, a), end(-1.0, a0, u, a)];
        let mut out = [(0.0, 0.0); 2];
        solve_junction(&ends, 1060.0, NodeId(1), 0.0, &mut out).unwrap();
        for (aa, uu) in out {
            assert!((aa / a - 1.0).abs() < 1e-10 && (uu - u).abs() < 1e-10);
        }
    }
}
