//! Blood rheology: apparent viscosity μ(γ̇) and its derivative for the Newton Jacobian.
//!
//! Defaults are the canonical set of `shared/reference/rheology.md` (copied into the case-file
//! documentation): the power-law and Casson viscosities are clipped to [1e-4, 0.056] Pa·s — the
//! reference regularisation. Casson may instead use the Papanastasiou regularisation
//! (`papanastasiou_m` > 0), whose results must be shown independent of m.

use serde::{Deserialize, Serialize};

/// A blood model with its parameters (SI).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "rheology", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Rheology {
    /// Constant viscosity.
    Newtonian {
        /// Dynamic viscosity μ [Pa·s] (default 0.00345).
        mu: f64,
    },
    /// μ = k γ̇^(n−1), clipped.
    PowerLaw {
        /// Consistency k [Pa·sⁿ] (default 0.017).
        k: f64,
        /// Flow index n (default 0.708).
        n: f64,
        /// Lower clip [Pa·s] (default 1e-4).
        mu_min: f64,
        /// Upper clip [Pa·s] (default 0.056).
        mu_max: f64,
    },
    /// μ = μ∞ + (μ0 − μ∞)[1 + (λγ̇)^a]^((n−1)/a).
    CarreauYasuda {
        /// Zero-shear viscosity μ0 [Pa·s] (default 0.056).
        mu0: f64,
        /// Infinite-shear viscosity μ∞ [Pa·s] (default 0.00345).
        mu_inf: f64,
        /// Time constant λ [s] (default 1.902).
        lambda: f64,
        /// Power index n (default 0.22).
        n: f64,
        /// Yasuda exponent a (default 1.25).
        a: f64,
    },
    /// μ = (√(τy/γ̇) + √μp)², clipped (or Papanastasiou-regularised).
    Casson {
        /// Yield stress τy [Pa] (default 0.0056).
        tau_y: f64,
        /// Plastic viscosity μp [Pa·s] (default 0.00345).
        mu_p: f64,
        /// Lower clip [Pa·s] (default 1e-4).
        mu_min: f64,
        /// Upper clip [Pa·s] (default 0.056).
        mu_max: f64,
        /// Papanastasiou parameter m [s] (0 = the clipped reference form; else ≥ 100).
        papanastasiou_m: f64,
    },
}

impl Default for Rheology {
    fn default() -> Self {
        Rheology::newtonian()
    }
}

/// A rheology parameter outside its range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("blood.{field} must be {constraint}, got {value}")]
pub struct RheologyError {
    /// The field.
    pub field: &'static str,
    /// The constraint.
    pub constraint: &'static str,
    /// Its value.
    pub value: f64,
}

impl Rheology {
    /// Newtonian with the canonical μ = 0.00345 Pa·s.
    pub fn newtonian() -> Self {
        Rheology::Newtonian { mu: 0.00345 }
    }
    /// Power law with the canonical parameters.
    pub fn power_law() -> Self {
        Rheology::PowerLaw {
            k: 0.017,
            n: 0.708,
            mu_min: 1e-4,
            mu_max: 0.056,
        }
    }
    /// Carreau–Yasuda with the canonical parameters.
    pub fn carreau_yasuda() -> Self {
        Rheology::CarreauYasuda {
            mu0: 0.056,
            mu_inf: 0.00345,
            lambda: 1.902,
            n: 0.22,
            a: 1.25,
        }
    }
    /// Casson with the canonical parameters (clipped form).
    pub fn casson() -> Self {
        Rheology::Casson {
            tau_y: 0.0056,
            mu_p: 0.00345,
            mu_min: 1e-4,
            mu_max: 0.056,
            papanastasiou_m: 0.0,
        }
    }
    /// The canonical model of a name: newtonian | power-law | carreau-yasuda | casson.
    pub fn by_name(name: &str) -> Option<Self> {
        match name {
            "newtonian" => Some(Self::newtonian()),
            "power-law" => Some(Self::power_law()),
            "carreau-yasuda" => Some(Self::carreau_yasuda()),
            "casson" => Some(Self::casson()),
            _ => None,
        }
    }

    /// Model name as in the case file.
    pub fn name(&self) -> &'static str {
        match self {
            Rheology::Newtonian { .. } => "newtonian",
            Rheology::PowerLaw { .. } => "power-law",
            Rheology::CarreauYasuda { .. } => "carreau-yasuda",
            Rheology::Casson { .. } => "casson",
        }
    }

    /// Checks every parameter.
    pub fn validate(&self) -> Result<(), RheologyError> {
        let pos = |field, value: f64| {
            if value > 0.0 && value.is_finite() {
                Ok(())
            } else {
                Err(RheologyError {
                    field,
                    constraint: "positive",
                    value,
                })
            }
        };
        let clip = |lo: f64, hi: f64| {
            pos("mu_min", lo)?;
            if hi > lo && hi.is_finite() {
                Ok(())
            } else {
                Err(RheologyError {
                    field: "mu_max",
                    constraint: "greater than mu_min",
                    value: hi,
                })
            }
        };
        match *self {
            Rheology::Newtonian { mu } => pos("mu", mu),
            Rheology::PowerLaw {
                k,
                n,
                mu_min,
                mu_max,
            } => {
                pos("k", k)?;
                pos("n", n)?;
                clip(mu_min, mu_max)
            }
            Rheology::CarreauYasuda {
                mu0,
                mu_inf,
                lambda,
                n,
                a,
            } => {
                pos("mu0", mu0)?;
                pos("mu_inf", mu_inf)?;
                pos("lambda", lambda)?;
                pos("n", n)?;
                pos("a", a)
            }
            Rheology::Casson {
                tau_y,
                mu_p,
                mu_min,
                mu_max,
                papanastasiou_m,
            } => {
                pos("tau_y", tau_y)?;
                pos("mu_p", mu_p)?;
                clip(mu_min, mu_max)?;
                if papanastasiou_m == 0.0 || papanastasiou_m >= 100.0 {
                    Ok(())
                } else {
                    Err(RheologyError {
                        field: "papanastasiou_m",
                        constraint: "0 (clipped form) or ≥ 100 s",
                        value: papanastasiou_m,
                    })
                }
            }
        }
    }

    /// The model with its apparent viscosity multiplied by `s` > 0 at every shear rate: every
    /// viscosity parameter (and the clips) and Casson's yield stress times `s`; the shear-rate
    /// parameters (λ, n, a, m) unchanged.
    pub fn scaled(&self, s: f64) -> Self {
        match *self {
            Rheology::Newtonian { mu } => Rheology::Newtonian { mu: mu * s },
            Rheology::PowerLaw {
                k,
                n,
                mu_min,
                mu_max,
            } => Rheology::PowerLaw {
                k: k * s,
                n,
                mu_min: mu_min * s,
                mu_max: mu_max * s,
            },
            Rheology::CarreauYasuda {
                mu0,
                mu_inf,
                lambda,
                n,
                a,
            } => Rheology::CarreauYasuda {
                mu0: mu0 * s,
                mu_inf: mu_inf * s,
                lambda,
                n,
                a,
            },
            Rheology::Casson {
                tau_y,
                mu_p,
                mu_min,
                mu_max,
                papanastasiou_m,
            } => Rheology::Casson {
                tau_y: tau_y * s,
                mu_p: mu_p * s,
                mu_min: mu_min * s,
                mu_max: mu_max * s,
                papanastasiou_m,
            },
        }
    }

    /// Viscosity at high shear [Pa·s] (used for the Reynolds number and the Womersley inlet).
    pub fn mu_reference(&self) -> f64 {
        match *self {
            Rheology::Newtonian { mu } => mu,
            Rheology::PowerLaw {
                k,
                n,
                mu_min,
                mu_max,
            } => (k * 100f64.powf(n - 1.0)).clamp(mu_min, mu_max),
            Rheology::CarreauYasuda { mu_inf, .. } => mu_inf,
            Rheology::Casson { mu_p, .. } => mu_p,
        }
    }

    /// Apparent viscosity μ [Pa·s] and dμ/dγ̇ [Pa·s²] at shear rate γ̇ [1/s].
    #[inline]
    pub fn viscosity(&self, gamma: f64) -> (f64, f64) {
        let g = gamma.max(1e-12);
        match *self {
            Rheology::Newtonian { mu } => (mu, 0.0),
            Rheology::PowerLaw {
                k,
                n,
                mu_min,
                mu_max,
            } => {
                let mu = k * g.powf(n - 1.0);
                if mu > mu_max {
                    (mu_max, 0.0)
                } else if mu < mu_min {
                    (mu_min, 0.0)
                } else {
                    (mu, (n - 1.0) * mu / g)
                }
            }
            Rheology::CarreauYasuda {
                mu0,
                mu_inf,
                lambda,
                n,
                a,
            } => {
                let lg = lambda * g;
                let base = 1.0 + lg.powf(a);
                let f = base.powf((n - 1.0) / a);
                let df = (n - 1.0) / a * f / base * a * lg.powf(a - 1.0) * lambda;
                (mu_inf + (mu0 - mu_inf) * f, (mu0 - mu_inf) * df)
            }
            Rheology::Casson {
                tau_y,
                mu_p,
                mu_min,
                mu_max,
                papanastasiou_m: m,
            } => {
                let s = (tau_y / g).sqrt();
                let (a, da) = if m > 0.0 {
                    let e = (-(m * g).sqrt()).exp();
                    let f = 1.0 - e;
                    let df = e * 0.5 * (m / g).sqrt();
                    (s * f, -0.5 * s / g * f + s * df)
                } else {
                    (s, -0.5 * s / g)
                };
                let b = a + mu_p.sqrt();
                let mu = b * b;
                if m > 0.0 {
                    return (mu, 2.0 * b * da);
                }
                if mu > mu_max {
                    (mu_max, 0.0)
                } else if mu < mu_min {
                    (mu_min, 0.0)
                } else {
                    (mu, 2.0 * b * da)
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The derivative used by Newton agrees with a central difference (independent check), and
    /// the laws reproduce hand-evaluated values of rheology.md.
    #[test]
    fn derivative_matches_finite_difference_and_values() {
        let models = [
            Rheology::power_law(),
            Rheology::carreau_yasuda(),
            Rheology::casson(),
            Rheology::Casson {
                tau_y: 0.0056,
                mu_p: 0.00345,
                mu_min: 1e-4,
                mu_max: 0.056,
                papanastasiou_m: 1000.0,
            },
        ];
        for m in models {
            for g in [0.5, 3.0, 50.0, 800.0] {
                let h = 1e-6 * g;
                let fd = (m.viscosity(g + h).0 - m.viscosity(g - h).0) / (2.0 * h);
                let (_, d) = m.viscosity(g);
                assert!(
                    (fd - d).abs() <= 1e-6 * d.abs().max(1e-9),
                    "{m:?} {g} {fd} {d}"
                );
            }
        }
        // power law at 100 1/s: 0.017 * 100^-0.292
        let (mu, _) = Rheology::power_law().viscosity(100.0);
        assert!((mu - 0.017 * 100f64.powf(-0.292)).abs() < 1e-15);
        // Carreau-Yasuda limits
        assert!((Rheology::carreau_yasuda().viscosity(0.0).0 - 0.056).abs() < 1e-6);
        // Casson at 1 1/s: (sqrt(0.0056) + sqrt(0.00345))^2
        let c = (0.0056f64.sqrt() + 0.00345f64.sqrt()).powi(2);
        assert!((Rheology::casson().viscosity(1.0).0 - c).abs() < 1e-15);
        assert_eq!(Rheology::casson().viscosity(1e-6).0, 0.056);
    }

    /// `scaled(s)` multiplies the apparent viscosity by s at every shear rate, for every
    /// model (analytic: each model's μ(γ̇) is homogeneous of degree 1 in the scaled
    /// parameters), clips included.
    #[test]
    fn scaled_multiplies_the_apparent_viscosity() {
        for r in [
            Rheology::newtonian(),
            Rheology::power_law(),
            Rheology::carreau_yasuda(),
            Rheology::casson(),
        ] {
            let s = 1.37;
            let q = r.scaled(s);
            q.validate().unwrap();
            for g in [1e-3, 0.1, 1.0, 10.0, 100.0, 1e4] {
                let (a, da) = r.viscosity(g);
                let (b, db) = q.viscosity(g);
                assert!(
                    (b - s * a).abs() <= 1e-12 * b,
                    "{} at {g}: {b} vs {}",
                    r.name(),
                    s * a
                );
                assert!(
                    (db - s * da).abs() <= 1e-12 * db.abs().max(1e-30),
                    "{} dμ at {g}",
                    r.name()
                );
            }
        }
    }
}
