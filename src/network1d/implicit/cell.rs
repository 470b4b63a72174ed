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
