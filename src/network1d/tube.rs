//! The elastic tube law and the characteristic variables of the 1D equations.
//!
//! Convention (Sherwin et al. 2003, the seed's eq. 3): `p = p_ext + β (√A − √A0)` with
//! `β = (4/3) √π E h / A0` [Pa/m] for an incompressible (Poisson ratio ½) thin wall. openBF writes
//! the same law as `p = p_ext + β_openBF (√(A/A0) − 1)`, so `β_openBF = β·√A0` [Pa]; the openBF
//! importer converts. The wave speed is `c = √(β √A / (2ρ))` and the characteristic variables are
//! `W1,2 = u ± 4c`, inverted by `A = (W1 − W2)^4 / 1024 · (ρ/β)^2`, `u = (W1 + W2)/2`
//! (the seed's eq. 4 prints a square: a typo). The blood in the tube: [`Blood`].

use serde::{Deserialize, Serialize};

/// Blood properties.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Blood {
    /// Density ρ [kg/m³], > 0 (default 1060, the seed's value).
    pub density: f64,
    /// Dynamic viscosity μ [Pa·s], ≥ 0 (default 4.0e-3).
    pub viscosity: f64,
}

impl Default for Blood {
    fn default() -> Self {
        Blood {
            density: 1060.0,
            viscosity: 4.0e-3,
        }
    }
}

/// Wall stiffness β [Pa/m] from Young's modulus `e` [Pa], wall thickness `h` [m] and reference
/// area `a0` [m²], Poisson ratio ½ (Sherwin's convention).
pub fn beta(e: f64, h: f64, a0: f64) -> f64 {
    4.0 / 3.0 * std::f64::consts::PI.sqrt() * e * h / a0
}

/// Transmural pressure β(√A − √A0) [Pa].
#[inline]
pub fn transmural_pressure(a: f64, a0: f64, beta: f64) -> f64 {
    beta * (a.sqrt() - a0.sqrt())
}

/// Area A [m²] at transmural pressure `p_tm` [Pa]; `None` if the tube would collapse.
#[inline]
pub fn area_at_pressure(p_tm: f64, a0: f64, beta: f64) -> Option<f64> {
    let s = p_tm / beta + a0.sqrt();
    (s > 0.0).then_some(s * s)
}

/// Pulse wave speed c [m/s] at area `a` [m²].
#[inline]
pub fn wave_speed(a: f64, beta: f64, rho: f64) -> f64 {
    (beta * a.sqrt() / (2.0 * rho)).sqrt()
}

/// Forward and backward characteristic variables (W1, W2) = u ± 4c [m/s].
#[inline]
pub fn characteristics(a: f64, u: f64, beta: f64, rho: f64) -> (f64, f64) {
    let c4 = 4.0 * wave_speed(a, beta, rho);
    (u + c4, u - c4)
}

/// Inversion of [`characteristics`]: (A [m²], u [m/s]); `None` if W1 ≤ W2 (no real state).
#[inline]
pub fn from_characteristics(w1: f64, w2: f64, beta: f64, rho: f64) -> Option<(f64, f64)> {
    let d = w1 - w2;
    if d.is_nan() || d <= 0.0 {
        return None;
    }
    let r = rho / beta;
    Some((d.powi(4) / 1024.0 * r * r, 0.5 * (w1 + w2)))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Round trip A,u → W1,W2 → A,u (analytic inverse, the corrected eq. 4).
    #[test]
    fn characteristic_inversion_round_trips() {
        for &(a, u) in &[(3.1e-4, 0.3), (1.2e-5, -0.05), (2.0e-6, 1.1)] {
            let b = beta(4e5, 1e-3, a * 0.9);
            let (w1, w2) = characteristics(a, u, b, 1060.0);
            let (a2, u2) = from_characteristics(w1, w2, b, 1060.0).unwrap();
            assert!((a2 / a - 1.0).abs() < 1e-13, "{a} {a2}");
            assert!((u2 - u).abs() < 1e-13);
        }
        assert!(from_characteristics(1.0, 2.0, 1.0, 1.0).is_none());
    }

    /// Pressure ↔ area inverse and c = √(A/ρ · dp/dA) (definition of the wave speed).
    #[test]
    fn wave_speed_matches_distensibility() {
        let (a0, b, rho) = (1e-4, beta(7e5, 3e-4, 1e-4), 1060.0);
        let a = area_at_pressure(5000.0, a0, b).unwrap();
        assert!((transmural_pressure(a, a0, b) - 5000.0).abs() < 1e-9);
        let h = 1e-10;
        let dpda =
            (transmural_pressure(a + h, a0, b) - transmural_pressure(a - h, a0, b)) / (2.0 * h);
        let c = (a / rho * dpda).sqrt();
        assert!((c / wave_speed(a, b, rho) - 1.0).abs() < 1e-6);
        assert!(area_at_pressure(-1e9, a0, b).is_none());
    }
}
