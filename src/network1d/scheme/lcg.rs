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

use super::{flux_and_source, Scheme, VesselGrid};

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
        let inv_rho = 1.0 / rho;
        let point = |k: usize| {
            flux_and_source(
                a0[k],
                q0[k],
                p.sqrt_a0[k],
                p.beta[k],
                p.dbeta[k],
                p.dsqrt_a0[k],
                g.kr,
                inv_rho,
            )
        };
        let (mut f_left, mut s_left) = point(0);
        for e in 0..n - 1 {
            let (f_right, s_right) = point(e + 1);
            let ah = 0.5 * (a0[e] + a0[e + 1]) - 0.5 * r * (q0[e + 1] - q0[e]);
            let qh = 0.5 * (q0[e] + q0[e + 1]) - 0.5 * r * (f_right - f_left)
                + 0.25 * dt * (s_left + s_right);
            let (fh, sh) = flux_and_source(
                ah,
                qh,
                p.sqrt_a0_mid[e],
                p.beta_mid[e],
                p.dbeta_mid[e],
                p.dsqrt_a0_mid[e],
                g.kr,
                inv_rho,
            );
            self.fa[e] = qh;
            self.fq[e] = fh;
            self.sq[e] = sh;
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
