//! Lumped pressure-drop elements that replace the junction between two vessel ends: the
//! Young–Tsai stenosis model and the external (coupled) lesion of issue #6.
//!
//! At a link node the solver closes the two vessel ends with their outgoing characteristics and
//! two equations, `Q_in = Q_out` and `p_in − p_out = ΔP(Q)` (static pressures), by Newton with the
//! element's derivative dΔP/dQ — the same machinery as a junction ([`super::junction`]).

use serde::{Deserialize, Serialize};

use super::tube::Blood;

/// A pressure drop ΔP(Q) [Pa] with its derivative dΔP/dQ [Pa·s/m³].
pub trait PressureDrop {
    /// (ΔP, dΔP/dQ) at flow `q` [m³/s] and flow rate of change `dq_dt` [m³/s²] (the derivative
    /// is the one of ΔP at fixed `dq_dt`, plus the inertance over `dt` handled by the caller).
    fn pressure_drop(&self, q: f64, dq_dt: f64, blood: &Blood) -> (f64, f64);
    /// Inertance coefficient ∂ΔP/∂(dQ/dt) [Pa·s²/m³].
    fn inertance(&self, blood: &Blood) -> f64;
}

/// Young & Tsai (1973) stenosis: `ΔP = K_v μ/(A0 D0) Q + K_t ρ/(2A0²) (A0/A_s − 1)² Q|Q| +
/// K_u ρ L/A0 dQ/dt`, with `K_v = 32 (L_a/D0)(A0/A_s)²` and `L_a = 0.83 L + 1.64 D_s`
/// (as in svOneDSolver's `STENOSIS` minor loss).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct YoungTsai {
    /// Unobstructed reference area A0 [m²], > 0.
    pub reference_area: f64,
    /// Throat area A_s [m²], in (0, A0].
    pub throat_area: f64,
    /// Stenosis length L [m], > 0.
    pub length: f64,
    /// Turbulent loss coefficient K_t (default 1.52).
    #[serde(default = "default_kt")]
    pub kt: f64,
    /// Inertance coefficient K_u (default 1.2).
    #[serde(default = "default_ku")]
    pub ku: f64,
}

fn default_kt() -> f64 {
    1.52
}
fn default_ku() -> f64 {
    1.2
}

impl YoungTsai {
    /// Checks the ranges; the error names the field.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.reference_area.is_finite() && self.reference_area > 0.0) {
            return Err(format!(
                "reference_area must be > 0, is {}",
                self.reference_area
            ));
        }
        if !(self.throat_area > 0.0 && self.throat_area <= self.reference_area) {
            return Err(format!(
                "throat_area must be in (0, reference_area], is {}",
                self.throat_area
            ));
        }
        if !(self.length.is_finite() && self.length > 0.0) {
            return Err(format!("length must be > 0, is {}", self.length));
        }
        if !(self.kt.is_finite() && self.kt >= 0.0 && self.ku.is_finite() && self.ku >= 0.0) {
            return Err("kt and ku must be ≥ 0".into());
        }
        Ok(())
    }

    /// Viscous coefficient K_v [1].
    pub fn kv(&self) -> f64 {
        let d0 = (4.0 * self.reference_area / std::f64::consts::PI).sqrt();
        let ds = (4.0 * self.throat_area / std::f64::consts::PI).sqrt();
        let la = 0.83 * self.length + 1.64 * ds;
        32.0 * la / d0 * (self.reference_area / self.throat_area).powi(2)
    }
}

impl PressureDrop for YoungTsai {
    fn pressure_drop(&self, q: f64, dq_dt: f64, blood: &Blood) -> (f64, f64) {
        let a0 = self.reference_area;
        let d0 = (4.0 * a0 / std::f64::consts::PI).sqrt();
        let lin = self.kv() * blood.viscosity / (a0 * d0);
        let quad =
            self.kt * blood.density / (2.0 * a0 * a0) * (a0 / self.throat_area - 1.0).powi(2);
        (
            lin * q + quad * q * q.abs() + self.inertance(blood) * dq_dt,
            lin + 2.0 * quad * q.abs(),
        )
    }

    fn inertance(&self, blood: &Blood) -> f64 {
        self.ku * blood.density * self.length / self.reference_area
    }
}

/// The external lesion of the coupled interface (issue #6): the latest linearisation of the
/// partner's pressure drop, `ΔP(Q) = ΔP_0 + (dΔP/dQ)(Q − Q_0)`, as carried by
/// [`crate::msgs::LesionResponse`] (`dp_pa`, `ddp_dq_pa_s_m3`) for the flow sent in
/// [`crate::msgs::InterfaceState`] (`q_in_m3_s`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ExternalLesion {
    /// Pressure drop at the linearisation point ΔP_0 [Pa].
    pub dp: f64,
    /// Slope dΔP/dQ [Pa·s/m³], ≥ 0 for a physical lesion.
    pub ddp_dq: f64,
    /// Flow at the linearisation point Q_0 [m³/s].
    pub q0: f64,
}

impl ExternalLesion {
    /// The linearisation carried by a lesion response to a state whose flow was `q0` [m³/s].
    pub fn from_response(r: &crate::msgs::LesionResponse, q0: f64) -> Self {
        ExternalLesion {
            dp: r.dp_pa,
            ddp_dq: r.ddp_dq_pa_s_m3,
            q0,
        }
    }
}

impl PressureDrop for ExternalLesion {
    fn pressure_drop(&self, q: f64, _dq_dt: f64, _blood: &Blood) -> (f64, f64) {
        (self.dp + self.ddp_dq * (q - self.q0), self.ddp_dq)
    }

    fn inertance(&self, _blood: &Blood) -> f64 {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// svOneDSolver `tube_stenosis_r.in` closed form (CGS: A0 = 10 cm², A_s = 5 cm², L = 10 cm,
    /// Q = 100 cm³/s, μ = 0.04 P, ρ = 1.06 g/cm³): K_v = 446.17, ΔP = 130.576 dyn/cm².
    #[test]
    fn young_tsai_matches_svonedsolver_closed_form() {
        let yt = YoungTsai {
            reference_area: 10e-4,
            throat_area: 5e-4,
            length: 0.10,
            kt: 1.52,
            ku: 1.2,
        };
        assert!((yt.kv() - 446.17).abs() < 0.01, "{}", yt.kv());
        let blood = Blood {
            density: 1060.0,
            viscosity: 4e-3,
        };
        let (dp, _) = yt.pressure_drop(100e-6, 0.0, &blood);
        let dp_dyn = dp / crate::units::DYN_PER_CM2_PA;
        assert!((dp_dyn - 130.576).abs() < 1e-3, "{dp_dyn}");
    }
}
