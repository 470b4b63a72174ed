//! The three-element Windkessel outlet: R1 in series with (C ∥ R2) to the venous pressure p_v.
//!
//! The capacitor, `C dPc/dt = Q − (Pc − p_v)/R2`, is stepped by Crank–Nicolson together with the
//! end: Pc(n+1) = α + γ Q(n+1) ([`Windkessel3::affine`]), so over the step the end sees a
//! resistance R1 + γ to the pressure α (the pressure law of [`super::resistance`]). Explicit: the
//! end state from that law and the characteristic, then Pc from the new flow. Box: the law for
//! the Newton iteration, Pc from the converged flow.

use super::resistance::outlet_resistance;
use super::{
    finite, non_negative, positive, BoxOutlet, End, FieldError, OutletLaw, OutletMemory,
    OutletModel, OutletStep,
};

/// The three-element Windkessel's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Windkessel3 {
    /// Proximal resistance R1 [Pa·s/m³], ≥ 0.
    pub r1: f64,
    /// Peripheral resistance R2 [Pa·s/m³], > 0.
    pub r2: f64,
    /// Compliance C [m³/Pa], > 0.
    pub c: f64,
    /// Venous pressure p_v [Pa].
    pub p_v: f64,
}

impl Windkessel3 {
    /// One Crank–Nicolson step of the capacitor pressure `pc` [Pa] over `dt` [s] with end flow
    /// `q_old` [m³/s] at its start: (α [Pa], γ [Pa·s/m³]) with Pc(t + dt) = α + γ Q(t + dt).
    pub fn affine(&self, pc: f64, q_old: f64, dt: f64) -> (f64, f64) {
        let (r2, c, p_v) = (self.r2, self.c, self.p_v);
        let k = dt / (2.0 * c * r2);
        let alpha = (pc * (1.0 - k) + dt / (2.0 * c) * q_old + 2.0 * k * p_v) / (1.0 + k);
        let gamma = dt / (2.0 * c) / (1.0 + k);
        (alpha, gamma)
    }
}

impl OutletModel for Windkessel3 {
    fn what(&self) -> &'static str {
        "windkessel"
    }

    fn validate(&self) -> Result<(), FieldError> {
        non_negative("outlet.r1", self.r1)?;
        positive("outlet.r2", self.r2)?;
        positive("outlet.c", self.c)?;
        finite("outlet.p_v", self.p_v)
    }

    fn solve_explicit(
        &self,
        e: &End,
        step: &OutletStep,
        mem: &mut OutletMemory,
        rho: f64,
    ) -> Option<(f64, f64)> {
        // Crank–Nicolson for C dPc/dt = Q − (Pc − Pv)/R2, solved together with the
        // characteristic: Pc(n+1) = α + γ Q(n+1), so p − (R1 + γ) Q = α.
        let (alpha, gamma) = self.affine(mem.pc, step.q_old, step.dt);
        let (a, u) = outlet_resistance(
            e.w,
            e.a0,
            e.beta,
            rho,
            e.p_ext,
            alpha,
            self.r1 + gamma,
            e.a_guess,
        )?;
        mem.pc = alpha + gamma * a * u;
        Some((a, u))
    }

    fn box_step(&self, step: &OutletStep, mem: &OutletMemory, _beta: f64, _rho: f64) -> BoxOutlet {
        let (alpha, gamma) = self.affine(mem.pc, step.q_old, step.dt);
        BoxOutlet {
            law: OutletLaw::Pressure {
                alpha,
                r: self.r1 + gamma,
            },
            capacitor: [alpha, gamma, 0.0, 0.0],
            p_im: 0.0,
        }
    }

    fn box_finish(&self, out: &BoxOutlet, q: f64, mem: &mut OutletMemory) {
        let c = out.capacitor;
        mem.pc = c[0] + c[1] * q;
    }
}
