//! Ventricular activation functions A(t) ∈ [0, 1]: the shape of the time-varying elastance
//! E(t) = E_min + (E_max − E_min)·A(t).
//!
//! Two laws, both as defined by svZeroDSolver's `ChamberElastanceInductor` activation functions
//! (so the cross-check compares one model, not two):
//!
//! - [`Activation::DoubleHill`] (svZeroDSolver `two_hill`): the "double Hill" fit of the
//!   normalised human elastance curve of Stergiopulos, Meister & Westerhof (1996,
//!   Am J Physiol 270:H2050), used by Mynard et al. (2012, Int J Numer Meth Biomed Eng 28:626):
//!   with s = (t − t_shift) mod T, g₁ = (s/τ₁)^m₁, g₂ = (s/τ₂)^m₂,
//!   A(t) = k · g₁/(1 + g₁) · 1/(1 + g₂), k chosen so that max A = 1 on one cycle.
//! - [`Activation::HalfCosine`] (svZeroDSolver `half_cosine`, after Kerckhoffs et al. 2007,
//!   Ann Biomed Eng 35:1): with s = max(0, (t mod T) − t_active),
//!   A(t) = ½(1 − cos(2π s / t_twitch)) for s ≤ t_twitch, 0 otherwise.

use serde::{Deserialize, Serialize};

/// The activation law of the ventricle (TOML: `[heart.ventricle.activation]` with
/// `type = "double_hill"` or `type = "half_cosine"`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum Activation {
    /// Double Hill function (Stergiopulos et al. 1996; Mynard et al. 2012).
    DoubleHill {
        /// Onset of contraction within the cycle t_shift [s], 0 ≤ t_shift < T.
        t_shift: f64,
        /// Contraction time constant τ₁ [s], > 0.
        tau_1: f64,
        /// Relaxation time constant τ₂ [s], > τ₁.
        tau_2: f64,
        /// Contraction steepness m₁ [-], > 0.
        m1: f64,
        /// Relaxation steepness m₂ [-], > 0.
        m2: f64,
    },
    /// Raised cosine of one twitch (Kerckhoffs et al. 2007; svZeroDSolver `half_cosine`).
    HalfCosine {
        /// Onset of contraction within the cycle t_active [s], 0 ≤ t_active < T.
        t_active: f64,
        /// Duration of the twitch t_twitch [s], 0 < t_twitch ≤ T − t_active.
        t_twitch: f64,
    },
}

impl Activation {
    /// The double Hill law with the time constants of Mynard et al. (2012, table 1, left
    /// ventricle) scaled to the period: τ₁ = 0.269 T, τ₂ = 0.452 T, m₁ = 1.32, m₂ = 27.4.
    pub fn mynard2012(period: f64) -> Self {
        Activation::DoubleHill {
            t_shift: 0.0,
            tau_1: 0.269 * period,
            tau_2: 0.452 * period,
            m1: 1.32,
            m2: 27.4,
        }
    }

    /// The un-normalised value at time `s` since onset (double Hill) or A itself (half cosine).
    fn raw(&self, s: f64) -> f64 {
        match *self {
            Activation::DoubleHill {
                tau_1,
                tau_2,
                m1,
                m2,
                ..
            } => {
                let g1 = (s / tau_1).powf(m1);
                let g2 = (s / tau_2).powf(m2);
                g1 / (1.0 + g1) / (1.0 + g2)
            }
            Activation::HalfCosine { t_twitch, .. } => {
                if s <= t_twitch {
                    0.5 - 0.5 * (2.0 * std::f64::consts::PI * s / t_twitch).cos()
                } else {
                    0.0
                }
            }
        }
    }

    /// Normalisation factor k of the double Hill law (1 for the half cosine): 1 / max over one
    /// period of the raw function, found by sampling at T/20 000 and refining the best sample
    /// by golden-section search (the raw function is unimodal).
    pub fn normalisation(&self, period: f64) -> f64 {
        match self {
            Activation::HalfCosine { .. } => 1.0,
            Activation::DoubleHill { .. } => {
                let n = 20_000;
                let h = period / n as f64;
                let mut best = 0;
                let mut best_v = 0.0;
                for i in 0..n {
                    let v = self.raw(i as f64 * h);
                    if v > best_v {
                        best_v = v;
                        best = i;
                    }
                }
                let (mut a, mut b) = ((best as f64 - 1.0).max(0.0) * h, (best as f64 + 1.0) * h);
                let g = 0.5 * (5f64.sqrt() - 1.0);
                for _ in 0..60 {
                    let c = b - g * (b - a);
                    let d = a + g * (b - a);
                    if self.raw(c) > self.raw(d) {
                        b = d;
                    } else {
                        a = c;
                    }
                }
                1.0 / self.raw(0.5 * (a + b)).max(best_v)
            }
        }
    }

    /// A(t) for absolute time `t` [s], cycle period `period` [s] and the normalisation `k` from
    /// [`Activation::normalisation`].
    pub fn value(&self, t: f64, period: f64, k: f64) -> f64 {
        let tc = t.rem_euclid(period);
        match *self {
            Activation::DoubleHill { t_shift, .. } => {
                k * self.raw((tc - t_shift).rem_euclid(period))
            }
            Activation::HalfCosine { t_active, .. } => self.raw((tc - t_active).max(0.0)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Half cosine: A = 0 before onset, ½ at a quarter twitch, 1 at half twitch, 0 after
    /// (the closed form).
    #[test]
    fn half_cosine_closed_form() {
        let a = Activation::HalfCosine {
            t_active: 0.1,
            t_twitch: 0.4,
        };
        let k = a.normalisation(0.8);
        assert_eq!(k, 1.0);
        assert_eq!(a.value(0.05, 0.8, k), 0.0);
        assert!((a.value(0.2, 0.8, k) - 0.5).abs() < 1e-12);
        assert!((a.value(0.3, 0.8, k) - 1.0).abs() < 1e-12);
        assert_eq!(a.value(0.6, 0.8, k), 0.0);
        // periodic
        assert!((a.value(0.3 + 3.0 * 0.8, 0.8, k) - 1.0).abs() < 1e-9);
    }

    /// Double Hill: the normalised maximum is 1 (checked against a dense independent sampling at
    /// T/10⁶), A ≥ 0, and the peak falls at the stationary point of the raw function.
    #[test]
    fn double_hill_normalised_to_one() {
        let t = 0.8;
        let a = Activation::mynard2012(t);
        let k = a.normalisation(t);
        let mut max = 0.0f64;
        for i in 0..1_000_000 {
            let v = a.value(i as f64 * t / 1e6, t, k);
            assert!(v >= 0.0);
            max = max.max(v);
        }
        assert!((max - 1.0).abs() < 1e-9, "{max}");
        // Peak of elastance at ~0.3 s for T = 0.8 s (Stergiopulos 1996: t_peak/T ≈ 0.37).
        let t_peak = (0..8000)
            .map(|i| i as f64 * 1e-4)
            .max_by(|x, y| a.value(*x, t, k).total_cmp(&a.value(*y, t, k)))
            .unwrap();
        assert!((0.25..0.35).contains(&t_peak), "{t_peak}");
    }
}
