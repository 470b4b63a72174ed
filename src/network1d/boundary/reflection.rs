//! The reflection outlet: `W2 − W2,0 = −R_t (W1 − W1,0)` relative to the initial state at rest,
//! W1,0 = −W2,0 = 4c0 with c0 the wave speed at the end in that state; R_t = 0 lets every wave
//! leave (the seed's choice).
//!
//! Explicit: W1 is the outgoing characteristic, W2 follows from the condition and (A, u) from
//! both characteristics. Box: the condition in A and Q, linearised at the iterate.

use super::{
    BoxOutlet, End, EndPoint, FieldError, OutletLaw, OutletMemory, OutletModel, OutletStep,
};
use crate::network1d::tube;

/// The reflection outlet's parameter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reflection {
    /// Reflection coefficient R_t [1], |R_t| ≤ 1.
    pub rt: f64,
}

impl OutletModel for Reflection {
    fn what(&self) -> &'static str {
        "reflection"
    }

    fn validate(&self) -> Result<(), FieldError> {
        let rt = self.rt;
        if !(rt.is_finite() && rt.abs() <= 1.0) {
            return Err(FieldError::new(
                "outlet.rt",
                format!("must be in [-1, 1], is {rt}"),
            ));
        }
        Ok(())
    }

    fn solve_explicit(
        &self,
        e: &End,
        step: &OutletStep,
        _mem: &mut OutletMemory,
        rho: f64,
    ) -> Option<(f64, f64)> {
        let rt = self.rt;
        // reference: the initial state at rest (u = 0)
        let c0 = tube::wave_speed(step.a_ref, e.beta, rho);
        let w2 = -4.0 * c0 - rt * (e.w - 4.0 * c0);
        tube::from_characteristics(e.w, w2, e.beta, rho)
    }

    fn box_step(&self, step: &OutletStep, _mem: &OutletMemory, beta: f64, rho: f64) -> BoxOutlet {
        BoxOutlet {
            law: OutletLaw::Reflection {
                rt: self.rt,
                c0: tube::wave_speed(step.a_ref, beta, rho),
            },
            capacitor: [0.0; 4],
            p_im: 0.0,
        }
    }
}

/// The box scheme's relation of the reflection condition with coefficient `rt` about the rest
/// wave speed `c0` [m/s] at the iterate `e` (scaled by c0, not normalised).
pub(super) fn relation(rt: f64, c0: f64, e: &EndPoint, rho: f64) -> [f64; 3] {
    let (a, q, b) = (e.a, e.q, e.beta);
    let (sa, sq) = (e.scale_a, e.scale_q);
    // (W2 − W2,0) + R_t (W1 − W1,0) = 0 with W1,2 = u ± 4c, W1,0 = −W2,0 = 4c0
    let c = tube::wave_speed(a, b, rho);
    let u = q / a;
    let gv = u - 4.0 * c + 4.0 * c0 + rt * (u + 4.0 * c - 4.0 * c0);
    let du_da = -u / a;
    let dc_da = c / (4.0 * a);
    let ga = du_da - 4.0 * dc_da + rt * (du_da + 4.0 * dc_da);
    let gq = (1.0 + rt) / a;
    [ga * sa / c0, gq * sq / c0, -gv / c0]
}

#[cfg(test)]
mod tests {
    use super::*;

    const RHO: f64 = 1060.0;

    fn wall() -> (f64, f64) {
        let a0 = 3e-5;
        (a0, tube::beta(5e5, 6e-4, a0))
    }

    /// Against the definition: the explicit end state carries the incoming characteristic
    /// W2 = W2,0 − R_t (W1 − W1,0) for R_t = 0, ½ and −1 (closed form, W1,2 = u ± 4c), and a
    /// steady state at rest (W1 = W1,0) stays at rest with A = A_ref.
    #[test]
    fn explicit_solve_meets_the_reflection_law() {
        let (a0, b) = wall();
        let a_ref = 1.1 * a0;
        let c0 = tube::wave_speed(a_ref, b, RHO);
        let step = OutletStep {
            dt: 1e-4,
            t1: 0.1,
            q_old: 0.0,
            p_im_override: None,
            a_ref,
        };
        let mut mem = OutletMemory::default();
        for rt in [0.0, 0.5, -1.0] {
            let (w1, _) = tube::characteristics(1.2 * a0, 0.3, b, RHO);
            let e = End {
                w: w1,
                sign: 1.0,
                a0,
                beta: b,
                p_ext: 0.0,
                a_guess: a0,
            };
            let (a, u) = Reflection { rt }
                .solve_explicit(&e, &step, &mut mem, RHO)
                .unwrap();
            let (w1n, w2n) = tube::characteristics(a, u, b, RHO);
            assert!(
                (w1n - w1).abs() < 1e-12 * w1.abs(),
                "{rt}: W1 {w1n} vs {w1}"
            );
            let w2 = -4.0 * c0 - rt * (w1 - 4.0 * c0);
            assert!(
                (w2n - w2).abs() < 1e-12 * w2.abs(),
                "{rt}: W2 {w2n} vs {w2}"
            );
            let rest = End { w: 4.0 * c0, ..e };
            let (a, u) = Reflection { rt }
                .solve_explicit(&rest, &step, &mut mem, RHO)
                .unwrap();
            assert!(
                (a / a_ref - 1.0).abs() < 1e-13 && u.abs() < 1e-13,
                "{rt}: {a} {u}"
            );
        }
    }

    /// The box relation's coefficients against central finite differences of the condition's
    /// residual g(A, Q) = (W2 − W2,0) + R_t (W1 − W1,0) (an independent second evaluation), and
    /// its right-hand side against −g/c0.
    #[test]
    fn box_relation_is_the_jacobian_of_the_condition() {
        let (a0, b) = wall();
        let c0 = tube::wave_speed(a0, b, RHO);
        let g = |a: f64, q: f64, rt: f64| {
            let (w1, w2) = tube::characteristics(a, q / a, b, RHO);
            (w2 + 4.0 * c0) + rt * (w1 - 4.0 * c0)
        };
        for rt in [0.0, 0.3, -0.7] {
            let e = EndPoint {
                a: 1.3 * a0,
                q: 2e-6,
                a0,
                beta: b,
                p_ext: 0.0,
                scale_a: a0,
                scale_q: 4e-5,
            };
            let r = relation(rt, c0, &e, RHO);
            let (ha, hq) = (1e-6 * e.a, 1e-6 * e.scale_q);
            let ga = (g(e.a + ha, e.q, rt) - g(e.a - ha, e.q, rt)) / (2.0 * ha);
            let gq = (g(e.a, e.q + hq, rt) - g(e.a, e.q - hq, rt)) / (2.0 * hq);
            assert!(
                (r[0] / (ga * e.scale_a / c0) - 1.0).abs() < 1e-7,
                "{rt}: r_A"
            );
            assert!(
                (r[1] / (gq * e.scale_q / c0) - 1.0).abs() < 1e-7,
                "{rt}: r_Q"
            );
            assert!((r[2] + g(e.a, e.q, rt) / c0).abs() < 1e-12, "{rt}: γ");
        }
    }
}
