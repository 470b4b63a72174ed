//! The cell equations of the box scheme and their elimination along a vessel.
//!
//! Each cell [x_i, x_{i+1}] carries the two conservative equations (see the `implicit` module) centred in
//! space and θ-weighted in time; at the Newton iterate a cell gives a scaled residual and the
//! Jacobian blocks of its two points (`cell`). Along a vessel, from its far end to its near end,
//! each cell eliminates its far point (`eliminate`): the relation at the far point becomes one
//! at the near point, and the cell keeps the affine map δU_far = P δU_near + p for the way back.
//! Stages for one vessel and Newton iteration:
//! 1. F, S and their derivatives at every point (`BoxScheme::eval_points`);
//! 2. the sweep far → near (`BoxScheme::sweep`);
//! 3. once the near end's update is known, the maps near → far (`BoxScheme::back_substitute`).
//!
//! The old-time part of the equations is evaluated once per step (`BoxScheme::old_time_terms`).

use super::BoxScheme;
use crate::network1d::grid::VesselGrid;
use crate::network1d::state::State;

/// F, S and the derivatives ∂F/∂A, ∂F/∂Q, ∂S/∂A, ∂S/∂Q at one point with flux coefficients
/// `b3`, `c1`, `c2` and friction `kr` ([`crate::network1d::grid::FluxCoefficients`]).
#[inline(always)]
pub(super) fn point_terms(a: f64, q: f64, b3: f64, c1: f64, c2: f64, kr: f64) -> [f64; 6] {
    let sa = a.sqrt();
    let inv = 1.0 / a;
    let u = q * inv;
    [
        q * u + b3 * a * sa,
        -kr * u + a * (c1 * sa + c2),
        -u * u + 1.5 * b3 * sa,
        2.0 * u,
        kr * u * inv + 1.5 * c1 * sa + c2,
        -kr * inv,
    ]
}

/// F and S alone at one point: the same operations as the first two entries of [`point_terms`]
/// (bit for bit), without the derivatives.
#[inline(always)]
fn flux_and_source(a: f64, q: f64, b3: f64, c1: f64, c2: f64, kr: f64) -> (f64, f64) {
    let sa = a.sqrt();
    let inv = 1.0 / a;
    let u = q * inv;
    (q * u + b3 * a * sa, -kr * u + a * (c1 * sa + c2))
}

/// A power of two within a factor 2 of 1/x for a positive normal x, without a division (on
/// the sweep's critical path a division would cost more than the rest of a cell); NaN stays NaN
/// (the scale is then tiny, not zero).
#[inline(always)]
fn pow2_recip(x: f64) -> f64 {
    let e = (x.to_bits() >> 52) & 0x7ff;
    f64::from_bits(2046u64.saturating_sub(e).max(1) << 52)
}

/// Normalises a relation [r_a, r_q, γ] to |r_a| + |r_q| = 1.
#[inline]
pub(super) fn normalised(r: [f64; 3]) -> [f64; 3] {
    let s = 1.0 / (r[0].abs() + r[1].abs());
    [r[0] * s, r[1] * s, r[2] * s]
}

/// Per-vessel constants of the cell equations (see [`cell`]).
struct CellConstants {
    /// 2Δtθ/Δx.
    k2: f64,
    /// Δtθ.
    m2: f64,
    /// k2 · s_Q/s_A.
    kappa: f64,
    inv_sa: f64,
    inv_sq: f64,
    /// s_A/s_Q.
    ca: f64,
}

/// One vessel's point arrays at the iterate.
struct PointSlices<'a> {
    a: &'a [f64],
    q: &'a [f64],
    f: &'a [f64],
    s: &'a [f64],
    fa: &'a [f64],
    fq: &'a [f64],
    sa: &'a [f64],
    sq: &'a [f64],
    old_a: &'a [f64],
    old_q: &'a [f64],
}

/// Scaled residual of cell `e` (points e, e + 1) and the scaled Jacobian blocks of its left and
/// right point, each as [∂R_A/∂Â, ∂R_A/∂Q̂, ∂R_Q/∂Â, ∂R_Q/∂Q̂].
#[inline(always)]
fn cell(p: &PointSlices<'_>, c: &CellConstants, e: usize) -> ([f64; 2], [f64; 4], [f64; 4]) {
    let (l, r) = (e, e + 1);
    let res_a = ((p.a[l] + p.a[r]) + c.k2 * (p.q[r] - p.q[l]) + p.old_a[e]) * c.inv_sa;
    let res_q = ((p.q[l] + p.q[r]) + c.k2 * (p.f[r] - p.f[l]) - c.m2 * (p.s[l] + p.s[r])
        + p.old_q[e])
        * c.inv_sq;
    let jl = [
        1.0,
        -c.kappa,
        (-c.k2 * p.fa[l] - c.m2 * p.sa[l]) * c.ca,
        1.0 - c.k2 * p.fq[l] - c.m2 * p.sq[l],
    ];
    let jr = [
        1.0,
        c.kappa,
        (c.k2 * p.fa[r] - c.m2 * p.sa[r]) * c.ca,
        1.0 + c.k2 * p.fq[r] - c.m2 * p.sq[r],
    ];
    ([res_a, res_q], jl, jr)
}

/// Eliminates a cell's far point: from the cell's Jacobian blocks at its near point `jn` and far
/// point `jf`, its residual and the far point's relation `rel` [r_a, r_q, γ], returns the near
/// point's relation (rescaled to order one if `rescale`) and writes the map δU_far = P δU_near + p into `map`.
///
/// G = [jf; rel] (3×2) acts on δU_far, H = [jn; 0] on δU_near, b = [−res; γ]. The cross product
/// w of G's columns is its left null vector, so wᵀH δU_near = wᵀb is the near relation. The map
/// uses the far relation and the cell row with the larger minor: the relation carries what
/// comes from beyond the far end (the cell rows alone would shoot from the near end, amplifying
/// errors from cell to cell).
#[inline(always)]
fn eliminate(
    jn: [f64; 4],
    jf: [f64; 4],
    res: [f64; 2],
    rel: [f64; 3],
    map: &mut [f64; 6],
    rescale: bool,
) -> [f64; 3] {
    let g0 = [jf[0], jf[2], rel[0]];
    let g1 = [jf[1], jf[3], rel[1]];
    let b = [-res[0], -res[1], rel[2]];
    let w0 = g0[1] * g1[2] - g0[2] * g1[1];
    let w1 = g0[2] * g1[0] - g0[0] * g1[2];
    let w2 = g0[0] * g1[1] - g0[1] * g1[0];
    let near = [
        w0 * jn[0] + w1 * jn[2],
        w0 * jn[1] + w1 * jn[3],
        w0 * b[0] + w1 * b[1] + w2 * b[2],
    ];
    // rows (cell row k, relation): G' = [g0[k] g1[k]; rel0 rel1], H' = [jn row k; 0]
    let (ga0, ga1, ha0, ha1, ba) = if w0.abs() >= w1.abs() {
        (g0[1], g1[1], jn[2], jn[3], b[1])
    } else {
        (g0[0], g1[0], jn[0], jn[1], b[0])
    };
    let (gb0, gb1, bb) = (rel[0], rel[1], rel[2]);
    let inv = 1.0 / (ga0 * gb1 - ga1 * gb0);
    // G'^{-1} = [gb1, −ga1; −gb0, ga0] / det; P = −G'^{-1} H' (H' second row 0), p = G'^{-1} b'
    let (i00, i01, i10, i11) = (gb1 * inv, -ga1 * inv, -gb0 * inv, ga0 * inv);
    *map = [
        -i00 * ha0,
        -i00 * ha1,
        -i10 * ha0,
        -i10 * ha1,
        i00 * ba + i01 * bb,
        i10 * ba + i11 * bb,
    ];
    if !rescale {
        return near;
    }
    let sn = pow2_recip(near[0].abs() + near[1].abs());
    [near[0] * sn, near[1] * sn, near[2] * sn]
}

impl BoxScheme {
    /// F, S and derivatives at every point of vessel `g` in state `(a, q)` into the point arrays.
    pub(super) fn eval_points(&mut self, g: &VesselGrid, a: &[f64], q: &[f64]) {
        let r = g.offset..g.offset + g.n;
        let (a, q) = (&a[r.clone()], &q[r.clone()]);
        let (b3, c1, c2) = (&g.coef.b3[..g.n], &g.coef.c1[..g.n], &g.coef.c2[..g.n]);
        let f = &mut self.f[r.clone()];
        let s = &mut self.s[r.clone()];
        let fa = &mut self.f_a[r.clone()];
        let fq = &mut self.f_q[r.clone()];
        let sa = &mut self.s_a[r.clone()];
        let sq = &mut self.s_q[r];
        for i in 0..a.len() {
            let t = point_terms(a[i], q[i], b3[i], c1[i], c2[i], g.kr);
            f[i] = t[0];
            s[i] = t[1];
            fa[i] = t[2];
            fq[i] = t[3];
            sa[i] = t[4];
            sq[i] = t[5];
        }
    }

    /// The old-time part of vessel `g`'s cell equations (×2Δt) in state `st` at the start of a
    /// step of `dt` [s] with time weight `theta`, into `old_a`, `old_q` (F and S of the old
    /// state go through the point arrays `f`, `s`; their derivatives are not needed).
    pub(super) fn old_time_terms(&mut self, g: &VesselGrid, st: &State, dt: f64, theta: f64) {
        let r = g.offset..g.offset + g.n;
        {
            let (a, q) = (&st.a[r.clone()], &st.q[r.clone()]);
            let (b3, c1, c2) = (&g.coef.b3[..g.n], &g.coef.c1[..g.n], &g.coef.c2[..g.n]);
            let (f, s) = (&mut self.f[r.clone()], &mut self.s[r.clone()]);
            for i in 0..a.len() {
                (f[i], s[i]) = flux_and_source(a[i], q[i], b3[i], c1[i], c2[i], g.kr);
            }
        }
        let w = 2.0 * dt * (1.0 - theta) / g.profile.dx;
        let ws = dt * (1.0 - theta);
        let w2 = 2.0 * dt;
        let (a, q) = (&st.a[r.clone()], &st.q[r.clone()]);
        let (f, s) = (&self.f[r.clone()], &self.s[r.clone()]);
        let (ra, rq) = (&self.rest_a[r.clone()], &self.rest_q[r.clone()]);
        let (oa, oq) = (&mut self.old_a[r.clone()], &mut self.old_q[r]);
        for i in 0..g.n - 1 {
            oa[i] = -(a[i] + a[i + 1]) + w * (q[i + 1] - q[i]) - w2 * ra[i];
            oq[i] =
                -(q[i] + q[i + 1]) + w * (f[i + 1] - f[i]) - ws * (s[i] + s[i + 1]) - w2 * rq[i];
        }
    }

    /// Cell equations of vessel `v` at the iterate and the sweep from its far (outlet) end to its
    /// near (inlet) end: the far relation `rel_far[v]` becomes `rel_near[v]`, each cell keeping
    /// its map.
    pub(super) fn sweep(&mut self, g: &VesselGrid, v: usize, st: &State, dt: f64, theta: f64) {
        let (sa, sq) = (self.scale_a[v], self.scale_q[v]);
        let dx = g.profile.dx;
        let c = CellConstants {
            k2: 2.0 * dt * theta / dx,
            m2: dt * theta,
            kappa: 2.0 * dt * theta / dx * sq / sa,
            inv_sa: 1.0 / sa,
            inv_sq: 1.0 / sq,
            ca: sa / sq,
        };
        let r = g.offset..g.offset + g.n;
        let p = PointSlices {
            a: &st.a[r.clone()],
            q: &st.q[r.clone()],
            f: &self.f[r.clone()],
            s: &self.s[r.clone()],
            fa: &self.f_a[r.clone()],
            fq: &self.f_q[r.clone()],
            sa: &self.s_a[r.clone()],
            sq: &self.s_q[r.clone()],
            old_a: &self.old_a[r.clone()],
            old_q: &self.old_q[r.clone()],
        };
        let map = &mut self.map[r];
        let cells = g.n - 1;
        let mut rel = self.rel_far[v];
        // (relations are rescaled every fourth cell: a cell changes their size by at most
        // about (1 + κ)², far from overflow in four cells)
        for e in (0..cells).rev() {
            let (res, jl, jr) = cell(&p, &c, e);
            rel = eliminate(jl, jr, res, rel, &mut map[e], e % 4 == 0);
        }
        self.rel_near[v] = normalised(rel);
    }

    /// Along vessel `v` from its near (inlet) end, whose update is known, to its far end: every
    /// point's update (into `da`, `dq`), applied to the state. Returns the largest scaled update,
    /// the sum of all updates (not finite if one is not) and whether an area fell below half its
    /// value.
    pub(super) fn back_substitute(
        &mut self,
        g: &VesselGrid,
        v: usize,
        a: &mut [f64],
        q: &mut [f64],
    ) -> (f64, f64, bool) {
        let (sa, sq) = (self.scale_a[v], self.scale_q[v]);
        let r = g.offset..g.offset + g.n;
        let (a, q) = (&mut a[r.clone()], &mut q[r.clone()]);
        let (da, dq) = (&mut self.da[r.clone()], &mut self.dq[r.clone()]);
        let map = &self.map[r];
        let cells = g.n - 1;
        let mut big: f64 = 0.0;
        let mut sum = 0.0;
        let mut bad = false;
        let mut apply = |i: usize, x: f64, y: f64| {
            let an = a[i] + x * sa;
            bad |= an < 0.5 * a[i];
            a[i] = an;
            q[i] += y * sq;
            big = big.max(x.abs()).max(y.abs());
            sum += x + y;
        };
        let (mut x, mut y) = (da[0], dq[0]);
        apply(0, x, y);
        for e in 0..cells {
            let m = &map[e];
            let (nx, ny) = (m[0] * x + m[1] * y + m[4], m[2] * x + m[3] * y + m[5]);
            (da[e + 1], dq[e + 1]) = (nx, ny);
            apply(e + 1, nx, ny);
            (x, y) = (nx, ny);
        }
        (big, sum, bad)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::network1d::options::SolverOptions;
    use crate::network1d::{builtin, grid};

    /// A tapered, stenosed vessel of 11 points (the proximal LAD of `arterial61`) in a state
    /// away from rest, with its point arrays and old-time terms.
    struct Setup {
        g: VesselGrid,
        a: Vec<f64>,
        q: Vec<f64>,
        old_a: Vec<f64>,
        old_q: Vec<f64>,
        c: CellConstants,
        sa: f64,
        sq: f64,
    }

    fn setup() -> Setup {
        let net = builtin::by_name("arterial61").unwrap();
        let opts = SolverOptions {
            points: Some(11),
            ..Default::default()
        };
        let v = net
            .vessels
            .iter()
            .position(|v| v.stenosis.is_some())
            .expect("a stenosed vessel");
        let mut g = grid::build(&net, &opts).swap_remove(v);
        g.offset = 0;
        let n = g.n;
        let a: Vec<f64> = (0..n)
            .map(|i| g.profile.a0[i] * (1.2 + 0.1 * (i as f64).sin()))
            .collect();
        let q: Vec<f64> = (0..n)
            .map(|i| a[i] * (0.3 + 0.05 * (0.7 * i as f64).cos()))
            .collect();
        let old_a: Vec<f64> = (0..n).map(|i| -2.0 * a[i] * 0.99).collect();
        let old_q: Vec<f64> = (0..n).map(|i| -2.0 * q[i] * 1.01).collect();
        let (sa, sq) = (g.profile.a0[0], g.profile.a0[0] * g.c_ref[0]);
        let (dt, theta) = (2e-3, 0.5);
        let dx = g.profile.dx;
        let c = CellConstants {
            k2: 2.0 * dt * theta / dx,
            m2: dt * theta,
            kappa: 2.0 * dt * theta / dx * sq / sa,
            inv_sa: 1.0 / sa,
            inv_sq: 1.0 / sq,
            ca: sa / sq,
        };
        Setup {
            g,
            a,
            q,
            old_a,
            old_q,
            c,
            sa,
            sq,
        }
    }

    /// Residual and Jacobian blocks of cell `e` in state (a, q).
    fn cell_at(s: &Setup, a: &[f64], q: &[f64], e: usize) -> ([f64; 2], [f64; 4], [f64; 4]) {
        let g = &s.g;
        let t: Vec<[f64; 6]> = (0..g.n)
            .map(|i| point_terms(a[i], q[i], g.coef.b3[i], g.coef.c1[i], g.coef.c2[i], g.kr))
            .collect();
        let col = |k: usize| t.iter().map(|x| x[k]).collect::<Vec<f64>>();
        let (f, src, fa, fq, sa, sq) = (col(0), col(1), col(2), col(3), col(4), col(5));
        let p = PointSlices {
            a,
            q,
            f: &f,
            s: &src,
            fa: &fa,
            fq: &fq,
            sa: &sa,
            sq: &sq,
            old_a: &s.old_a,
            old_q: &s.old_q,
        };
        cell(&p, &s.c, e)
    }

    /// The cell's Jacobian blocks against central finite differences of its residual in the
    /// scaled unknowns (Â = A/s_A, Q̂ = Q/s_Q), at every cell of a tapered, stenosed vessel.
    #[test]
    fn cell_jacobian_matches_finite_differences() {
        let s = setup();
        let h = 1e-6;
        for e in 0..s.g.n - 1 {
            let (_, jl, jr) = cell_at(&s, &s.a, &s.q, e);
            for (point, jac) in [(e, jl), (e + 1, jr)] {
                for (unknown, scale) in [(0, s.sa), (1, s.sq)] {
                    let (mut ap, mut qp, mut am, mut qm) =
                        (s.a.clone(), s.q.clone(), s.a.clone(), s.q.clone());
                    if unknown == 0 {
                        ap[point] += h * scale;
                        am[point] -= h * scale;
                    } else {
                        qp[point] += h * scale;
                        qm[point] -= h * scale;
                    }
                    let (rp, _, _) = cell_at(&s, &ap, &qp, e);
                    let (rm, _, _) = cell_at(&s, &am, &qm, e);
                    for row in 0..2 {
                        let fd = (rp[row] - rm[row]) / (2.0 * h);
                        let exact = jac[2 * row + unknown];
                        assert!(
                            (fd - exact).abs() <= 1e-6 * exact.abs().max(1.0),
                            "cell {e} point {point} row {row} unknown {unknown}: {exact} vs {fd}"
                        );
                    }
                }
            }
        }
    }

    /// Eliminating a cell's far point against direct substitution: any δU_near on the returned
    /// near relation, with δU_far from the returned map, satisfies both cell equations and the
    /// far relation (with and without rescaling).
    #[test]
    fn elimination_solves_the_cell_and_the_far_relation() {
        let s = setup();
        for e in 0..s.g.n - 1 {
            let (res, jn, jf) = cell_at(&s, &s.a, &s.q, e);
            let rel = normalised([0.4 + 0.1 * e as f64, -0.6, 0.02]);
            for rescale in [false, true] {
                let mut map = [0.0; 6];
                let near = eliminate(jn, jf, res, rel, &mut map, rescale);
                for x in [-0.3, 0.0, 0.7] {
                    let y = (near[2] - near[0] * x) / near[1];
                    let xf = map[0] * x + map[1] * y + map[4];
                    let yf = map[2] * x + map[3] * y + map[5];
                    for row in 0..2 {
                        let terms = [
                            jn[2 * row] * x,
                            jn[2 * row + 1] * y,
                            jf[2 * row] * xf,
                            jf[2 * row + 1] * yf,
                            res[row],
                        ];
                        let size: f64 = terms.iter().map(|t| t.abs()).sum();
                        let sum: f64 = terms.iter().sum();
                        assert!(sum.abs() < 1e-12 * size, "cell {e} row {row}: {sum}");
                    }
                    let terms = [rel[0] * xf, rel[1] * yf, -rel[2]];
                    let size: f64 = terms.iter().map(|t| t.abs()).sum();
                    assert!(terms.iter().sum::<f64>().abs() < 1e-12 * size, "cell {e}");
                }
            }
        }
    }

    /// `pow2_recip` against its definition: a power of two p with 1 ≤ x·p < 2 for positive
    /// normal x; NaN times it stays NaN.
    #[test]
    fn pow2_recip_is_a_power_of_two_near_the_reciprocal() {
        for x in [1.0, 1.5, 3.0, 1e-300, 7.3e12, f64::MIN_POSITIVE, 0.999_999] {
            let p = pow2_recip(x);
            assert_eq!(
                p.to_bits() & ((1 << 52) - 1),
                0,
                "{x}: {p} not a power of two"
            );
            assert!((1.0..2.0).contains(&(x * p)), "{x}: x·p = {}", x * p);
        }
        assert!((f64::NAN * pow2_recip(f64::NAN)).is_nan());
    }

    /// F and S of the old-time part are bit for bit those of the full point evaluation.
    #[test]
    fn flux_and_source_are_the_point_terms() {
        let s = setup();
        let g = &s.g;
        for i in 0..g.n {
            let args = (
                s.a[i],
                s.q[i],
                g.coef.b3[i],
                g.coef.c1[i],
                g.coef.c2[i],
                g.kr,
            );
            let t = point_terms(args.0, args.1, args.2, args.3, args.4, args.5);
            let (f, src) = flux_and_source(args.0, args.1, args.2, args.3, args.4, args.5);
            assert_eq!(
                (f.to_bits(), src.to_bits()),
                (t[0].to_bits(), t[1].to_bits())
            );
        }
    }
}
