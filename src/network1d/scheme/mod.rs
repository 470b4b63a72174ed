//! Interior schemes behind one interface. A scheme advances the interior points of one vessel
//! by one time step from the old state; the end points are then set by the boundary conditions,
//! junctions and links (in [`super::solver`]), the same for every scheme.
//!
//! The equations in conservative form, U = (A, Q):
//! `∂A/∂t + ∂Q/∂x = 0`,
//! `∂Q/∂t + ∂(Q²/A + βA^{3/2}/(3ρ))/∂x = −K_R Q/A − (1/ρ)[β′(⅔A^{3/2} − A√A0) − Aβ(√A0)′]`,
//! with K_R = 2π(γ+2)μ/ρ (velocity profile exponent γ; convective momentum-flux coefficient 1, as
//! the seed's eq. 2 and openBF). The last bracket is the tapering source that keeps a tapered
//! vessel at rest in equilibrium.

pub mod lcg;
pub mod muscl;

use serde::{Deserialize, Serialize};

/// Reference state and coefficients of one discretised vessel, as a scheme needs them.
#[derive(Debug, Clone)]
pub struct VesselGrid {
    /// First index of this vessel in the flat state arrays.
    pub offset: usize,
    /// Number of points.
    pub n: usize,
    /// Sampled reference state.
    pub profile: super::vessel::VesselProfile,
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

/// Which interior scheme.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SchemeKind {
    /// Locally conservative Galerkin (two-step Taylor–Galerkin, Mynard & Nithiarasu 2008).
    #[default]
    Lcg,
    /// Second-order MUSCL finite volume (the independent cross-check).
    Muscl,
    /// The implicit box scheme (Preissmann) for the whole network, time step by accuracy
    /// ([`super::implicit`]); not an interior scheme behind [`Scheme`].
    Box,
}

impl SchemeKind {
    /// Lower-case name as on the command line.
    pub fn name(self) -> &'static str {
        match self {
            SchemeKind::Lcg => "lcg",
            SchemeKind::Muscl => "muscl",
            SchemeKind::Box => "box",
        }
    }
}

impl std::str::FromStr for SchemeKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "lcg" => Ok(SchemeKind::Lcg),
            "muscl" => Ok(SchemeKind::Muscl),
            "box" => Ok(SchemeKind::Box),
            other => Err(format!(
                "unknown scheme `{other}` (expected `lcg`, `muscl` or `box`)"
            )),
        }
    }
}

/// A scheme advances the interior points `1..n-1` of one vessel.
pub trait Scheme: std::fmt::Debug + Send {
    /// Writes the new interior values into `a`, `q` (end points untouched) from `a_old`, `q_old`.
    #[allow(clippy::too_many_arguments)]
    fn advance_interior(
        &mut self,
        g: &VesselGrid,
        rho: f64,
        a_old: &[f64],
        q_old: &[f64],
        a: &mut [f64],
        q: &mut [f64],
        dt: f64,
    );
}

/// Builds an explicit scheme with scratch buffers for vessels of up to `max_points` points;
/// `None` for the box scheme, which steps the whole network itself.
pub fn build(kind: SchemeKind, max_points: usize) -> Option<Box<dyn Scheme>> {
    match kind {
        SchemeKind::Lcg => Some(Box::new(lcg::Lcg::new(max_points))),
        SchemeKind::Muscl => Some(Box::new(muscl::Muscl::new(max_points))),
        SchemeKind::Box => None,
    }
}

/// Momentum flux F = Q²/A + b3·A√A [m⁴/s²] and source S = −K_R Q/A + A(c1·√A + c2) [m³/s²]
/// at one point with coefficients `b3`, `c1`, `c2` ([`FluxCoefficients`]).
#[inline(always)]
pub(crate) fn flux_and_source(a: f64, q: f64, b3: f64, c1: f64, c2: f64, kr: f64) -> (f64, f64) {
    let sa = a.sqrt();
    let inv_a = 1.0 / a;
    let f = q * q * inv_a + b3 * a * sa;
    let s = -kr * q * inv_a + a * (c1 * sa + c2);
    (f, s)
}
