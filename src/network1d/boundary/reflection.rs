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
