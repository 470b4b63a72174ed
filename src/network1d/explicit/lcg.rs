//! Locally conservative Galerkin (LCG) scheme of Mynard & Nithiarasu (2008), the seed's scheme.
//!
//! Linear elements between grid points, explicit two-step Taylor–Galerkin time integration with a
//! lumped mass matrix, solved element by element:
//! 1. each point's flux F_i and source S_i;
//! 2. each element computes its half-step state U_e^{n+½} = ½(U_i + U_{i+1}) − Δt/(2Δx)(F_{i+1} − F_i)
//!    + Δt/4 (S_i + S_{i+1}) and from it the element flux F_e and source S_e;
//! 3. each interior point gathers the fluxes of its two elements (the locally conservative flux
//!    balance): U_i^{n+1} = U_i − Δt/Δx (F_{e(i)} − F_{e(i−1)}) + Δt/2 (S_{e(i−1)} + S_{e(i)}).
//!
//! Each stage is one loop over slices of the vessel's length with the flux constants cached in
//! the grid ([`crate::network1d::grid::FluxCoefficients`]): no allocation, no bounds checks in the loops, two
//! square roots and two divisions per point and step.
//!
//! Second order in space and time on smooth solutions (checked by `tests/network1d/schemes.rs`).

use super::{flux_and_source, Scheme};
use crate::network1d::grid::VesselGrid;

/// Scratch buffers of the LCG scheme (point and element fluxes and sources).
#[derive(Debug, Clone)]
pub struct Lcg {
    fp: Vec<f64>,
    sp: Vec<f64>,
    fa: Vec<f64>,
    fq: Vec<f64>,
    sq: Vec<f64>,
}

impl Lcg {
    /// Scratch for vessels of up to `max_points` points.
    pub fn new(max_points: usize) -> Self {
        Lcg {
            fp: vec![0.0; max_points],
            sp: vec![0.0; max_points],
            fa: vec![0.0; max_points],
            fq: vec![0.0; max_points],
            sq: vec![0.0; max_points],
        }
    }
}

impl Scheme for Lcg {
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
        let m = n - 1;
        let r = dt / g.profile.dx;
        let kr = g.kr;
        let (a0, q0) = (&a0[..n], &q0[..n]);
        let (a, q) = (&mut a[..n], &mut q[..n]);
        // 1. point fluxes and sources
        let (b3, c1, c2) = (&g.coef.b3[..n], &g.coef.c1[..n], &g.coef.c2[..n]);
        let (fp, sp) = (&mut self.fp[..n], &mut self.sp[..n]);
        for i in 0..n {
            (fp[i], sp[i]) = flux_and_source(a0[i], q0[i], b3[i], c1[i], c2[i], kr);
        }
        // 2. element half steps
        let (b3, c1, c2) = (
            &g.coef_mid.b3[..m],
            &g.coef_mid.c1[..m],
            &g.coef_mid.c2[..m],
        );
        let (fa, fq, sq) = (&mut self.fa[..m], &mut self.fq[..m], &mut self.sq[..m]);
        let (al, ar) = (&a0[..m], &a0[1..]);
        let (ql, qr) = (&q0[..m], &q0[1..]);
        let (fl, fr) = (&fp[..m], &fp[1..]);
        let (sl, sr) = (&sp[..m], &sp[1..]);
        for e in 0..m {
            let ah = 0.5 * (al[e] + ar[e]) - 0.5 * r * (qr[e] - ql[e]);
            let qh =
                0.5 * (ql[e] + qr[e]) - 0.5 * r * (fr[e] - fl[e]) + 0.25 * dt * (sl[e] + sr[e]);
            fa[e] = qh;
            (fq[e], sq[e]) = flux_and_source(ah, qh, b3[e], c1[e], c2[e], kr);
        }
        // 3. gather at the interior points i = 1..n−1 (element i−1 on the left, i on the right)
        let k = n - 2;
        let (a0i, q0i) = (&a0[1..n - 1], &q0[1..n - 1]);
        let (ai, qi) = (&mut a[1..n - 1], &mut q[1..n - 1]);
        let (fal, far) = (&fa[..k], &fa[1..]);
        let (fql, fqr) = (&fq[..k], &fq[1..]);
        let (sql, sqr) = (&sq[..k], &sq[1..]);
        for i in 0..k {
            ai[i] = a0i[i] - r * (far[i] - fal[i]);
            qi[i] = q0i[i] - r * (fqr[i] - fql[i]) + 0.5 * dt * (sql[i] + sqr[i]);
        }
    }
}
