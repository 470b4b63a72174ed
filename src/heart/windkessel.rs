//! The three-element Windkessel (RCR) load, stepped with the same BDF2 as the heart so that heart
//! + Windkessel is one BDF2 discretisation of the whole system.

use super::params::Windkessel3;
use super::solver::{Bdf2, LinearLoad};
use serde::{Deserialize, Serialize};

/// Plain-data state of a [`Windkessel3`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WindkesselState {
    /// Capacitor pressure P_c [Pa].
    pub p_c: f64,
    /// P_c one step earlier [Pa] (BDF2 history).
    pub p_c_prev: f64,
    /// Length of the last step [s]; 0 = no history.
    pub dt_prev: f64,
}

impl WindkesselState {
    /// Starts at capacitor pressure `p_c` [Pa].
    pub fn new(p_c: f64) -> Self {
        WindkesselState {
            p_c,
            p_c_prev: p_c,
            dt_prev: 0.0,
        }
    }

    /// The exact discrete relation P_ao = p0 + z·Q at the end of a step `dt`: the BDF2 capacitor
    /// equation C(a₀P_c + h) = Q − (P_c − P_d)/R_d solved for P_c, plus P_ao = P_c + R_p·Q, gives
    /// p0 = (P_d/R_d − C·h)/(C·a₀ + 1/R_d), z = R_p + 1/(C·a₀ + 1/R_d).
    pub fn load(&self, wk: &Windkessel3, dt: f64) -> LinearLoad {
        let c = Bdf2::new(dt, self.dt_prev);
        let h = c.history(self.p_c, self.p_c_prev);
        let g = wk.compliance * c.a0 + 1.0 / wk.r_distal;
        LinearLoad {
            p0: (wk.p_distal / wk.r_distal - wk.compliance * h) / g,
            z: wk.r_proximal + 1.0 / g,
        }
    }

    /// Commits the step `dt` with inflow `q` [m³/s]; returns the new P_c [Pa].
    pub fn commit(&mut self, wk: &Windkessel3, dt: f64, q: f64) -> f64 {
        let l = self.load(wk, dt);
        let p_c = l.p0 + (l.z - wk.r_proximal) * q;
        *self = WindkesselState {
            p_c,
            p_c_prev: self.p_c,
            dt_prev: dt,
        };
        p_c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Constant inflow Q: P_c relaxes to P_d + R_d·Q with time constant R_d·C (analytic
    /// exponential); BDF2 with 400 steps per time constant matches it to 1e-5 relative.
    #[test]
    fn constant_inflow_matches_exponential() {
        let wk = Windkessel3::default();
        let q = 80e-6;
        let tau = wk.r_distal * wk.compliance;
        let dt = tau / 400.0;
        let mut s = WindkesselState::new(0.0);
        let mut t = 0.0;
        for _ in 0..1200 {
            s.commit(&wk, dt, q);
            t += dt;
        }
        let exact = wk.p_distal + wk.r_distal * q * (1.0 - (-t / tau).exp());
        assert!((s.p_c - exact).abs() / exact < 1e-5, "{} vs {exact}", s.p_c);
        let p_ao = s.p_c + wk.r_proximal * q;
        assert!(p_ao > s.p_c);
    }
}
