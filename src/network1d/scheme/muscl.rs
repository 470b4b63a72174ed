//! MUSCL finite volume scheme, the independent cross-check of [`super::lcg`].
//!
//! Cell averages of U = (A, Q) at the interior points (cells of width Δx centred on them), point
//! values at the two ends (set by the boundary conditions); piecewise-linear reconstruction with
//! the monotonised-central (MC) limiter, Rusanov (local Lax–Friedrichs) interface fluxes, and the
//! two-stage strong-stability-preserving Runge–Kutta method (Heun) in time. Second order on
//! smooth solutions; a different discretisation in every stage from LCG, so agreement between
//! the two is evidence for both.

use super::{momentum_flux, momentum_source, Scheme, VesselGrid};
use crate::network1d::tube::wave_speed;

/// Scratch buffers of the MUSCL scheme.
#[derive(Debug, Clone)]
pub struct Muscl {
    a1: Vec<f64>,
    q1: Vec<f64>,
    fa: Vec<f64>,
    fq: Vec<f64>,
    ra: Vec<f64>,
    rq: Vec<f64>,
}

#[inline]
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

impl Muscl {
    /// Scratch for vessels of up to `max_points` points.
    pub fn new(max_points: usize) -> Self {
        let z = vec![0.0; max_points];
        Muscl {
            a1: z.clone(),
            q1: z.clone(),
            fa: z.clone(),
            fq: z.clone(),
            ra: z.clone(),
            rq: z,
        }
    }

    /// Right-hand side −∂F/∂x + S at the interior points of state (a, q) into (ra, rq).
    fn rhs(&mut self, g: &VesselGrid, rho: f64, a: &[f64], q: &[f64]) {
        let p = &g.profile;
        let n = g.n;
        // slope increments (times Δx/2) at point k
        let half_slope = |v: &[f64], k: usize| -> f64 {
            if k == 0 {
                0.5 * (v[1] - v[0])
            } else if k == n - 1 {
                0.5 * (v[n - 1] - v[n - 2])
            } else {
                0.5 * mc(v[k] - v[k - 1], v[k + 1] - v[k])
            }
        };
        for e in 0..n - 1 {
            let al = a[e] + half_slope(a, e);
            let ql = q[e] + half_slope(q, e);
            let ar = a[e + 1] - half_slope(a, e + 1);
            let qr = q[e + 1] - half_slope(q, e + 1);
            let b = p.beta_mid[e];
            let sl = (ql / al).abs() + wave_speed(al, b, rho);
            let sr = (qr / ar).abs() + wave_speed(ar, b, rho);
            let s = sl.max(sr);
            self.fa[e] = 0.5 * (ql + qr) - 0.5 * s * (ar - al);
            self.fq[e] = 0.5 * (momentum_flux(al, ql, b, rho) + momentum_flux(ar, qr, b, rho))
                - 0.5 * s * (qr - ql);
        }
        for i in 1..n - 1 {
            self.ra[i] = -(self.fa[i] - self.fa[i - 1]) / p.dx;
            self.rq[i] = -(self.fq[i] - self.fq[i - 1]) / p.dx
                + momentum_source(
                    a[i],
                    q[i],
                    p.a0[i],
                    p.beta[i],
                    p.dbeta[i],
                    p.dsqrt_a0[i],
                    g.kr,
                    rho,
                );
        }
    }
}

impl Scheme for Muscl {
    fn advance_interior(
        &mut self,
        g: &VesselGrid,
        rho: f64,
        a0: &[f64],
        q0: &[f64],
        a: &mut [f64],
        q: &mut [f64],
        dt: f64,
    ) {
        let n = g.n;
        self.rhs(g, rho, a0, q0);
        let (mut a1, mut q1) = (std::mem::take(&mut self.a1), std::mem::take(&mut self.q1));
        a1[0] = a0[0];
        q1[0] = q0[0];
        a1[n - 1] = a0[n - 1];
        q1[n - 1] = q0[n - 1];
        for i in 1..n - 1 {
            a1[i] = a0[i] + dt * self.ra[i];
            q1[i] = q0[i] + dt * self.rq[i];
        }
        self.rhs(g, rho, &a1[..n], &q1[..n]);
        for i in 1..n - 1 {
            a[i] = 0.5 * (a0[i] + a1[i] + dt * self.ra[i]);
            q[i] = 0.5 * (q0[i] + q1[i] + dt * self.rq[i]);
        }
        self.a1 = a1;
        self.q1 = q1;
    }
}
