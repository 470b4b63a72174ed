//! Locally conservative Galerkin (LCG) scheme of Mynard & Nithiarasu (2008), the seed's scheme.
//!
//! Linear elements between grid points, explicit two-step Taylor–Galerkin time integration with a
//! lumped mass matrix, solved element by element:
//! 1. each element computes its half-step state U_e^{n+½} = ½(U_i + U_{i+1}) − Δt/(2Δx)(F_{i+1} − F_i)
//!    + Δt/4 (S_i + S_{i+1}) and from it the element flux F_e and source S_e;
//! 2. each interior point gathers the fluxes of its two elements (the locally conservative flux
//!    balance): U_i^{n+1} = U_i − Δt/Δx (F_{e(i)} − F_{e(i−1)}) + Δt/2 (S_{e(i−1)} + S_{e(i)}).
//!
//! Second order in space and time on smooth solutions (checked by `tests/network1d_convergence.rs`).

use super::{momentum_flux, momentum_source, Scheme, VesselGrid};

/// Scratch buffers of the LCG scheme (element half-step fluxes and sources).
#[derive(Debug, Clone)]
pub struct Lcg {
    fa: Vec<f64>,
    fq: Vec<f64>,
    sq: Vec<f64>,
}

impl Lcg {
    /// Scratch for vessels of up to `max_points` points.
    pub fn new(max_points: usize) -> Self {
        Lcg {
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
        rho: f64,
        a0: &[f64],
        q0: &[f64],
        a: &mut [f64],
        q: &mut [f64],
        dt: f64,
    ) {
        let p = &g.profile;
        let n = g.n;
        let r = dt / p.dx;
        let src = |k: usize| {
            momentum_source(
                a0[k],
                q0[k],
                p.a0[k],
                p.beta[k],
                p.dbeta[k],
                p.dsqrt_a0[k],
                g.kr,
                rho,
            )
        };
        let mut f_left = momentum_flux(a0[0], q0[0], p.beta[0], rho);
        let mut s_left = src(0);
        for e in 0..n - 1 {
            let f_right = momentum_flux(a0[e + 1], q0[e + 1], p.beta[e + 1], rho);
            let s_right = src(e + 1);
            let ah = 0.5 * (a0[e] + a0[e + 1]) - 0.5 * r * (q0[e + 1] - q0[e]);
            let qh = 0.5 * (q0[e] + q0[e + 1]) - 0.5 * r * (f_right - f_left)
                + 0.25 * dt * (s_left + s_right);
            self.fa[e] = qh;
            self.fq[e] = momentum_flux(ah, qh, p.beta_mid[e], rho);
            self.sq[e] = momentum_source(
                ah,
                qh,
                p.a0_mid[e],
                p.beta_mid[e],
                p.dbeta_mid[e],
                p.dsqrt_a0_mid[e],
                g.kr,
                rho,
            );
            f_left = f_right;
            s_left = s_right;
        }
        for i in 1..n - 1 {
            a[i] = a0[i] - r * (self.fa[i] - self.fa[i - 1]);
            q[i] = q0[i] - r * (self.fq[i] - self.fq[i - 1])
                + 0.5 * dt * (self.sq[i - 1] + self.sq[i]);
        }
    }
}
