//! Boundary conditions: the inlet waveform ([`Inlet`]) and the outlet models ([`Outlet`]).
//!
//! Every condition is closed with the outgoing characteristic extrapolated from the interior (see
//! [`super::solver`]); this module holds the parameters and the small scalar Newton solves.

use serde::{Deserialize, Serialize};

use super::tube;
use crate::units::MMHG_PA;

/// A periodic table of (t [s], value) samples, linearly interpolated; the period is the last time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Waveform {
    /// Sample times [s], strictly increasing, starting at 0.
    pub t: Vec<f64>,
    /// Sample values (SI: m³/s for flow, Pa for pressure).
    pub v: Vec<f64>,
}

/// Why a waveform table was rejected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WaveformError {
    /// Fewer than two samples.
    #[error("needs at least two samples, has {0}")]
    TooShort(usize),
    /// A value is not finite.
    #[error("line {line}: value is not a finite number")]
    NotFinite {
        /// 1-based line (sample) number.
        line: usize,
    },
    /// Times not strictly increasing.
    #[error("line {line}: time does not increase")]
    NotIncreasing {
        /// 1-based line (sample) number.
        line: usize,
    },
    /// A line that is not two numbers.
    #[error("line {line}: expected two numbers `t value`")]
    Malformed {
        /// 1-based line number.
        line: usize,
    },
    /// Time and value columns of different length.
    #[error("{t} times but {v} values")]
    LengthMismatch {
        /// Number of times.
        t: usize,
        /// Number of values.
        v: usize,
    },
}

impl Waveform {
    /// Parses the openBF two-column text format (whitespace or comma separated, `#` comments).
    pub fn parse_two_column(text: &str) -> Result<Self, WaveformError> {
        let mut t = Vec::new();
        let mut v = Vec::new();
        for (k, line) in text.lines().enumerate() {
            let line = line.split('#').next().unwrap_or("").trim();
            if line.is_empty() {
                continue;
            }
            let mut it = line
                .split(|c: char| c.is_whitespace() || c == ',')
                .filter(|s| !s.is_empty());
            let (Some(a), Some(b), None) = (it.next(), it.next(), it.next()) else {
                return Err(WaveformError::Malformed { line: k + 1 });
            };
            let (Ok(a), Ok(b)) = (a.parse::<f64>(), b.parse::<f64>()) else {
                return Err(WaveformError::Malformed { line: k + 1 });
            };
            t.push(a);
            v.push(b);
        }
        let w = Waveform { t, v };
        w.validate()?;
        Ok(w)
    }

    /// Checks length, finiteness and monotone times.
    pub fn validate(&self) -> Result<(), WaveformError> {
        if self.t.len() != self.v.len() {
            return Err(WaveformError::LengthMismatch {
                t: self.t.len(),
                v: self.v.len(),
            });
        }
        if self.t.len() < 2 {
            return Err(WaveformError::TooShort(self.t.len()));
        }
        for (k, (&t, &v)) in self.t.iter().zip(&self.v).enumerate() {
            if !t.is_finite() || !v.is_finite() {
                return Err(WaveformError::NotFinite { line: k + 1 });
            }
            if k > 0 && t <= self.t[k - 1] {
                return Err(WaveformError::NotIncreasing { line: k + 1 });
            }
        }
        Ok(())
    }

    /// Period [s]: the span of the table.
    pub fn period(&self) -> f64 {
        self.t[self.t.len() - 1] - self.t[0]
    }

    /// Value at time `t` [s], periodic.
    pub fn eval(&self, t: f64) -> f64 {
        let t0 = self.t[0];
        let tau = t0 + (t - t0).rem_euclid(self.period());
        let k = self
            .t
            .partition_point(|&s| s <= tau)
            .clamp(1, self.t.len() - 1);
        let (ta, tb) = (self.t[k - 1], self.t[k]);
        let w = (tau - ta) / (tb - ta);
        self.v[k - 1] + w * (self.v[k] - self.v[k - 1])
    }
}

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

/// Outlet condition at a terminal vessel end.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Outlet {
    /// Reflection coefficient: `W2 − W2,0 = −R_t (W1 − W1,0)` relative to the initial state at
    /// rest (W1,0 = −W2,0 = 4c at the initial pressure); R_t = 0 is non-reflecting (the seed's
    /// choice). |R_t| ≤ 1.
    Reflection {
        /// Reflection coefficient R_t [1].
        rt: f64,
    },
    /// Pure resistance to a fixed pressure: `p − p_out = R Q`.
    Resistance {
        /// Resistance R [Pa·s/m³], ≥ 0.
        r: f64,
        /// Downstream pressure p_out [Pa] (default 0).
        #[serde(default)]
        p_out: f64,
    },
    /// Three-element Windkessel: R1 in series with (C ∥ R2), venous pressure p_v.
    Windkessel3 {
        /// Proximal (characteristic) resistance R1 [Pa·s/m³], ≥ 0.
        r1: f64,
        /// Peripheral resistance R2 [Pa·s/m³], > 0.
        r2: f64,
        /// Compliance C [m³/Pa], > 0.
        c: f64,
        /// Venous pressure p_v [Pa] (default 0).
        #[serde(default)]
        p_v: f64,
    },
    /// Open-loop coronary bed (Kim et al. 2010): `p —R_a— P1 (C_a to ground) —R_am— P2 (C_im to
    /// P_im(t)) —R_v— p_v`. Intramyocardial pressure P_im from a periodic table (absent: 0).
    Coronary(Coronary),
}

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

/// Hyperaemia: divides the resistances of every Windkessel (R1, R2) and coronary (R_a,
/// R_a-micro, R_v) outlet by `factor` — in the built-in `arterial61-coronary-*` networks these
/// are exactly the three coronary beds (every other outlet is reflection-free). Returns how many
/// outlets were changed.
pub fn dilate(vessels: &mut [super::vessel::VesselSpec], factor: f64) -> usize {
    let mut n = 0;
    for v in vessels.iter_mut() {
        match &mut v.outlet {
            Some(Outlet::Windkessel3 { r1, r2, .. }) => {
                *r1 /= factor;
                *r2 /= factor;
                n += 1;
            }
            Some(Outlet::Coronary(c)) => {
                c.ra /= factor;
                c.ram /= factor;
                c.rv /= factor;
                n += 1;
            }
            _ => {}
        }
    }
    n
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Periodic interpolation of a table against hand-computed values.
    #[test]
    fn waveform_interpolates_periodically() {
        let w = Waveform::parse_two_column("# t q\n0 0\n0.5 2\n1.0 0\n").unwrap();
        assert_eq!(w.period(), 1.0);
        assert!((w.eval(0.25) - 1.0).abs() < 1e-15);
        assert!((w.eval(1.25) - 1.0).abs() < 1e-12);
        assert!((w.eval(0.75) - 1.0).abs() < 1e-12);
        assert_eq!(
            Waveform::parse_two_column("0 1\n1 NaN\n"),
            Err(WaveformError::NotFinite { line: 2 })
        );
        assert_eq!(
            Waveform::parse_two_column("0 1\n0 2\n"),
            Err(WaveformError::NotIncreasing { line: 2 })
        );
        assert_eq!(
            Waveform::parse_two_column("0 1\n1\n"),
            Err(WaveformError::Malformed { line: 2 })
        );
    }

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

    /// The scalar BC Newton solves satisfy their defining equations.
    #[test]
    fn scalar_bc_solves_satisfy_equations() {
        let (a0, rho) = (1e-4, 1060.0);
        let b = tube::beta(4e5, 1e-3, a0);
        let w2 = -4.0 * tube::wave_speed(a0, b, rho);
        let a = area_for_flow(1e-4, w2, 1.0, b, rho, a0).unwrap();
        let u = w2 + 4.0 * tube::wave_speed(a, b, rho);
        assert!((a * u - 1e-4).abs() < 1e-15);
        let w1 = 0.2 + 4.0 * tube::wave_speed(1.1 * a0, b, rho);
        let (a, u) = outlet_resistance(w1, a0, b, rho, 0.0, 100.0, 1e8, a0).unwrap();
        let p = tube::transmural_pressure(a, a0, b);
        assert!((p - 100.0 - 1e8 * a * u).abs() < 1e-6);
    }
}
