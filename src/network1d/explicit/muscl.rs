//! MUSCL finite volume scheme, the independent cross-check of [`super::lcg`].
//!
//! Cell averages of U = (A, Q) at the interior points (cells of width Δx centred on them), point
//! values at the two ends (set by the boundary conditions); piecewise-linear reconstruction with
//! the monotonised-central (MC) limiter, Rusanov (local Lax–Friedrichs) interface fluxes, and the
//! two-stage strong-stability-preserving Runge–Kutta method (Heun) in time. Second order on
//! smooth solutions; a different discretisation in every stage from LCG, so agreement between
//! the two is evidence for both.
//!
//! Stages of one right-hand side: limited half-slopes once per point; per interface the two
//! reconstructed states, their wave speeds and fluxes; per interior point the flux difference and
//! the source. Loops over slices of the vessel's length with cached coefficients
//! ([`crate::network1d::grid::FluxCoefficients`]): no allocation, no bounds checks.

use super::{flux_and_source, Scheme};
use crate::network1d::grid::VesselGrid;

/// Scratch buffers of the MUSCL scheme.
#[derive(Debug, Clone)]
pub struct Muscl {
    a1: Vec<f64>,
    q1: Vec<f64>,
    da: Vec<f64>,
    dq: Vec<f64>,
    fa: Vec<f64>,
    fq: Vec<f64>,
    ra: Vec<f64>,
    rq: Vec<f64>,
}

#[inline(always)]
fn mc(dl: f64, dr: f64) -> f64 {
    if dl * dr <= 0.0 {
        0.0
    } else {
        let m = (2.0 * dl.abs())
            .min(2.0 * dr.abs())
            .min(0.5 * (dl + dr).abs());
        m * dl.signum()
    }
}

/// Limited half-slopes (slope × Δx/2) of `v` at every point into `d` (one-sided at the ends).
#[inline(always)]
fn half_slopes(v: &[f64], d: &mut [f64]) {
    let n = v.len();
    let d = &mut d[..n];
    d[0] = 0.5 * (v[1] - v[0]);
    d[n - 1] = 0.5 * (v[n - 1] - v[n - 2]);
    let (l, c, r) = (&v[..n - 2], &v[1..n - 1], &v[2..]);
    let di = &mut d[1..n - 1];
    for i in 0..n - 2 {
        di[i] = 0.5 * mc(c[i] - l[i], r[i] - c[i]);
    }
}

impl Muscl {
    /// Scratch for vessels of up to `max_points` points.
    pub fn new(max_points: usize) -> Self {
        let z = vec![0.0; max_points];
        Muscl {
            a1: z.clone(),
            q1: z.clone(),
            da: z.clone(),
            dq: z.clone(),
            fa: z.clone(),
            fq: z.clone(),
            ra: z.clone(),
            rq: z,
        }
    }

    /// Right-hand side −∂F/∂x + S at the interior points of state (a, q) into (ra, rq).
    fn rhs(&mut self, g: &VesselGrid, a: &[f64], q: &[f64]) {
        let n = g.n;
        let m = n - 1;
        let (a, q) = (&a[..n], &q[..n]);
        half_slopes(a, &mut self.da);
        half_slopes(q, &mut self.dq);
        let (da, dq) = (&self.da[..n], &self.dq[..n]);
        let (b3, bc) = (&g.coef_mid.b3[..m], &g.coef_mid.bc[..m]);
        let (fa, fq) = (&mut self.fa[..m], &mut self.fq[..m]);
        let (a_l, a_r, q_l, q_r) = (&a[..m], &a[1..], &q[..m], &q[1..]);
        let (da_l, da_r, dq_l, dq_r) = (&da[..m], &da[1..], &dq[..m], &dq[1..]);
        for e in 0..m {
            let al = a_l[e] + da_l[e];
            let ql = q_l[e] + dq_l[e];
            let ar = a_r[e] - da_r[e];
            let qr = q_r[e] - dq_r[e];
            let (sal, sar) = (al.sqrt(), ar.sqrt());
            let (ial, iar) = (1.0 / al, 1.0 / ar);
            let sl = (ql * ial).abs() + (bc[e] * sal).sqrt();
            let sr = (qr * iar).abs() + (bc[e] * sar).sqrt();
            let s = sl.max(sr);
            fa[e] = 0.5 * (ql + qr) - 0.5 * s * (ar - al);
            let fl = ql * ql * ial + b3[e] * al * sal;
            let fr = qr * qr * iar + b3[e] * ar * sar;
            fq[e] = 0.5 * (fl + fr) - 0.5 * s * (qr - ql);
        }
        let k = n - 2;
        let inv_dx = 1.0 / g.profile.dx;
        let (b3, c1, c2) = (
            &g.coef.b3[1..n - 1],
            &g.coef.c1[1..n - 1],
            &g.coef.c2[1..n - 1],
        );
        let (ai, qi) = (&a[1..n - 1], &q[1..n - 1]);
        let (fal, far, fql, fqr) = (&fa[..k], &fa[1..], &fq[..k], &fq[1..]);
        let (ra, rq) = (&mut self.ra[1..n - 1], &mut self.rq[1..n - 1]);
        for i in 0..k {
            let (_, s) = flux_and_source(ai[i], qi[i], b3[i], c1[i], c2[i], g.kr);
            ra[i] = -(far[i] - fal[i]) * inv_dx;
            rq[i] = -(fqr[i] - fql[i]) * inv_dx + s;
        }
    }
}

impl Scheme for Muscl {
    fn advance_interior(
        &mut self,
        g: &VesselGrid,
        _rho: f64,
        a0: &[f64],
        q0: &[f64],
        a: &mut [f64],
        q: &mut [f64],
        dt: f64,
    ) {
        let n = g.n;
        let (a0, q0) = (&a0[..n], &q0[..n]);
        self.rhs(g, a0, q0);
        let (mut a1, mut q1) = (std::mem::take(&mut self.a1), std::mem::take(&mut self.q1));
        {
            let (a1, q1) = (&mut a1[..n], &mut q1[..n]);
            a1[0] = a0[0];
            q1[0] = q0[0];
            a1[n - 1] = a0[n - 1];
            q1[n - 1] = q0[n - 1];
            let (ra, rq) = (&self.ra[..n], &self.rq[..n]);
            for i in 1..n - 1 {
                a1[i] = a0[i] + dt * ra[i];
                q1[i] = q0[i] + dt * rq[i];
            }
        }
        self.rhs(g, &a1[..n], &q1[..n]);
        {
            let (a, q) = (&mut a[..n], &mut q[..n]);
            let (a1, q1) = (&a1[..n], &q1[..n]);
            let (ra, rq) = (&self.ra[..n], &self.rq[..n]);
            for i in 1..n - 1 {
                a[i] = 0.5 * (a0[i] + a1[i] + dt * ra[i]);
                q[i] = 0.5 * (q0[i] + q1[i] + dt * rq[i]);
            }
        }
        self.a1 = a1;
        self.q1 = q1;
    }
}
