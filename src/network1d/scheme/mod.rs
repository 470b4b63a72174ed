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
}

impl SchemeKind {
    /// Lower-case name as on the command line.
    pub fn name(self) -> &'static str {
        match self {
            SchemeKind::Lcg => "lcg",
            SchemeKind::Muscl => "muscl",
        }
    }
}

impl std::str::FromStr for SchemeKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "lcg" => Ok(SchemeKind::Lcg),
            "muscl" => Ok(SchemeKind::Muscl),
            other => Err(format!(
                "unknown scheme `{other}` (expected `lcg` or `muscl`)"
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

/// Builds a scheme with scratch buffers for vessels of up to `max_points` points.
pub fn build(kind: SchemeKind, max_points: usize) -> Box<dyn Scheme> {
    match kind {
        SchemeKind::Lcg => Box::new(lcg::Lcg::new(max_points)),
        SchemeKind::Muscl => Box::new(muscl::Muscl::new(max_points)),
    }
}

/// Momentum flux Q²/A + βA^{3/2}/(3ρ) [m⁴/s²].
#[inline]
pub(crate) fn momentum_flux(a: f64, q: f64, beta: f64, rho: f64) -> f64 {
    q * q / a + beta * a * a.sqrt() / (3.0 * rho)
}

/// Momentum source (friction + tapering) [m³/s²].
#[inline]
#[allow(clippy::too_many_arguments)]
pub(crate) fn momentum_source(
    a: f64,
    q: f64,
    a0: f64,
    beta: f64,
    dbeta: f64,
    dsqrt_a0: f64,
    kr: f64,
    rho: f64,
) -> f64 {
    let sa = a.sqrt();
    -kr * q / a - (dbeta * (2.0 / 3.0 * a * sa - a * a0.sqrt()) - a * beta * dsqrt_a0) / rho
}

/// Momentum flux and source together, sharing √A and 1/A (the LCG inner loop);
/// `sqrt_a0` = √A0 [m], `inv_rho` = 1/ρ.
#[inline]
#[allow(clippy::too_many_arguments)]
pub(crate) fn flux_and_source(
    a: f64,
    q: f64,
    sqrt_a0: f64,
    beta: f64,
    dbeta: f64,
    dsqrt_a0: f64,
    kr: f64,
    inv_rho: f64,
) -> (f64, f64) {
    let sa = a.sqrt();
    let inv_a = 1.0 / a;
    let a_sa = a * sa;
    let f = q * q * inv_a + beta * a_sa * (inv_rho / 3.0);
    let s = -kr * q * inv_a
        - (dbeta * (2.0 / 3.0 * a_sa - a * sqrt_a0) - a * beta * dsqrt_a0) * inv_rho;
    (f, s)
}
