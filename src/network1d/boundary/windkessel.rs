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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::network1d::tube;

    const RHO: f64 = 1060.0;

    fn model() -> Windkessel3 {
        Windkessel3 {
            r1: 2e8,
            r2: 3e9,
            c: 1e-10,
            p_v: 600.0,
        }
    }

    /// Steady state against its closed form: with a constant inflow Q the capacitor settles at
    /// Pc = p_v + R2 Q and the end pressure at p_v + (R1 + R2) Q. Repeated explicit steps whose
    /// outgoing characteristic carries that flow reach both (and the box scheme's affine step
    /// keeps Pc = p_v + R2 Q exactly in steady state).
    #[test]
    fn explicit_steps_reach_the_steady_state() {
        let wk = model();
        let a0 = 2e-5;
        let b = tube::beta(6e5, 5e-4, a0);
        let q = 1e-6;
        let p_end = wk.p_v + (wk.r1 + wk.r2) * q;
        let a = tube::area_at_pressure(p_end, a0, b).unwrap();
        let (w1, _) = tube::characteristics(a, q / a, b, RHO);
        let e = End {
            w: w1,
            sign: 1.0,
            a0,
            beta: b,
            p_ext: 0.0,
            a_guess: a0,
        };
        let mut mem = OutletMemory {
            pc: 0.0,
            pc2: 0.0,
            p_im: 0.0,
        };
        let mut q_old = 0.0;
        let (mut an, mut un) = (0.0, 0.0);
        // 30 s: a hundred time constants R2·C
        for _ in 0..3000 {
            let step = OutletStep {
                dt: 1e-2,
                t1: 0.0,
                q_old,
                p_im_override: None,
                a_ref: a0,
            };
            (an, un) = wk.solve_explicit(&e, &step, &mut mem, RHO).unwrap();
            q_old = an * un;
        }
        let pc = wk.p_v + wk.r2 * q;
        assert!((mem.pc / pc - 1.0).abs() < 1e-9, "Pc {} vs {pc}", mem.pc);
        assert!((an / a - 1.0).abs() < 1e-9 && (un * an / q - 1.0).abs() < 1e-7);
        let (alpha, gamma) = wk.affine(pc, q, 1e-3);
        assert!((alpha + gamma * q - pc).abs() < 1e-9 * pc);
    }

    /// The explicit and the box scheme's steps use one Crank–Nicolson update: from the same
    /// memory and flow they give the same capacitor pressure (the law the box iteration solves,
    /// p = α + (R1 + γ)Q, is the one the explicit solve satisfies).
    #[test]
    fn box_step_matches_the_explicit_update() {
        let wk = model();
        let step = OutletStep {
            dt: 2e-3,
            t1: 0.4,
            q_old: 2e-6,
            p_im_override: None,
            a_ref: 1e-5,
        };
        let mut mem = OutletMemory {
            pc: 9000.0,
            pc2: 0.0,
            p_im: 0.0,
        };
        let out = wk.box_step(&step, &mem, 1.0, RHO);
        let OutletLaw::Pressure { alpha, r } = out.law else {
            panic!("a pressure law")
        };
        let (a_cn, g_cn) = wk.affine(9000.0, 2e-6, 2e-3);
        assert_eq!((alpha, r), (a_cn, wk.r1 + g_cn));
        wk.box_finish(&out, 1.5e-6, &mut mem);
        // Crank–Nicolson by hand: C (P1 − P0)/Δt = (Q0 + Q1)/2 − ((P0 + P1)/2 − p_v)/R2
        let (p0, q0, q1, dt) = (9000.0, 2e-6, 1.5e-6, 2e-3);
        let lhs = wk.c * (mem.pc - p0) / dt;
        let rhs = 0.5 * (q0 + q1) - (0.5 * (p0 + mem.pc) - wk.p_v) / wk.r2;
        assert!((lhs - rhs).abs() < 1e-12 * q0, "{lhs} vs {rhs}");
    }
}
