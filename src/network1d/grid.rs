//! The discretised vessels: each vessel's grid ([`VesselGrid`]: its points in the flat state
//! arrays, the sampled reference state and the cached flux constants), built once from the
//! network and the solver options ([`build`]) and shared by the explicit and the implicit schemes.
//!
//! The equations in conservative form, U = (A, Q):
//! `∂A/∂t + ∂Q/∂x = 0`,
//! `∂Q/∂t + ∂(Q²/A + βA^{3/2}/(3ρ))/∂x = −K_R Q/A − (1/ρ)[β′(⅔A^{3/2} − A√A0) − Aβ(√A0)′]`,
//! with K_R = 2π(γ+2)μ/ρ (velocity profile exponent γ; convective momentum-flux coefficient 1, as
//! the seed's eq. 2 and openBF). The last bracket is the tapering source that keeps a tapered
//! vessel at rest in equilibrium.

use super::network::Network;
use super::options::{SolverOptions, DEFAULT_POINTS};
use super::tube;
use super::vessel::VesselProfile;

/// Reference state and coefficients of one discretised vessel, as a scheme needs them.
#[derive(Debug, Clone)]
pub struct VesselGrid {
    /// First index of this vessel in the flat state arrays.
    pub offset: usize,
    /// Number of points.
    pub n: usize,
    /// Sampled reference state.
    pub profile: VesselProfile,
    /// Friction coefficient K_R = 2π(γ+2)μ/ρ [m²/s].
    pub kr: f64,
    /// External pressure [Pa].
    pub p_ext: f64,
    /// Wave speed of the initial state at rest at each point [m/s] (reference of the
    /// characteristic extrapolation).
    pub c_ref: Vec<f64>,
    /// Flux and source coefficients at the points (cached once; see [`FluxCoefficients`]).
    pub coef: FluxCoefficients,
    /// Flux and source coefficients at the element midpoints (n − 1 values).
    pub coef_mid: FluxCoefficients,
}

impl VesselGrid {
    /// Pressure [Pa] at point `i` of this vessel, `a` being the flat area array of a state:
    /// the external pressure plus the tube law's transmural pressure.
    pub fn pressure(&self, a: &[f64], i: usize) -> f64 {
        self.p_ext
            + tube::transmural_pressure(
                a[self.offset + i],
                self.profile.a0[i],
                self.profile.beta[i],
            )
    }
}

/// Constants of the momentum flux and source at a set of points, cached so that the step loops
/// do no more than two square roots and one division per evaluation:
/// `F = Q²/A + b3·A√A`, `S = −K_R Q/A + A(c1·√A + c2)`, `c = √(bc·√A)`.
#[derive(Debug, Clone, Default)]
pub struct FluxCoefficients {
    /// b3 = β/(3ρ) [m/s²].
    pub b3: Vec<f64>,
    /// c1 = −⅔β′/ρ, the tapering source term in A√A [1/s²].
    pub c1: Vec<f64>,
    /// c2 = (β′√A0 + β(√A0)′)/ρ, the tapering source term in A [m/s²].
    pub c2: Vec<f64>,
    /// bc = β/(2ρ), the wave speed c² = bc·√A [m/s²].
    pub bc: Vec<f64>,
}

impl FluxCoefficients {
    /// From β, β′, √A0 and (√A0)′ sampled at the same points, for blood density `rho` [kg/m³].
    pub fn new(beta: &[f64], dbeta: &[f64], sqrt_a0: &[f64], dsqrt_a0: &[f64], rho: f64) -> Self {
        let k = beta.len();
        let mut c = FluxCoefficients {
            b3: Vec::with_capacity(k),
            c1: Vec::with_capacity(k),
            c2: Vec::with_capacity(k),
            bc: Vec::with_capacity(k),
        };
        for i in 0..k {
            c.b3.push(beta[i] / (3.0 * rho));
            c.c1.push(-2.0 / 3.0 * dbeta[i] / rho);
            c.c2.push((dbeta[i] * sqrt_a0[i] + beta[i] * dsqrt_a0[i]) / rho);
            c.bc.push(beta[i] / (2.0 * rho));
        }
        c
    }
}

/// The grids of every vessel of `net` with the resolution of `opts` (validated), vessel after
/// vessel in the flat state arrays.
pub fn build(net: &Network, opts: &SolverOptions) -> Vec<VesselGrid> {
    let rho = net.blood.density;
    let mut grids = Vec::with_capacity(net.vessels.len());
    let mut offset = 0;
    for v in &net.vessels {
        let from_dx = opts
            .dx
            .map(|dx| ((v.length / dx).ceil() as usize + 1).max(3));
        let n = opts
            .points
            .or(from_dx)
            .or(v.points)
            .unwrap_or(DEFAULT_POINTS);
        let profile = VesselProfile::sample(v, n);
        let kr = 2.0 * std::f64::consts::PI * (v.profile + 2.0) * net.blood.viscosity / rho;
        let p0 = net.initial_pressure.unwrap_or(v.external_pressure) - v.external_pressure;
        let c_ref = (0..n)
            .map(|i| {
                let (a0, b) = (profile.a0[i], profile.beta[i]);
                tube::wave_speed(tube::area_at_pressure(p0, a0, b).unwrap_or(a0), b, rho)
            })
            .collect();
        let coef = FluxCoefficients::new(
            &profile.beta,
            &profile.dbeta,
            &profile.sqrt_a0,
            &profile.dsqrt_a0,
            rho,
        );
        let coef_mid = FluxCoefficients::new(
            &profile.beta_mid,
            &profile.dbeta_mid,
            &profile.sqrt_a0_mid,
            &profile.dsqrt_a0_mid,
            rho,
        );
        grids.push(VesselGrid {
            c_ref,
            coef,
            coef_mid,
            offset,
            n,
            profile,
            kr,
            p_ext: v.external_pressure,
        });
        offset += n;
    }
    grids
}

/// Per vessel: the area at its outlet in the initial state at rest [m²], the reference of the
/// reflection condition.
pub fn outlet_reference_areas(net: &Network, grids: &[VesselGrid]) -> Vec<f64> {
    grids
        .iter()
        .map(|g| {
            let (a0, b) = (g.profile.a0[g.n - 1], g.profile.beta[g.n - 1]);
            tube::area_at_pressure(net.initial_pressure.unwrap_or(g.p_ext) - g.p_ext, a0, b)
                .unwrap_or(a0)
        })
        .collect()
}

/// Total number of points of `grids`.
pub fn total_points(grids: &[VesselGrid]) -> usize {
    grids.last().map_or(0, |g| g.offset + g.n)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::network1d::builtin;

    /// The resolution rules against their definition: `points` for every vessel, else
    /// ⌈L/Δx⌉ + 1 (at least 3) from `dx`, else each vessel's own `points` or 100; the vessels
    /// follow each other in the flat arrays.
    #[test]
    fn resolution_follows_the_options() {
        let net = builtin::by_name("arterial61").unwrap();
        let check =
            |opts: SolverOptions,
             expect: &dyn Fn(&crate::network1d::vessel::VesselSpec) -> usize| {
                let grids = build(&net, &opts);
                let mut offset = 0;
                for (g, v) in grids.iter().zip(&net.vessels) {
                    assert_eq!(g.n, expect(v), "{}", v.name);
                    assert_eq!(g.offset, offset);
                    assert!((g.profile.dx * (g.n - 1) as f64 / v.length - 1.0).abs() < 1e-12);
                    offset += g.n;
                }
                assert_eq!(total_points(&grids), offset);
            };
        check(
            SolverOptions {
                points: Some(7),
                dx: Some(1e-3),
                ..Default::default()
            },
            &|_| 7,
        );
        check(
            SolverOptions {
                dx: Some(4e-3),
                ..Default::default()
            },
            &|v| ((v.length / 4e-3).ceil() as usize + 1).max(3),
        );
        check(SolverOptions::default(), &|v| {
            v.points.unwrap_or(DEFAULT_POINTS)
        });
    }
}
