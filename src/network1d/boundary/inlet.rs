//! The inlet condition at the root node ([`Inlet`]): a prescribed flow (table, file or Gaussian
//! pulse) or pressure (table or the seed's sigmoid pulse), evaluated at each step's end time
//! ([`InletValue`], or the value a coupled heart model sets).
//!
//! Explicit: with the outgoing characteristic W2 at the inlet end, a flow gives the area by
//! Newton on `A·(W2 + 4c(A)) = Q` ([`area_for_flow`]) and a pressure gives it by the tube law
//! ([`InletValue::solve_explicit`]). Box: the prescribed value linearised at the iterate
//! ([`InletValue::relation`]).

use serde::{Deserialize, Serialize};

use super::{End, EndPoint, Waveform};
use crate::network1d::tube;
use crate::units::MMHG_PA;

/// A smoothly gated aortic pressure pulse (the seed's sigmoid inlet, Fig. 2):
/// `p(τ) = p_d + (p_s − p_d)·σ((τ − t_on)/k_on)·σ((t_off − τ)/k_off) + p_n·exp(−((τ − t_n)/w_n)²)`,
/// with τ the time within the period and σ(z) = 1/(1 + e^(−z)). The defaults give a 120/80 mmHg
/// waveform at 60 beats/min with a 0.3 s systole and a small dicrotic wave.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SigmoidPressure {
    /// Period T [s], > 0 (default 1.0).
    pub period: f64,
    /// Diastolic pressure p_d [Pa] (default 80 mmHg).
    pub diastolic: f64,
    /// Systolic pressure p_s [Pa] (default 120 mmHg), ≥ p_d.
    pub systolic: f64,
    /// Systolic upstroke time t_on [s] (default 0.08).
    pub t_on: f64,
    /// Upstroke time scale k_on [s], > 0 (default 0.015).
    pub k_on: f64,
    /// End-systole time t_off [s] (default 0.33).
    pub t_off: f64,
    /// Relaxation time scale k_off [s], > 0 (default 0.03).
    pub k_off: f64,
    /// Dicrotic wave amplitude p_n [Pa] (default 4 mmHg).
    pub notch_amplitude: f64,
    /// Dicrotic wave time t_n [s] (default 0.42).
    pub notch_time: f64,
    /// Dicrotic wave width w_n [s], > 0 (default 0.04).
    pub notch_width: f64,
}

impl Default for SigmoidPressure {
    fn default() -> Self {
        SigmoidPressure {
            period: 1.0,
            diastolic: 80.0 * MMHG_PA,
            systolic: 120.0 * MMHG_PA,
            t_on: 0.08,
            k_on: 0.015,
            t_off: 0.33,
            k_off: 0.03,
            notch_amplitude: 4.0 * MMHG_PA,
            notch_time: 0.42,
            notch_width: 0.04,
        }
    }
}

impl SigmoidPressure {
    /// The systolic gate σ((τ − t_on)/k_on)·σ((t_off − τ)/k_off) in [0, 1] at time `t` [s]: the
    /// ejection phase (≈ 1 from t_on to t_off, ≈ 0 in diastole).
    pub fn systolic_gate(&self, t: f64) -> f64 {
        let tau = t.rem_euclid(self.period);
        let sig = |z: f64| 1.0 / (1.0 + (-z).exp());
        sig((tau - self.t_on) / self.k_on) * sig((self.t_off - tau) / self.k_off)
    }

    /// Pressure [Pa] at time `t` [s].
    pub fn eval(&self, t: f64) -> f64 {
        let tau = t.rem_euclid(self.period);
        let gate = self.systolic_gate(t);
        let notch =
            self.notch_amplitude * (-((tau - self.notch_time) / self.notch_width).powi(2)).exp();
        self.diastolic + (self.systolic - self.diastolic) * gate + notch
    }
}

/// Inlet condition at the root node.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Inlet {
    /// Prescribed volume flow from a periodic table (t [s], Q [m³/s]).
    Flow {
        /// The flow waveform.
        waveform: Waveform,
    },
    /// Prescribed volume flow from a two-column file (t [s], Q [m³/s], openBF format); the path is
    /// relative to the network file. Resolved to [`Inlet::Flow`] when the file is loaded.
    FlowFile {
        /// Path of the two-column file.
        file: String,
    },
    /// Prescribed pressure from a periodic table (t [s], p [Pa]).
    Pressure {
        /// The pressure waveform.
        waveform: Waveform,
    },
    /// Prescribed pressure from the sigmoid-gated pulse.
    SigmoidPressure(SigmoidPressure),
    /// A single Gaussian flow pulse `Q(t) = q_peak exp(−((t − t_peak)/width)²)` (not periodic;
    /// Boileau 2015 case 1). `period` only sets the cycle length used for sampling.
    GaussianFlow {
        /// Peak flow [m³/s].
        q_peak: f64,
        /// Time of the peak [s].
        t_peak: f64,
        /// Width [s], > 0.
        width: f64,
        /// Cycle length for sampling and reporting [s], > 0.
        period: f64,
    },
}

/// What an inlet prescribes at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum InletValue {
    /// Volume flow [m³/s].
    Flow(f64),
    /// Pressure [Pa].
    Pressure(f64),
}

impl Inlet {
    /// The prescribed value at time `t` [s]. A `FlowFile` inlet must have been resolved.
    pub fn value(&self, t: f64) -> InletValue {
        match self {
            Inlet::Flow { waveform } => InletValue::Flow(waveform.eval(t)),
            Inlet::Pressure { waveform } => InletValue::Pressure(waveform.eval(t)),
            Inlet::SigmoidPressure(s) => InletValue::Pressure(s.eval(t)),
            Inlet::GaussianFlow {
                q_peak,
                t_peak,
                width,
                ..
            } => InletValue::Flow(q_peak * (-((t - t_peak) / width).powi(2)).exp()),
            Inlet::FlowFile { .. } => InletValue::Flow(0.0),
        }
    }

    /// Cardiac period [s].
    pub fn period(&self) -> f64 {
        match self {
            Inlet::Flow { waveform } | Inlet::Pressure { waveform } => waveform.period(),
            Inlet::SigmoidPressure(s) => s.period,
            Inlet::GaussianFlow { period, .. } => *period,
            Inlet::FlowFile { .. } => f64::NAN,
        }
    }
}

impl InletValue {
    /// Explicit schemes: the inlet end's state (A [m²], u [m/s]) from its outgoing
    /// characteristic `e` (W2); `None` if there is no solution.
    pub fn solve_explicit(&self, e: &End, rho: f64) -> Option<(f64, f64)> {
        match *self {
            InletValue::Flow(qin) => {
                let a = area_for_flow(qin, e.w, 1.0, e.beta, rho, e.a_guess)?;
                Some((a, qin / a))
            }
            InletValue::Pressure(p) => {
                let a = tube::area_at_pressure(p - e.p_ext, e.a0, e.beta)?;
                Some((a, e.w + 4.0 * tube::wave_speed(a, e.beta, rho)))
            }
        }
    }

    /// Box scheme: the prescribed value linearised at the inlet end's iterate `e`, as the
    /// scaled relation [r_A, r_Q, γ] with r_A δÂ + r_Q δQ̂ = γ (flow: exact; pressure: scaled by
    /// the end's β√A0).
    pub fn relation(&self, e: &EndPoint) -> [f64; 3] {
        let (sa, sq) = (e.scale_a, e.scale_q);
        match *self {
            InletValue::Flow(q) => [0.0, 1.0, -(e.q - q) / sq],
            InletValue::Pressure(p) => {
                let (a0, b) = (e.a0, e.beta);
                let pa = e.p_ext + tube::transmural_pressure(e.a, a0, b);
                let dp = b / (2.0 * e.a.sqrt());
                let ps = b * a0.sqrt();
                [dp * sa / ps, 0.0, -(pa - p) / ps]
            }
        }
    }
}

/// Solves for the end area [m²] where the flow `A·u(A)` equals `q` [m³/s] with
/// `u = w + 4 s c(A)` (`s = +1` at an inlet where W2 = `w` is known, −1 at an outlet where W1 is).
/// Returns `None` if Newton fails.
pub fn area_for_flow(q: f64, w: f64, s: f64, beta: f64, rho: f64, a_guess: f64) -> Option<f64> {
    let mut a = a_guess;
    for _ in 0..50 {
        let c = tube::wave_speed(a, beta, rho);
        let f = a * (w + 4.0 * s * c) - q;
        let df = w + 5.0 * s * c;
        if df == 0.0 || !df.is_finite() {
            return None;
        }
        let mut da = -f / df;
        // keep the area positive: at most halve it per iteration
        if a + da <= 0.5 * a {
            da = -0.5 * a;
        }
        a += da;
        if da.abs() <= 1e-13 * a {
            return Some(a);
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The default sigmoid pulse spans 80–120 mmHg (+ the dicrotic wave) as documented.
    #[test]
    fn sigmoid_defaults_are_physiological() {
        let s = SigmoidPressure::default();
        let (mut lo, mut hi) = (f64::MAX, f64::MIN);
        for k in 0..1000 {
            let p = s.eval(k as f64 * 1e-3) / MMHG_PA;
            lo = lo.min(p);
            hi = hi.max(p);
        }
        assert!((lo - 80.0).abs() < 0.5, "{lo}");
        assert!((hi - 120.0).abs() < 1.0, "{hi}");
    }

    /// The explicit inlet solves against their definitions: a prescribed flow is carried with
    /// the outgoing characteristic W2 = u − 4c unchanged (closed form), a prescribed pressure
    /// gives the tube law's area; and at a steady state (the end already at the prescribed
    /// value) the box relation asks for no update.
    #[test]
    fn inlet_solves_meet_their_definitions() {
        let (a0, rho) = (1e-4, 1060.0);
        let b = tube::beta(4e5, 1e-3, a0);
        let (_, w2) = tube::characteristics(1.05 * a0, 0.1, b, rho);
        let e = End {
            w: w2,
            sign: -1.0,
            a0,
            beta: b,
            p_ext: 200.0,
            a_guess: a0,
        };
        let (a, u) = InletValue::Flow(2e-5).solve_explicit(&e, rho).unwrap();
        assert!((a * u - 2e-5).abs() < 1e-18);
        let (_, w2n) = tube::characteristics(a, u, b, rho);
        assert!((w2n - w2).abs() < 1e-12 * w2.abs());
        let (a, u) = InletValue::Pressure(9000.0)
            .solve_explicit(&e, rho)
            .unwrap();
        assert!((200.0 + tube::transmural_pressure(a, a0, b) - 9000.0).abs() < 1e-9);
        let (_, w2n) = tube::characteristics(a, u, b, rho);
        assert!((w2n - w2).abs() < 1e-12 * w2.abs());
        let at = |a: f64, q: f64| EndPoint {
            a,
            q,
            a0,
            beta: b,
            p_ext: 200.0,
            scale_a: a0,
            scale_q: 1e-4,
        };
        assert_eq!(InletValue::Flow(2e-5).relation(&at(a, 2e-5))[2], 0.0);
        let r = InletValue::Pressure(9000.0).relation(&at(a, 0.0));
        assert!(r[2].abs() < 1e-12 && r[1] == 0.0 && r[0] > 0.0);
    }

    /// The scalar Newton solve for the inlet area satisfies its defining equation.
    #[test]
    fn area_for_flow_satisfies_its_equation() {
        let (a0, rho) = (1e-4, 1060.0);
        let b = tube::beta(4e5, 1e-3, a0);
        let w2 = -4.0 * tube::wave_speed(a0, b, rho);
        let a = area_for_flow(1e-4, w2, 1.0, b, rho, a0).unwrap();
        let u = w2 + 4.0 * tube::wave_speed(a, b, rho);
        assert!((a * u - 1e-4).abs() < 1e-15);
    }
}
