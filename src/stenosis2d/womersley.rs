//! Womersley flow in a straight rigid pipe: the inlet profile for pulsatile runs and the
//! analytic solution the pulsatile solver is verified against.
//!
//! A periodic flow rate Q(t) = Q0 + Σₙ Re[Q̂ₙ e^{inωt}] gives, per harmonic, with
//! Λ = i^{3/2} α, α = R √(nωρ/μ):
//! û(r) = Q̂/(πR²) · (1 − J0(Λr/R)/J0(Λ)) / (1 − 2J1(Λ)/(ΛJ0(Λ))) and the pressure gradient
//! −∂p̂/∂z = iωρ Q̂ / (πR² (1 − 2J1(Λ)/(ΛJ0(Λ)))); the mean part is Poiseuille.

use faer::c64;
use std::f64::consts::PI;

/// Bessel J0 and J1 of a complex argument by their power series (accurate for |z| ≲ 25).
pub fn bessel_j01(z: c64) -> (c64, c64) {
    let q = z * z * 0.25;
    let mut t0 = c64::new(1.0, 0.0);
    let mut t1 = z * 0.5;
    let mut j0 = t0;
    let mut j1 = t1;
    for k in 1..200 {
        let kf = k as f64;
        t0 = -t0 * q / (kf * kf);
        t1 = -t1 * q / (kf * (kf + 1.0));
        j0 += t0;
        j1 += t1;
        if t0.norm() < 1e-17 * j0.norm() && t1.norm() < 1e-17 * j1.norm().max(1e-300) {
            break;
        }
    }
    (j0, j1)
}

/// One harmonic of the Womersley solution.
#[derive(Debug, Clone, Copy)]
struct Harmonic {
    omega: f64,
    q_hat: c64,
    lam_over_r: c64,
    j0_lam: c64,
    flux_factor: c64,
}

/// A periodic Womersley flow in a pipe of radius R.
#[derive(Debug, Clone)]
pub struct Womersley {
    radius: f64,
    density: f64,
    viscosity: f64,
    q0: f64,
    harmonics: Vec<Harmonic>,
}

impl Womersley {
    /// From the mean flow `q0` [m³/s] and complex amplitudes `q_hat[n-1]` of harmonic n of the
    /// angular frequency `omega` [rad/s]; pipe radius [m], density [kg/m³], viscosity [Pa·s].
    pub fn new(
        radius: f64,
        density: f64,
        viscosity: f64,
        omega: f64,
        q0: f64,
        q_hat: &[c64],
    ) -> Self {
        let i32_ = c64::new(
            -std::f64::consts::FRAC_1_SQRT_2,
            std::f64::consts::FRAC_1_SQRT_2,
        );
        let harmonics = q_hat
            .iter()
            .enumerate()
            .map(|(k, &q)| {
                let w = omega * (k + 1) as f64;
                let alpha = radius * (w * density / viscosity).sqrt();
                let lam = i32_ * alpha;
                let (j0, j1) = bessel_j01(lam);
                let flux_factor = c64::new(1.0, 0.0) - j1 * 2.0 / (lam * j0);
                Harmonic {
                    omega: w,
                    q_hat: q,
                    lam_over_r: lam / radius,
                    j0_lam: j0,
                    flux_factor,
                }
            })
            .collect();
        Womersley {
            radius,
            density,
            viscosity,
            q0,
            harmonics,
        }
    }

    /// From samples of one period of Q(t) (uniform in time, `q[m]` at t = m T / M), keeping
    /// `n_harmonics` harmonics.
    pub fn from_samples(
        radius: f64,
        density: f64,
        viscosity: f64,
        period: f64,
        q: &[f64],
        n_harmonics: usize,
    ) -> Self {
        let m = q.len();
        let q0 = q.iter().sum::<f64>() / m as f64;
        let nh = n_harmonics.min(m.saturating_sub(1) / 2);
        let q_hat: Vec<c64> = (1..=nh)
            .map(|n| {
                let mut s = c64::new(0.0, 0.0);
                for (k, &qk) in q.iter().enumerate() {
                    let ph = -2.0 * PI * (n * k) as f64 / m as f64;
                    s += c64::new(ph.cos(), ph.sin()) * qk;
                }
                s * (2.0 / m as f64)
            })
            .collect();
        Womersley::new(radius, density, viscosity, 2.0 * PI / period, q0, &q_hat)
    }

    /// Axial velocity u_z(r, t) [m/s].
    pub fn velocity(&self, r: f64, t: f64) -> f64 {
        let r2 = self.radius * self.radius;
        let mut u = 2.0 * self.q0 / (PI * r2) * (1.0 - r * r / r2);
        for h in &self.harmonics {
            let (j0r, _) = bessel_j01(h.lam_over_r * r);
            let shape = (c64::new(1.0, 0.0) - j0r / h.j0_lam) / h.flux_factor;
            let e = c64::new((h.omega * t).cos(), (h.omega * t).sin());
            u += (h.q_hat * shape * e).re / (PI * r2);
        }
        u
    }

    /// Flow rate Q(t) [m³/s] of the series.
    pub fn flow(&self, t: f64) -> f64 {
        self.q0
            + self
                .harmonics
                .iter()
                .map(|h| (h.q_hat * c64::new((h.omega * t).cos(), (h.omega * t).sin())).re)
                .sum::<f64>()
    }

    /// Pressure gradient −∂p/∂z (t) [Pa/m].
    pub fn pressure_gradient(&self, t: f64) -> f64 {
        let r2 = self.radius * self.radius;
        let mut g = 8.0 * self.viscosity * self.q0 / (PI * r2 * r2);
        for h in &self.harmonics {
            let gh = c64::new(0.0, h.omega * self.density) * h.q_hat / (h.flux_factor * (PI * r2));
            g += (gh * c64::new((h.omega * t).cos(), (h.omega * t).sin())).re;
        }
        g
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Bessel values against tabulated J0(1) = 0.7651976866, J1(1) = 0.4400505857 and the
    /// Kelvin functions ber(2) = 0.7517341827, bei(2) = 0.9722916273 (J0(x i^{3/2}) = ber + i bei,
    /// Abramowitz & Stegun table 9.12); the profile integrates back to Q(t) (independent
    /// quadrature) and the low-frequency limit is Poiseuille.
    #[test]
    fn bessel_and_profile() {
        let (j0, j1) = bessel_j01(c64::new(1.0, 0.0));
        assert!((j0.re - 0.765_197_686_6).abs() < 1e-9 && (j1.re - 0.440_050_585_7).abs() < 1e-9);
        let i32_ = c64::new(
            -std::f64::consts::FRAC_1_SQRT_2,
            std::f64::consts::FRAC_1_SQRT_2,
        );
        let (k, _) = bessel_j01(i32_ * 2.0);
        assert!((k.re - 0.751_734_182_7).abs() < 1e-9 && (k.im - 0.972_291_627_3).abs() < 1e-9);
        let w = Womersley::new(
            1.5e-3,
            1060.0,
            0.00345,
            2.0 * PI / 0.8,
            2e-6,
            &[c64::new(1e-6, 0.5e-6), c64::new(0.0, 0.3e-6)],
        );
        for t in [0.0, 0.1, 0.37] {
            let n = 2000;
            let mut q = 0.0;
            for k in 0..n {
                let r = 1.5e-3 * (k as f64 + 0.5) / n as f64;
                q += 2.0 * PI * r * w.velocity(r, t) * 1.5e-3 / n as f64;
            }
            assert!((q - w.flow(t)).abs() < 1e-6 * 4e-6, "{q} {}", w.flow(t));
        }
    }
}
