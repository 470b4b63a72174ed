//! The open-loop coronary bed of Kim et al. (2010): `p —R_a— P1 (C_a to ground) —R_am— P2
//! (C_im to P_im(t)) —R_v— p_v`, with the intramyocardial pressure P_im from a periodic table or
//! set by a coupled heart model.
//!
//! The two capacitors are stepped by Crank–Nicolson, affine in the new end flow Q
//! ([`Coronary::step_affine_dpim`]): P1(n+1) = α1 + γ1 Q, so over the step the end sees a
//! resistance R_a + γ1 to the pressure α1 (the pressure law of [`super::resistance`]); P_im enters
//! through its change over the step. Explicit: the end state from that law and the
//! characteristic, then P1, P2 from the new flow. Box: the law for the Newton iteration, P1, P2
//! from the converged flow.

use serde::{Deserialize, Serialize};

use super::resistance::outlet_resistance;
use super::{
    finite, non_negative, positive, BoxOutlet, End, FieldError, OutletLaw, OutletMemory,
    OutletModel, OutletStep, Waveform,
};

/// Parameters of the open-loop coronary outlet (Kim et al. 2010).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Coronary {
    /// Proximal arterial resistance R_a [Pa·s/m³], ≥ 0.
    pub ra: f64,
    /// Microcirculation arterial resistance R_am [Pa·s/m³], > 0.
    pub ram: f64,
    /// Venous resistance R_v (+ R_vm) [Pa·s/m³], > 0.
    pub rv: f64,
    /// Arterial compliance C_a [m³/Pa], > 0.
    pub ca: f64,
    /// Intramyocardial compliance C_im [m³/Pa], > 0.
    pub cim: f64,
    /// Venous pressure p_v [Pa] (default 0).
    #[serde(default)]
    pub p_v: f64,
    /// Intramyocardial pressure P_im(t) [Pa], periodic table (default: none, 0 Pa).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p_im: Option<Waveform>,
}

impl Coronary {
    /// P_im [Pa] at time `t` [s].
    pub fn p_im(&self, t: f64) -> f64 {
        self.p_im.as_ref().map_or(0.0, |w| w.eval(t))
    }

    /// One Crank–Nicolson step of the two capacitor pressures x = (P1, P2) [Pa] from `t` to
    /// `t + dt` with inflow `q_old` at t and an unknown inflow Q at t + dt: returns (α, γ) with
    /// x(t + dt) = α + γ Q, both linear in Q because the circuit is linear.
    pub fn step_affine(&self, x: [f64; 2], q_old: f64, t: f64, dt: f64) -> ([f64; 2], [f64; 2]) {
        self.step_affine_dpim(x, q_old, dt, self.p_im(t + dt) - self.p_im(t))
    }

    /// [`Coronary::step_affine`] with the change of P_im over the step, `dpim` [Pa], given
    /// (P_im driven from outside, e.g. by a heart model's ventricular pressure).
    pub fn step_affine_dpim(
        &self,
        x: [f64; 2],
        q_old: f64,
        dt: f64,
        dpim: f64,
    ) -> ([f64; 2], [f64; 2]) {
        use nalgebra::{Matrix2, Vector2};
        let (gam, gv) = (1.0 / self.ram, 1.0 / self.rv);
        let j = Matrix2::new(
            -gam / self.ca,
            gam / self.ca,
            gam / self.cim,
            -(gam + gv) / self.cim,
        );
        let src = Vector2::new(0.0, gv * self.p_v / self.cim);
        let x = Vector2::new(x[0], x[1]);
        let lhs = Matrix2::identity() - j * (0.5 * dt);
        let rhs = x
            + (j * x + Vector2::new(q_old / self.ca, 0.0) + src * 2.0) * (0.5 * dt)
            + Vector2::new(0.0, dpim);
        let inv = lhs
            .try_inverse()
            .expect("I − Δt/2 J is regular for positive R and C");
        let a = inv * rhs;
        let g = inv * Vector2::new(0.5 * dt / self.ca, 0.0);
        ([a[0], a[1]], [g[0], g[1]])
    }
}

impl OutletModel for Coronary {
    fn what(&self) -> &'static str {
        "coronary"
    }

    fn validate(&self) -> Result<(), FieldError> {
        for (field, x) in [
            ("outlet.ram", self.ram),
            ("outlet.rv", self.rv),
            ("outlet.ca", self.ca),
            ("outlet.cim", self.cim),
        ] {
            positive(field, x)?;
        }
        non_negative("outlet.ra", self.ra)?;
        finite("outlet.p_v", self.p_v)?;
        if let Some(w) = &self.p_im {
            w.validate()
                .map_err(|e| FieldError::new("outlet.p_im", e.to_string()))?;
        }
        Ok(())
    }

    fn solve_explicit(
        &self,
        e: &End,
        step: &OutletStep,
        mem: &mut OutletMemory,
        rho: f64,
    ) -> Option<(f64, f64)> {
        // Crank–Nicolson for the two capacitors, affine in the new inflow Q:
        // P1(n+1) = α + γ Q, so p − (R_a + γ) Q = α
        let q_old = step.q_old;
        let x = [mem.pc, mem.pc2];
        let p_im = step.p_im_override.unwrap_or_else(|| self.p_im(step.t1));
        let (alpha, gamma) = self.step_affine_dpim(x, q_old, step.dt, p_im - mem.p_im);
        mem.p_im = p_im;
        let (a, u) = outlet_resistance(
            e.w,
            e.a0,
            e.beta,
            rho,
            e.p_ext,
            alpha[0],
            self.ra + gamma[0],
            e.a_guess,
        )?;
        let q = a * u;
        mem.pc = alpha[0] + gamma[0] * q;
        mem.pc2 = alpha[1] + gamma[1] * q;
        Some((a, u))
    }

    fn box_step(&self, step: &OutletStep, mem: &OutletMemory, _beta: f64, _rho: f64) -> BoxOutlet {
        let p_im = step.p_im_override.unwrap_or_else(|| self.p_im(step.t1));
        let (alpha, gamma) =
            self.step_affine_dpim([mem.pc, mem.pc2], step.q_old, step.dt, p_im - mem.p_im);
        BoxOutlet {
            law: OutletLaw::Pressure {
                alpha: alpha[0],
                r: self.ra + gamma[0],
            },
            capacitor: [alpha[0], gamma[0], alpha[1], gamma[1]],
            p_im,
        }
    }

    fn box_finish(&self, out: &BoxOutlet, q: f64, mem: &mut OutletMemory) {
        let c = out.capacitor;
        mem.pc = c[0] + c[1] * q;
        mem.pc2 = c[2] + c[3] * q;
        mem.p_im = out.p_im;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::network1d::tube;

    /// Kim 2010 coronary bed: the Crank–Nicolson step with a prescribed inflow Q(t) and a
    /// sinusoidal P_im(t) agrees with an independent fine-step RK4 integration of the same circuit
    /// (second method), and its error falls ∝ Δt².
    #[test]
    fn coronary_step_matches_rk4() {
        let n = 200;
        let t: Vec<f64> = (0..=n).map(|k| k as f64 / n as f64).collect();
        let v: Vec<f64> = t
            .iter()
            .map(|t| 4000.0 * (2.0 * std::f64::consts::PI * t).sin().max(0.0))
            .collect();
        let k = Coronary {
            ra: 1e9,
            ram: 1.6e9,
            rv: 5e8,
            ca: 5e-12,
            cim: 4e-11,
            p_v: 500.0,
            p_im: Some(Waveform { t, v }),
        };
        let q = |t: f64| 1e-6 * (1.0 + 0.5 * (2.0 * std::f64::consts::PI * t).cos());
        let pim = |t: f64| k.p_im(t);
        // RK4 on x = (P1, P2); dP2/dt includes dP_im/dt (finite difference of the table)
        let f = |t: f64, x: [f64; 2]| {
            let i_am = (x[0] - x[1]) / k.ram;
            let dpim = (pim(t + 1e-7) - pim(t - 1e-7)) / 2e-7;
            [
                (q(t) - i_am) / k.ca,
                (i_am - (x[1] - k.p_v) / k.rv) / k.cim + dpim,
            ]
        };
        let rk4 = |h: f64| {
            let mut x = [8000.0, 6000.0];
            let mut t = 0.0;
            while t < 0.5 - 1e-12 {
                let k1 = f(t, x);
                let k2 = f(
                    t + h / 2.0,
                    [x[0] + h / 2.0 * k1[0], x[1] + h / 2.0 * k1[1]],
                );
                let k3 = f(
                    t + h / 2.0,
                    [x[0] + h / 2.0 * k2[0], x[1] + h / 2.0 * k2[1]],
                );
                let k4 = f(t + h, [x[0] + h * k3[0], x[1] + h * k3[1]]);
                for i in 0..2 {
                    x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
                }
                t += h;
            }
            x
        };
        let reference = rk4(2e-6);
        let cn = |dt: f64| {
            let mut x = [8000.0, 6000.0];
            let steps = (0.5 / dt).round() as usize;
            for s in 0..steps {
                let t = s as f64 * dt;
                let (a, g) = k.step_affine(x, q(t), t, dt);
                let qn = q(t + dt);
                x = [a[0] + g[0] * qn, a[1] + g[1] * qn];
            }
            x
        };
        let e1 = (cn(1e-4)[0] - reference[0]).abs();
        let e2 = (cn(5e-5)[0] - reference[0]).abs();
        assert!(e2 < 1e-3 * reference[0].abs(), "{e2} vs {}", reference[0]);
        assert!(e1 / e2 > 3.0, "order: {e1} {e2}");
    }

    /// Steady state against its closed form: with a constant inflow Q and constant P_im the
    /// capacitors settle at P2 = p_v + R_v Q, P1 = P2 + R_am Q and the end pressure at
    /// P1 + R_a Q. Repeated explicit steps whose outgoing characteristic carries that flow reach
    /// all three; a box step from the steady memory keeps it.
    #[test]
    fn explicit_steps_reach_the_steady_state() {
        let k = Coronary {
            ra: 1e9,
            ram: 1.6e9,
            rv: 5e8,
            ca: 5e-12,
            cim: 4e-11,
            p_v: 500.0,
            p_im: None,
        };
        let rho = 1060.0;
        let a0 = 4e-6;
        let b = tube::beta(8e5, 3e-4, a0);
        let q = 1e-6;
        let (p2, p1) = (k.p_v + k.rv * q, k.p_v + (k.rv + k.ram) * q);
        let p_end = p1 + k.ra * q;
        let a = tube::area_at_pressure(p_end, a0, b).unwrap();
        let (w1, _) = tube::characteristics(a, q / a, b, rho);
        let e = End {
            w: w1,
            sign: 1.0,
            a0,
            beta: b,
            p_ext: 0.0,
            a_guess: a0,
        };
        let mut mem = OutletMemory::default();
        let mut q_old = 0.0;
        // 30 s: hundreds of the circuit's time constants
        for s in 0..3000 {
            let step = OutletStep {
                dt: 1e-2,
                t1: (s + 1) as f64 * 1e-2,
                q_old,
                p_im_override: None,
                a_ref: a0,
            };
            let (an, un) = k.solve_explicit(&e, &step, &mut mem, rho).unwrap();
            q_old = an * un;
        }
        assert!((q_old / q - 1.0).abs() < 1e-9, "Q {q_old} vs {q}");
        assert!((mem.pc / p1 - 1.0).abs() < 1e-9, "P1 {} vs {p1}", mem.pc);
        assert!((mem.pc2 / p2 - 1.0).abs() < 1e-9, "P2 {} vs {p2}", mem.pc2);
        let step = OutletStep {
            dt: 2e-3,
            t1: 30.002,
            q_old: q,
            p_im_override: None,
            a_ref: a0,
        };
        let steady = OutletMemory {
            pc: p1,
            pc2: p2,
            p_im: 0.0,
        };
        let out = k.box_step(&step, &steady, b, rho);
        let OutletLaw::Pressure { alpha, r } = out.law else {
            panic!("a pressure law")
        };
        assert!((alpha + r * q - p_end).abs() < 1e-9 * p_end);
        let mut after = steady;
        k.box_finish(&out, q, &mut after);
        assert!((after.pc / p1 - 1.0).abs() < 1e-12 && (after.pc2 / p2 - 1.0).abs() < 1e-12);
    }
}
