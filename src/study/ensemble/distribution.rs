//! The input distributions of an uncertainty ensemble, and the transform from a design point to
//! input values: a design ([`super::sampling`], Sobol or Latin hypercube) gives u ∈ (0,1)ᵏ, and
//! input i takes F_i⁻¹(u_i), the quantile (inverse CDF) of its distribution. Inverse-transform
//! sampling is monotone and keeps the design's stratification. u is clamped into
//! [2⁻⁵³, 1 − 2⁻⁵³] first, so a design's endpoint (a Sobol sequence starts at the origin) maps to
//! a far but finite value, never to ±∞.
//!
//! Normal and log-normal inputs, optionally truncated to [min, max], are a standard normal Z
//! truncated to [a, b] (standard units, ±∞ when not truncated) mapped by x = mean + sd·z or
//! x = median·exp(σ·z) (the log-normal's bounds apply to ln X). The truncated quantile is
//! z = Φ⁻¹(Φ(a) + u·M), M = Φ(b) − Φ(a); for full relative accuracy in the upper tail it is
//! formed from the smaller of Φ(z) = Φ(a) + u·M and 1 − Φ(z) = Φ(−b) + (1 − u)·M (sums of
//! positive terms: no cancellation) and inverted by symmetry, Φ⁻¹(1 − q) = −Φ⁻¹(q), so when both
//! bounds lie above the mean only upper-tail probabilities enter.
//!
//! Sources of the algorithms, implemented here from the published coefficient tables:
//! - Φ: W. J. Cody (1969), "Rational Chebyshev approximations for the error function",
//!   Math. Comp. 23, 631–637 — erf for y ≤ 0.46875, exp(y²)·erfc(y) for 0.46875 < y ≤ 4 and for
//!   y > 4 (in 1/y²), with the intervals and coefficients of Cody's SPECFUN routine CALERF. The
//!   factor exp(−x²/2) is evaluated from x split into a multiple of 1/16 (whose square is exact)
//!   and the rest, as CALERF does for exp(−y²), so that argument rounding is not magnified in
//!   the tails: relative accuracy ~1e-15 down to the underflow near x = −38.
//! - Φ⁻¹: M. J. Wichura (1988), "Algorithm AS 241: The percentage points of the normal
//!   distribution", Applied Statistics 37, 477–484, PPND16 (relative accuracy about 1e-16).

use std::f64::consts::{FRAC_1_SQRT_2, FRAC_2_SQRT_PI};

use tables::*;

/// 1/√π.
const FRAC_1_SQRT_PI: f64 = FRAC_2_SQRT_PI / 2.0;
/// 1/√(2π).
const FRAC_1_SQRT_2PI: f64 = FRAC_1_SQRT_PI * FRAC_1_SQRT_2;
/// The smallest u [`Distribution::quantile`] uses, 2⁻⁵³ (and 1 − 2⁻⁵³ the largest).
const U_MIN: f64 = f64::EPSILON / 2.0;
/// The least probability a truncation interval must hold under the untruncated distribution.
const MIN_MASS: f64 = 1e-12;

/// One input's distribution, as written in an ensemble file's `[parameters.<name>]` table.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "distribution", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Distribution {
    /// Uniform on [min, max], min < max.
    Uniform {
        /// Lower end, in the input's unit.
        min: f64,
        /// Upper end, in the input's unit; greater than `min`.
        max: f64,
    },
    /// Normal N(mean, sd²), sd > 0; truncated to [min, max] when either is given (the truncated
    /// normal).
    Normal {
        /// Mean of the untruncated normal, in the input's unit.
        mean: f64,
        /// Standard deviation of the untruncated normal, in the input's unit; positive.
        sd: f64,
        /// Lower truncation bound, in the input's unit; none: no lower bound.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        min: Option<f64>,
        /// Upper truncation bound, in the input's unit, above `min`; none: no upper bound.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        max: Option<f64>,
    },
    /// Log-normal: ln X ~ N(ln median, sigma²), median > 0, sigma > 0; truncated to [min, max]
    /// when given (min ≥ 0).
    LogNormal {
        /// Median of the untruncated distribution, in the input's unit; positive.
        median: f64,
        /// Standard deviation of ln X [-]; positive.
        sigma: f64,
        /// Lower truncation bound, in the input's unit, non-negative; none: no lower bound.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        min: Option<f64>,
        /// Upper truncation bound, in the input's unit, above `min`; none: no upper bound.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        max: Option<f64>,
    },
}

/// A distribution field that breaks its constraint.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field} must be {constraint}, got {value}")]
pub struct DistributionError {
    /// The field, with the table's prefix, e.g. `parameters.hyperaemia_factor.sd`.
    pub field: String,
    /// The constraint, in words.
    pub constraint: String,
    /// The offending value.
    pub value: String,
}

/// The error for field `name` of table `prefix`.
fn broken(prefix: &str, name: &str, constraint: &str, value: String) -> DistributionError {
    DistributionError {
        field: format!("{prefix}.{name}"),
        constraint: constraint.to_string(),
        value,
    }
}

impl Distribution {
    /// Checks every field; `prefix` is the table's name, e.g. `parameters.hyperaemia_factor`, and
    /// the error's `field` is `prefix.sd` etc.
    pub fn validate(&self, prefix: &str) -> Result<(), DistributionError> {
        let err = |name: &str, c: &str, v: f64| Err(broken(prefix, name, c, v.to_string()));
        let (min, max) = self.truncation();
        let mut numbers = match *self {
            Self::Uniform { min, max } => vec![("min", min), ("max", max)],
            Self::Normal { mean, sd, .. } => vec![("mean", mean), ("sd", sd)],
            Self::LogNormal { median, sigma, .. } => vec![("median", median), ("sigma", sigma)],
        };
        let bounds = [("min", min), ("max", max)];
        numbers.extend(bounds.into_iter().filter_map(|(name, v)| Some((name, v?))));
        if let Some(&(name, v)) = numbers.iter().find(|(_, v)| !v.is_finite()) {
            return err(name, "finite", v);
        }
        let range = match *self {
            Self::Uniform { min, max } => Some((min, max, "range")),
            _ => min.zip(max).map(|(lo, hi)| (lo, hi, "truncation")),
        };
        if let Some((lo, hi, what)) = range.filter(|&(lo, hi, _)| hi <= lo) {
            return err(
                "max",
                &format!("greater than min = {lo} (a non-empty {what})"),
                hi,
            );
        }
        let log = "(log-normal values are positive)";
        match *self {
            Self::Uniform { .. } => return Ok(()),
            Self::Normal { sd: v, .. } if v <= 0.0 => return err("sd", "positive", v),
            Self::LogNormal { median: v, .. } if v <= 0.0 => return err("median", "positive", v),
            Self::LogNormal { sigma: v, .. } if v <= 0.0 => return err("sigma", "positive", v),
            Self::LogNormal { min: Some(v), .. } if v < 0.0 => {
                return err("min", &format!("non-negative {log}"), v);
            }
            Self::LogNormal { max: Some(v), .. } if v <= 0.0 => {
                return err("max", &format!("positive {log}"), v);
            }
            _ => {}
        }
        // The truncation must hold non-negligible probability.
        let (a, b) = self.standard_bounds();
        let m = mass(a, b);
        let (name, bounds) = match (min, max) {
            _ if m > MIN_MASS => return Ok(()),
            (Some(lo), Some(hi)) => ("[min, max]", format!("[{lo}, {hi}]")),
            (Some(lo), None) => ("min", lo.to_string()),
            (None, Some(hi)) => ("max", hi.to_string()),
            (None, None) => return Ok(()),
        };
        let c = "a truncation holding probability above 1e-12 of the untruncated distribution";
        let value = format!("{bounds} (probability {m:.3e})");
        Err(broken(prefix, name, c, value))
    }

    /// The value at probability u (the inverse CDF), u clamped into [2⁻⁵³, 1 − 2⁻⁵³] so that an
    /// endpoint of a design never maps to ±∞.
    pub fn quantile(&self, u: f64) -> f64 {
        let u = u.clamp(U_MIN, 1.0 - U_MIN);
        if let Self::Uniform { min, max } = *self {
            // From the nearer end, so that the value stays inside [min, max].
            let (w, v) = (max - min, 1.0 - u);
            return if u <= 0.5 { min + u * w } else { max - v * w };
        }
        let (a, b) = self.standard_bounds();
        let x = self.value_at(truncated_standard_quantile(a, b, u));
        // Rounding can put a bound's quantile an ulp outside the bound.
        let (min, max) = self.truncation();
        let x = min.map_or(x, |m| x.max(m));
        max.map_or(x, |m| x.min(m))
    }

    /// The smallest and largest values `quantile` can return (±∞ for untruncated normal tails,
    /// 0 lower for lognormal) — used to check a distribution against the model input's allowed
    /// range.
    pub fn support(&self) -> (f64, f64) {
        let (min, max) = self.truncation();
        let max = max.unwrap_or(f64::INFINITY);
        match *self {
            Self::Uniform { min, max } => (min, max),
            Self::Normal { .. } => (min.unwrap_or(f64::NEG_INFINITY), max),
            Self::LogNormal { .. } => (min.unwrap_or(0.0), max),
        }
    }

    /// Mean of the distribution (analytic; for truncated ones the truncated mean) —
    /// documentation and tests.
    pub fn mean(&self) -> f64 {
        let (a, b) = self.standard_bounds();
        match *self {
            Self::Uniform { min, max } => 0.5 * (min + max),
            // E[Z | a < Z < b] = (φ(a) − φ(b)) / (Φ(b) − Φ(a)).
            Self::Normal { mean, sd, .. } => {
                mean + sd * (standard_pdf(a) - standard_pdf(b)) / mass(a, b)
            }
            // E[e^{σZ}; a < Z < b] = e^{σ²/2} (Φ(b − σ) − Φ(a − σ)).
            Self::LogNormal { median, sigma, .. } => {
                median * (0.5 * sigma * sigma).exp() * mass(a - sigma, b - sigma) / mass(a, b)
            }
        }
    }

    /// The truncation bounds as given (none for the uniform).
    fn truncation(&self) -> (Option<f64>, Option<f64>) {
        match *self {
            Self::Uniform { .. } => (None, None),
            Self::Normal { min, max, .. } | Self::LogNormal { min, max, .. } => (min, max),
        }
    }

    /// x in standard-normal units: (x − mean)/sd, or ln(x/median)/σ for the log-normal.
    fn to_standard(&self, x: f64) -> f64 {
        match *self {
            Self::Uniform { .. } => x,
            Self::Normal { mean, sd, .. } => (x - mean) / sd,
            Self::LogNormal { median, sigma, .. } => (x / median).ln() / sigma,
        }
    }

    /// The value at standard-normal z: mean + sd·z, or median·exp(σz) for the log-normal.
    fn value_at(&self, z: f64) -> f64 {
        match *self {
            Self::Uniform { .. } => z,
            Self::Normal { mean, sd, .. } => mean + sd * z,
            Self::LogNormal { median, sigma, .. } => median * (sigma * z).exp(),
        }
    }

    /// The truncation bounds in standard-normal units (a, b), ±∞ where not given (and for the
    /// uniform).
    fn standard_bounds(&self) -> (f64, f64) {
        let (min, max) = self.truncation();
        let a = min.map_or(f64::NEG_INFINITY, |m| self.to_standard(m));
        (a, max.map_or(f64::INFINITY, |m| self.to_standard(m)))
    }
}

/// The quantile at u of the standard normal truncated to [a, b] (a < b, either infinite): the
/// smaller of Φ(z) and 1 − Φ(z), each a sum of positive terms, inverted.
fn truncated_standard_quantile(a: f64, b: f64, u: f64) -> f64 {
    let m = mass(a, b);
    let lower = normal_cdf(a) + u * m;
    let upper = normal_cdf(-b) + (1.0 - u) * m;
    let z = normal_quantile(lower.min(upper));
    let z = if lower <= upper { z } else { -z };
    z.max(a).min(b)
}

/// P(a < Z < b) for the standard normal Z, from the tail nearer to the interval.
fn mass(a: f64, b: f64) -> f64 {
    if a >= 0.0 {
        normal_cdf(-a) - normal_cdf(-b)
    } else if b <= 0.0 {
        normal_cdf(b) - normal_cdf(a)
    } else {
        1.0 - normal_cdf(a) - normal_cdf(-b)
    }
}

/// Standard normal density φ(x).
fn standard_pdf(x: f64) -> f64 {
    FRAC_1_SQRT_2PI * exp_neg_half_square(x)
}

/// exp(−x²/2), from x = x_hi + x_lo with x_hi a multiple of 1/16 (x_hi² exact), so that the
/// rounding of x² is not magnified by the exponential; 0 beyond the underflow.
fn exp_neg_half_square(x: f64) -> f64 {
    let x = x.abs().min(39.0); // exp(−39²/2) underflows to 0
    let hi = (x * 16.0).trunc() / 16.0;
    let rest = (x - hi) * (x + hi);
    (-0.5 * hi * hi).exp() * (-0.5 * rest).exp()
}

/// c₀ + c₁x + … + cₙxⁿ by Horner's rule.
fn poly(c: &[f64], x: f64) -> f64 {
    c.iter().rev().fold(0.0, |acc, &k| acc * x + k)
}

/// exp(y²)·erfc(y) for y > 0.46875 (Cody's second and third approximations).
fn scaled_erfc(y: f64) -> f64 {
    if y <= 4.0 {
        poly(&ERFC_P, y) / poly(&ERFC_Q, y)
    } else {
        let t = 1.0 / (y * y);
        (FRAC_1_SQRT_PI - t * poly(&ASYM_P, t) / poly(&ASYM_Q, t)) / y
    }
}

/// Standard normal CDF Φ(x), accurate to ~1e-15 relative across the range, also in the tails:
/// Cody's (1969) rational approximations of erf and erfc, Φ(x) = (1 + erf(x/√2))/2 near 0 and
/// Φ(−|x|) = exp(−x²/2)·exp(y²)erfc(y)/2, y = |x|/√2, beyond (see the module notes).
pub fn normal_cdf(x: f64) -> f64 {
    if x.is_nan() {
        return x;
    }
    let y = x.abs() * FRAC_1_SQRT_2;
    if y <= 0.46875 {
        let t = y * y;
        return 0.5 + 0.5 * (x * FRAC_1_SQRT_2) * poly(&ERF_P, t) / poly(&ERF_Q, t);
    }
    // Φ(−|x|), the tail beyond |x|.
    let tail = 0.5 * exp_neg_half_square(x) * scaled_erfc(y);
    if x < 0.0 {
        tail
    } else {
        1.0 - tail
    }
}

/// Standard normal quantile Φ⁻¹(p), p in (0,1): Wichura 1988 AS241 (PPND16, relative accuracy
/// ~1e-16). −∞ at p = 0, +∞ at p = 1, NaN outside [0, 1].
pub fn normal_quantile(p: f64) -> f64 {
    if !(0.0..=1.0).contains(&p) {
        return f64::NAN;
    }
    let q = p - 0.5;
    if q.abs() <= 0.425 {
        let r = 0.180625 - q * q;
        return q * poly(&AS241_A, r) / poly(&AS241_B, r);
    }
    let tail = if q < 0.0 { p } else { 1.0 - p };
    if tail == 0.0 {
        return f64::INFINITY.copysign(q);
    }
    let r = (-tail.ln()).sqrt();
    let x = if r <= 5.0 {
        poly(&AS241_C, r - 1.6) / poly(&AS241_D, r - 1.6)
    } else {
        poly(&AS241_E, r - 5.0) / poly(&AS241_F, r - 5.0)
    };
    x.copysign(q) // x > 1.4 here: the sign is q's
}

/// The published coefficient tables, in ascending powers, with all their digits (more than an
/// f64 holds) so that they can be checked against the sources.
#[rustfmt::skip]
#[allow(clippy::excessive_precision)]
mod tables {
    // Cody (1969), as in CALERF: erf(y) = y·P(y²)/Q(y²) for |y| ≤ 0.46875 (ERF_*);
    // exp(y²)·erfc(y) = P(y)/Q(y) for 0.46875 < y ≤ 4 (ERFC_*), and
    // = (1/√π − t·P(t)/Q(t))/y with t = 1/y² for y > 4 (ASYM_*).
    pub const ERF_P: [f64; 5] = [3.20937758913846947e3, 3.77485237685302021e2,
        1.13864154151050156e2, 3.16112374387056560e0, 1.85777706184603153e-1];
    pub const ERF_Q: [f64; 5] = [2.84423683343917062e3, 1.28261652607737228e3,
        2.44024637934444173e2, 2.36012909523441209e1, 1.0];
    pub const ERFC_P: [f64; 9] = [1.23033935479799725e3, 2.05107837782607147e3,
        1.71204761263407058e3, 8.81952221241769090e2, 2.98635138197400131e2,
        6.61191906371416295e1, 8.88314979438837594e0, 5.64188496988670089e-1,
        2.15311535474403846e-8];
    pub const ERFC_Q: [f64; 9] = [1.23033935480374942e3, 3.43936767414372164e3,
        4.36261909014324716e3, 3.29079923573345963e3, 1.62138957456669019e3,
        5.37181101862009858e2, 1.17693950891312499e2, 1.57449261107098347e1, 1.0];
    pub const ASYM_P: [f64; 6] = [6.58749161529837803e-4, 1.60837851487422766e-2,
        1.25781726111229246e-1, 3.60344899949804439e-1, 3.05326634961232344e-1,
        1.63153871373020978e-2];
    pub const ASYM_Q: [f64; 6] = [2.33520497626869185e-3, 6.05183413124413191e-2,
        5.27905102951428412e-1, 1.87295284992346047e0, 2.56852019228982242e0, 1.0];

    // Wichura (1988), AS 241 PPND16: Φ⁻¹(p) = q·A(r)/B(r), q = p − 1/2, r = 0.180625 − q², for
    // |q| ≤ 0.425; else with r = √(−ln min(p, 1 − p)), ±C(r − 1.6)/D(r − 1.6) for r ≤ 5 and
    // ±E(r − 5)/F(r − 5) beyond.
    pub const AS241_A: [f64; 8] = [3.3871328727963666080e0, 1.3314166789178437745e2,
        1.9715909503065514427e3, 1.3731693765509461125e4, 4.5921953931549871457e4,
        6.7265770927008700853e4, 3.3430575583588128105e4, 2.5090809287301226727e3];
    pub const AS241_B: [f64; 8] = [1.0, 4.2313330701600911252e1, 6.8718700749205790830e2,
        5.3941960214247511077e3, 2.1213794301586595867e4, 3.9307895800092710610e4,
        2.8729085735721942674e4, 5.2264952788528545610e3];
    pub const AS241_C: [f64; 8] = [1.42343711074968357734e0, 4.63033784615654529590e0,
        5.76949722146069140550e0, 3.64784832476320460504e0, 1.27045825245236838258e0,
        2.41780725177450611770e-1, 2.27238449892691845833e-2, 7.74545014278341407640e-4];
    pub const AS241_D: [f64; 8] = [1.0, 2.05319162663775882187e0, 1.67638483018380384940e0,
        6.89767334985100004550e-1, 1.48103976427480074590e-1, 1.51986665636164571966e-2,
        5.47593808499534494600e-4, 1.05075007164441684324e-9];
    pub const AS241_E: [f64; 8] = [6.65790464350110377720e0, 5.46378491116411436990e0,
        1.78482653991729133580e0, 2.96560571828504891230e-1, 2.65321895265761230930e-2,
        1.24266094738807843860e-3, 2.71155556874348757815e-5, 2.01033439929228813265e-7];
    pub const AS241_F: [f64; 8] = [1.0, 5.99832206555887937690e-1, 1.36929880922735805310e-1,
        1.48753612908506148525e-2, 7.86869131145613259100e-4, 1.84631831751005468180e-5,
        1.42151175831644588870e-7, 2.04426310338993978564e-15];
}

#[cfg(test)]
mod tests {
    use super::*;

    /// |got − want| ≤ tol·|want|.
    fn close(got: f64, want: f64, tol: f64) -> bool {
        (got - want).abs() <= tol * want.abs()
    }

    /// A normal with optional truncation.
    fn normal(mean: f64, sd: f64, min: Option<f64>, max: Option<f64>) -> Distribution {
        Distribution::Normal { mean, sd, min, max }
    }

    /// A log-normal with optional truncation.
    #[rustfmt::skip]
    fn lognormal(median: f64, sigma: f64, min: Option<f64>, max: Option<f64>) -> Distribution {
        Distribution::LogNormal { median, sigma, min, max }
    }

    /// Φ(0) = 1/2 exactly, Φ(±1.959963984540054) = 0.975, 0.025 (the two-sided 95 % point), the
    /// tabulated tail values Φ(−5) = 2.866515718791939e-7 and Φ(−10) = 7.619853024160526e-24,
    /// Φ(∓∞) = 0, 1, and the symmetry Φ(x) + Φ(−x) = 1.
    #[test]
    fn known_cdf_values() {
        assert_eq!(normal_cdf(0.0), 0.5);
        let x = 1.959963984540054;
        assert!(close(normal_cdf(x), 0.975, 1e-15), "{}", normal_cdf(x));
        assert!(close(normal_cdf(-x), 0.025, 1e-14), "{}", normal_cdf(-x));
        let (p5, p10) = (normal_cdf(-5.0), normal_cdf(-10.0));
        assert!(close(p5, 2.866515718791939e-7, 1e-15), "{p5:e}");
        assert!(close(p10, 7.619853024160526e-24, 1e-15), "{p10:e}");
        let ends = (normal_cdf(f64::NEG_INFINITY), normal_cdf(f64::INFINITY));
        assert_eq!(ends, (0.0, 1.0));
        for x in (0..200).map(|i| 0.05 * f64::from(i)) {
            let sum = normal_cdf(x) + normal_cdf(-x);
            assert!((sum - 1.0).abs() <= 2.0 * f64::EPSILON, "{x}");
        }
    }

    /// Known quantiles: Φ⁻¹(0.975) = 1.959963984540054, Φ⁻¹(1e-10) = −6.361340902404056,
    /// Φ⁻¹(1/2) = 0, the symmetry Φ⁻¹(1 − p) = −Φ⁻¹(p), ±∞ at 0 and 1.
    #[test]
    fn known_quantiles() {
        assert!(close(normal_quantile(0.975), 1.959963984540054, 1e-15));
        assert!(close(normal_quantile(0.025), -1.959963984540054, 1e-15));
        let z = normal_quantile(1e-10);
        assert!(close(z, -6.361340902404056, 1e-15), "{z}");
        assert_eq!(normal_quantile(0.5), 0.0);
        for p in [0.25, 0.125, 0.0625, 1.0 / 1024.0] {
            assert_eq!(normal_quantile(1.0 - p), -normal_quantile(p));
        }
        let ends = (normal_quantile(0.0), normal_quantile(1.0));
        assert_eq!(ends, (f64::NEG_INFINITY, f64::INFINITY));
        assert!(normal_quantile(1.5).is_nan() && normal_quantile(f64::NAN).is_nan());
    }

    /// Φ⁻¹ inverts Φ: Φ⁻¹(Φ(x)) = x on x ∈ [−37, 3] (where Φ(x) still carries x's digits), and
    /// Φ(Φ⁻¹(p)) = p on p from 1e-300 to 1/2 to the conditioning, 2e-15·(1 + z²) relative.
    #[test]
    fn quantile_inverts_cdf_on_a_grid() {
        for x in (0..=800).map(|i| -37.0 + 0.05 * f64::from(i)) {
            let back = normal_quantile(normal_cdf(x));
            assert!((back - x).abs() <= 4e-15 * x.abs().max(1.0), "{x}: {back}");
        }
        for p in (0..=3000).map(|i| 0.5 * 10f64.powf(-0.1 * f64::from(i))) {
            let (z, back) = (normal_quantile(p), normal_cdf(normal_quantile(p)));
            assert!(close(back, p, 2e-15 * (1.0 + z * z)), "{p:e}: {back:e}");
        }
    }

    /// A uniform's quantile is min at u = 0 and max at u = 1 (to the 2⁻⁵³ clamp), the midpoint at
    /// u = 1/2, linear and never outside [min, max].
    #[test]
    fn uniform_endpoints() {
        let d = Distribution::Uniform { min: 2.0, max: 5.0 };
        assert!(close(d.quantile(0.0), 2.0, 1e-15) && d.quantile(0.0) >= 2.0);
        assert!(close(d.quantile(1.0), 5.0, 1e-15) && d.quantile(1.0) <= 5.0);
        assert_eq!((d.quantile(0.5), d.quantile(0.25)), (3.5, 2.75));
        assert_eq!((d.mean(), d.support()), (3.5, (2.0, 5.0)));
    }

    /// Truncations of N(1, 0.2²): both sides around, above and far below the mean, one side
    /// either way, and one side far in the upper tail.
    #[rustfmt::skip]
    const TRUNCATIONS: [(Option<f64>, Option<f64>); 7] = [
        (Some(0.6), Some(1.4)), (Some(1.3), Some(2.0)), (Some(-1.0), Some(0.2)),
        (Some(0.9), None), (None, Some(1.1)), (None, Some(0.7)), (Some(2.2), None),
    ];

    /// Truncated normals ([`TRUNCATIONS`]) never leave [min, max], are non-decreasing in u, and
    /// u = 0, 1 land at truncated probability 2⁻⁵³ from the bounds (the clamp): F(x(0)) and
    /// 1 − F(x(1)) ≤ 1e-15.
    #[test]
    fn truncated_normal_stays_inside_bounds() {
        let grid = (1..1000).map(|i| f64::from(i) / 1e3);
        let us: Vec<f64> = [0.0, 1e-300, 1e-12].into_iter().chain(grid).collect();
        for (min, max) in TRUNCATIONS {
            let d = normal(1.0, 0.2, min, max);
            d.validate("p").unwrap();
            let ((lo, hi), mut prev) = (d.support(), f64::NEG_INFINITY);
            for &u in us.iter().chain(&[1.0 - 1e-12, 1.0]) {
                let x = d.quantile(u);
                assert!(lo <= x && x <= hi && x >= prev, "{d:?} u {u}: {x}");
                prev = x;
            }
            let ((a, b), z) = (d.standard_bounds(), |u| d.to_standard(d.quantile(u)));
            let (f0, f1) = (mass(a, z(0.0)) / mass(a, b), mass(z(1.0), b) / mass(a, b));
            assert!(f0 <= 1e-15 && f1 <= 1e-15, "{d:?}: {f0:e} {f1:e}");
        }
    }

    /// A log-normal's quantile at u = 1/2 is its median (exactly), and median·exp(σΦ⁻¹(u))
    /// elsewhere; its mean is median·exp(σ²/2) and its support starts at 0.
    #[test]
    fn lognormal_median_at_half() {
        let d = lognormal(2.5, 0.4, None, None);
        assert_eq!(d.quantile(0.5), 2.5);
        for u in [1e-9, 0.1, 0.9, 1.0 - 1e-9] {
            let want = 2.5 * (0.4 * normal_quantile(u)).exp();
            assert!(close(d.quantile(u), want, 4e-16), "{u}");
        }
        assert!(close(d.mean(), 2.5 * 0.08f64.exp(), 1e-15));
        assert_eq!(d.support(), (0.0, f64::INFINITY));
        assert_eq!(lognormal(2.5, 0.4, Some(0.0), None).quantile(0.5), 2.5);
    }

    /// ∫ g(z) φ(z) dz / ∫ φ(z) dz over [a, b] by composite Simpson (n = 20 000; an infinite
    /// bound replaced by ±14, beyond which φ < 1e-42).
    fn simpson_mean(a: f64, b: f64, g: impl Fn(f64) -> f64) -> f64 {
        let (a, b, n) = (a.max(-14.0), b.min(14.0), 20_000);
        let h = (b - a) / f64::from(n);
        let (mut num, mut den) = (0.0, 0.0);
        for i in 0..=n {
            // Simpson's weights 1, 4, 2, 4, …, 2, 4, 1.
            let w = f64::from(if i == 0 || i == n { 1 } else { 2 + 2 * (i % 2) });
            let z = a + h * f64::from(i);
            num += w * g(z) * standard_pdf(z);
            den += w * standard_pdf(z);
        }
        num / den
    }

    /// The analytic truncated means (normals with [`TRUNCATIONS`], log-normals two- and
    /// one-sided) against numerical integration of the truncated density, to 1e-11 relative.
    #[test]
    fn truncated_mean_against_numerical_integration() {
        let normals = TRUNCATIONS.map(|(min, max)| normal(1.0, 0.2, min, max));
        let (s, n) = (Some, None);
        let lognormals = [(s(0.5), s(3.0)), (s(0.0), s(4.0)), (s(1.5), n)];
        let lognormals = lognormals.map(|(min, max)| lognormal(1.2, 0.5, min, max));
        for d in normals.into_iter().chain(lognormals) {
            let (a, b) = d.standard_bounds();
            let (got, want) = (d.mean(), simpson_mean(a, b, |z| d.value_at(z)));
            assert!(close(got, want, 1e-11), "{d:?}: {got} vs {want}");
        }
    }

    /// Each broken constraint is reported with its field, the constraint and the value.
    #[test]
    fn each_validation_error_names_its_field() {
        use Distribution::Uniform;
        let (inf, nan, n, s) = (f64::INFINITY, f64::NAN, None, Some);
        #[rustfmt::skip]
        let cases = [
            (Uniform { min: 1.0, max: inf }, "max", "finite", "inf"),
            (Uniform { min: 2.0, max: 2.0 }, "max", "greater than min = 2", "2"),
            (Uniform { min: 3.0, max: 2.0 }, "max", "greater than min = 3", "2"),
            (normal(nan, 1.0, n, n), "mean", "finite", "NaN"),
            (normal(1.0, -0.1, n, n), "sd", "positive", "-0.1"),
            (normal(1.0, 0.0, n, n), "sd", "positive", "0"),
            (normal(1.0, 0.1, s(-inf), n), "min", "finite", "-inf"),
            (normal(1.0, 0.1, s(1.2), s(1.1)), "max", "greater than min = 1.2", "1.1"),
            (normal(1.0, 0.1, s(2.0), n), "min", "probability above 1e-12", "2 (probability"),
            (normal(1.0, 0.1, n, s(0.0)), "max", "probability above 1e-12", "0 (probability"),
            (normal(0.0, 1.0, s(8.0), s(9.0)), "[min, max]", "probability", "[8, 9]"),
            (lognormal(0.0, 0.5, n, n), "median", "positive", "0"),
            (lognormal(1.0, -1.0, n, n), "sigma", "positive", "-1"),
            (lognormal(1.0, nan, n, n), "sigma", "finite", "NaN"),
            (lognormal(1.0, 0.5, s(-0.5), n), "min", "non-negative", "-0.5"),
            (lognormal(1.0, 0.5, n, s(0.0)), "max", "positive", "0"),
            (lognormal(1.0, 0.5, s(3.0), s(2.0)), "max", "greater than min = 3", "2"),
            (lognormal(1.0, 0.1, s(100.0), n), "min", "probability above 1e-12", "100"),
        ];
        for (d, field, constraint, value) in cases {
            let e = d.validate("parameters.x").expect_err(&format!("{d:?}"));
            assert_eq!(e.field, format!("parameters.x.{field}"), "{d:?}");
            assert!(e.constraint.contains(constraint), "{d:?}: {e}");
            assert!(e.value.starts_with(value), "{d:?}: {e}");
        }
        assert_eq!(normal(1.0, 0.1, s(0.0), s(1.0)).validate("p"), Ok(()));
        assert_eq!(lognormal(1.0, 0.5, s(0.0), n).validate("p"), Ok(()));
        let e = Uniform { min: 2.0, max: 2.0 }.validate("parameters.x");
        let want = "parameters.x.max must be greater than min = 2 (a non-empty range), got 2";
        assert_eq!(e.unwrap_err().to_string(), want);
    }

    /// The ensemble file's tables parse to the variants (kebab-case tags, optional bounds),
    /// serialise back to the same, and unknown keys are refused.
    #[test]
    fn parses_from_an_ensemble_table() {
        let one = |text: &str| toml::from_str::<Distribution>(text);
        let u = one("distribution = 'uniform'\nmin = 1.0\nmax = 2.0");
        assert_eq!(u, Ok(Distribution::Uniform { min: 1.0, max: 2.0 }));
        let n = one("distribution = 'normal'\nmean = 3.0\nsd = 0.5\nmin = 2.0");
        assert_eq!(n, Ok(normal(3.0, 0.5, Some(2.0), None)));
        let back = one(&toml::to_string(n.as_ref().unwrap()).unwrap());
        assert_eq!(back, n, "serialising gives the table back");
        let l = one("distribution = 'log-normal'\nmedian = 100.0\nsigma = 0.3");
        assert_eq!(l, Ok(lognormal(100.0, 0.3, None, None)));
        assert!(one("distribution = 'normal'\nmean = 1.0\nsd = 0.1\nsigma = 2.0").is_err());
    }
}
