//! The resistance outlet, `p − p_out = R Q`, and the pressure law `p(A) = α + R Q` it shares
//! with the Windkessel and coronary outlets (whose capacitor pressures are affine in the new end
//! flow, so that each step is a resistance to a pressure α).
//!
//! Explicit: Newton on the end area with u = W1 − 4c(A) ([`outlet_resistance`]). Box: the law
//! linearised at the iterate ([`pressure_relation`]).

use super::{
    finite, non_negative, BoxOutlet, End, EndPoint, FieldError, OutletLaw, OutletMemory,
    OutletModel, OutletStep,
};
use crate::network1d::tube;

/// The resistance outlet's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Resistance {
    /// Resistance R [Pa·s/m³], ≥ 0.
    pub r: f64,
    /// Downstream pressure p_out [Pa].
    pub p_out: f64,
}

impl OutletModel for Resistance {
    fn what(&self) -> &'static str {
        "resistance"
    }

    fn validate(&self) -> Result<(), FieldError> {
        non_negative("outlet.r", self.r)?;
        finite("outlet.p_out", self.p_out)
    }

    fn solve_explicit(
        &self,
        e: &End,
        _step: &OutletStep,
        _mem: &mut OutletMemory,
        rho: f64,
    ) -> Option<(f64, f64)> {
        outlet_resistance(
            e.w, e.a0, e.beta, rho, e.p_ext, self.p_out, self.r, e.a_guess,
        )
    }

    fn box_step(
        &self,
        _step: &OutletStep,
        _mem: &OutletMemory,
        _beta: f64,
        _rho: f64,
    ) -> BoxOutlet {
        BoxOutlet {
            law: OutletLaw::Pressure {
                alpha: self.p_out,
                r: self.r,
            },
            capacitor: [0.0; 4],
            p_im: 0.0,
        }
    }
}

/// Solves `p_tm(A) + p_ext − p_down − R·Q(A) = 0` at an outlet end where W1 = `w1` is known,
/// `u = w1 − 4c(A)`. Returns (A, u), or `None` if Newton fails.
#[allow(clippy::too_many_arguments)]
pub fn outlet_resistance(
    w1: f64,
    a0: f64,
    beta: f64,
    rho: f64,
    p_ext: f64,
    p_down: f64,
    r: f64,
    a_guess: f64,
) -> Option<(f64, f64)> {
    let mut a = a_guess;
    for _ in 0..50 {
        let c = tube::wave_speed(a, beta, rho);
        let u = w1 - 4.0 * c;
        let g = p_ext + tube::transmural_pressure(a, a0, beta) - p_down - r * a * u;
        let dg = beta / (2.0 * a.sqrt()) - r * (u - c);
        if dg == 0.0 || !dg.is_finite() {
            return None;
        }
        let mut da = -g / dg;
        if a + da <= 0.5 * a {
            da = -0.5 * a;
        }
        a += da;
        if da.abs() <= 1e-13 * a {
            let c = tube::wave_speed(a, beta, rho);
            return Some((a, w1 - 4.0 * c));
        }
    }
    None
}

/// The box scheme's relation of the pressure law `p(A) = α + R Q` at the iterate `e` (scaled by
/// the end's β√A0, not normalised).
pub(super) fn pressure_relation(alpha: f64, r: f64, e: &EndPoint) -> [f64; 3] {
    let (a, q, a0, b) = (e.a, e.q, e.a0, e.beta);
    let (sa, sq) = (e.scale_a, e.scale_q);
    let ps = b * a0.sqrt();
    let p = e.p_ext + tube::transmural_pressure(a, a0, b);
    let dp = b / (2.0 * a.sqrt());
    [dp * sa / ps, -r * sq / ps, -(p - alpha - r * q) / ps]
}

#[cfg(test)]
mod tests {
    use super::*;

    const RHO: f64 = 1060.0;

    /// Steady state against its closed form: with the outgoing characteristic W1 of the state
    /// (A*, u*) whose pressure is p_out + R A* u* (built from the tube law), the explicit solve
    /// returns (A*, u*), for several resistances and external pressures.
    #[test]
    fn explicit_solve_returns_the_steady_state() {
        let a0 = 2e-5;
        let b = tube::beta(6e5, 5e-4, a0);
        for (r, p_ext, u) in [(1e8, 0.0, 0.2), (5e9, 300.0, 0.05), (0.0, -200.0, 0.4)] {
            let a = 1.15 * a0;
            let p_out = p_ext + tube::transmural_pressure(a, a0, b) - r * a * u;
            let (w1, _) = tube::characteristics(a, u, b, RHO);
            let e = End {
                w: w1,
                sign: 1.0,
                a0,
                beta: b,
                p_ext,
                a_guess: a0,
            };
            let step = OutletStep {
                dt: 1e-3,
                t1: 0.0,
                q_old: 0.0,
                p_im_override: None,
                a_ref: a0,
            };
            let (an, un) = Resistance { r, p_out }
                .solve_explicit(&e, &step, &mut OutletMemory::default(), RHO)
                .unwrap();
            assert!((an / a - 1.0).abs() < 1e-12, "{r}: A {an} vs {a}");
            assert!((un - u).abs() < 1e-12, "{r}: u {un} vs {u}");
        }
    }

    /// The pressure law's relation against central finite differences of its residual
    /// p(A) − α − R Q (an independent evaluation) and its right-hand side against −residual/ps.
    #[test]
    fn pressure_relation_is_the_jacobian_of_the_law() {
        let a0 = 2e-5;
        let b = tube::beta(6e5, 5e-4, a0);
        let e = EndPoint {
            a: 1.2 * a0,
            q: 3e-6,
            a0,
            beta: b,
            p_ext: 150.0,
            scale_a: a0,
            scale_q: 5e-5,
        };
        let (alpha, r) = (9000.0, 2e9);
        let g = |a: f64, q: f64| e.p_ext + tube::transmural_pressure(a, a0, b) - alpha - r * q;
        let ps = b * a0.sqrt();
        let rel = pressure_relation(alpha, r, &e);
        let (ha, hq) = (1e-6 * e.a, 1e-6 * e.scale_q);
        let ga = (g(e.a + ha, e.q) - g(e.a - ha, e.q)) / (2.0 * ha);
        let gq = (g(e.a, e.q + hq) - g(e.a, e.q - hq)) / (2.0 * hq);
        assert!((rel[0] / (ga * e.scale_a / ps) - 1.0).abs() < 1e-7);
        assert!((rel[1] / (gq * e.scale_q / ps) - 1.0).abs() < 1e-7);
        assert!((rel[2] + g(e.a, e.q) / ps).abs() < 1e-12);
    }

    /// The scalar Newton solve satisfies its defining equation.
    #[test]
    fn outlet_resistance_satisfies_its_equation() {
        let (a0, rho) = (1e-4, 1060.0);
        let b = tube::beta(4e5, 1e-3, a0);
        let w1 = 0.2 + 4.0 * tube::wave_speed(1.1 * a0, b, rho);
        let (a, u) = outlet_resistance(w1, a0, b, rho, 0.0, 100.0, 1e8, a0).unwrap();
        let p = tube::transmural_pressure(a, a0, b);
        assert!((p - 100.0 - 1e8 * a * u).abs() < 1e-6);
    }
}
