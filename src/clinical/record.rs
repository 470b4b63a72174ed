//! A validated pressure record and its beats.

/// Why a clinical index could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ClinicalError {
    /// The arrays of one record have different lengths.
    #[error("waveform lengths differ: t has {t} samples, {name} has {other}")]
    LengthMismatch {
        /// Samples in `t`.
        t: usize,
        /// Name of the other array.
        name: &'static str,
        /// Samples in it.
        other: usize,
    },
    /// Time is not strictly increasing.
    #[error("time must increase strictly: t[{index}] = {t} s is not after the previous sample")]
    NotIncreasing {
        /// Sample index.
        index: usize,
        /// Time at that sample [s].
        t: f64,
    },
    /// A sample is NaN or infinite.
    #[error("{name}[{index}] is not a finite number")]
    NonFinite {
        /// Array name.
        name: &'static str,
        /// Sample index.
        index: usize,
    },
    /// The cardiac period is not positive and finite.
    #[error("cardiac period must be positive and finite, got {0} s")]
    BadPeriod(f64),
    /// The record holds less than one whole beat.
    #[error("the record spans {duration_s:.4} s, less than one cardiac period of {period_s} s")]
    TooShort {
        /// Record duration [s].
        duration_s: f64,
        /// Cardiac period [s].
        period_s: f64,
    },
    /// No dicrotic notch was found in a beat's P_a waveform.
    #[error("no dicrotic notch in beat {beat} (systolic peak at t = {t_peak_s:.4} s): P_a falls without a pause")]
    NoDicroticNotch {
        /// Beat index within the analysed beats.
        beat: usize,
        /// Time of the systolic peak [s].
        t_peak_s: f64,
    },
    /// The wave-free window of a beat is empty (diastole shorter than the 5 ms margin allows).
    #[error(
        "wave-free window of beat {beat} is empty: diastole from {notch_s:.4} s to {end_s:.4} s"
    )]
    EmptyWindow {
        /// Beat index.
        beat: usize,
        /// Dicrotic notch time [s].
        notch_s: f64,
        /// End-diastole time [s].
        end_s: f64,
    },
    /// Mean proximal pressure is not positive, so the ratio is meaningless.
    #[error("mean proximal pressure over {what} is {p_pa} Pa; a ratio needs it positive")]
    NonPositivePressure {
        /// Averaging interval.
        what: &'static str,
        /// Mean P_a [Pa].
        p_pa: f64,
    },
}

/// A validated record of proximal and distal pressure.
#[derive(Debug, Clone, Copy)]
pub struct Record<'a> {
    /// Sample times [s], strictly increasing.
    pub t: &'a [f64],
    /// Proximal (aortic / ostial) pressure P_a [Pa].
    pub p_a: &'a [f64],
    /// Distal pressure P_d [Pa].
    pub p_d: &'a [f64],
    /// Cardiac period [s].
    pub period_s: f64,
}

/// One whole beat of a record: `[t_start, t_end)` with `t_end − t_start` = the period.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Beat {
    /// Beat start [s].
    pub t_start: f64,
    /// Beat end [s].
    pub t_end: f64,
}

impl<'a> Record<'a> {
    /// Validates a record: equal lengths (≥ 2 samples), strictly increasing finite time, finite
    /// pressures, positive finite period.
    pub fn new(
        t: &'a [f64],
        p_a: &'a [f64],
        p_d: &'a [f64],
        period_s: f64,
    ) -> Result<Self, ClinicalError> {
        for (name, a) in [("p_a", p_a), ("p_d", p_d)] {
            if a.len() != t.len() {
                return Err(ClinicalError::LengthMismatch {
                    t: t.len(),
                    name,
                    other: a.len(),
                });
            }
        }
        for (name, a) in [("t", t), ("p_a", p_a), ("p_d", p_d)] {
            if let Some(index) = a.iter().position(|v| !v.is_finite()) {
                return Err(ClinicalError::NonFinite { name, index });
            }
        }
        if let Some(i) = t.windows(2).position(|w| w[1] <= w[0]) {
            return Err(ClinicalError::NotIncreasing {
                index: i + 1,
                t: t[i + 1],
            });
        }
        if !(period_s.is_finite() && period_s > 0.0) {
            return Err(ClinicalError::BadPeriod(period_s));
        }
        let duration_s = if t.len() < 2 {
            0.0
        } else {
            t[t.len() - 1] - t[0]
        };
        // A relative slack of 1e-9 so that a record of exactly N periods counts N beats.
        if duration_s < period_s * (1.0 - 1e-9) {
            return Err(ClinicalError::TooShort {
                duration_s,
                period_s,
            });
        }
        Ok(Self {
            t,
            p_a,
            p_d,
            period_s,
        })
    }

    /// The whole beats of the record, counted back from its last sample, oldest first.
    pub fn beats(&self) -> Vec<Beat> {
        let t0 = self.t[0];
        let t_last = self.t[self.t.len() - 1];
        let n = (((t_last - t0) / self.period_s) * (1.0 + 1e-9)).floor() as usize;
        (0..n)
            .rev()
            .map(|k| Beat {
                t_start: t_last - (k + 1) as f64 * self.period_s,
                t_end: t_last - k as f64 * self.period_s,
            })
            .collect()
    }
}

/// Linear interpolation of `y(t)` at `x`, clamped to the record.
pub(crate) fn interp(t: &[f64], y: &[f64], x: f64) -> f64 {
    if x <= t[0] {
        return y[0];
    }
    let n = t.len();
    if x >= t[n - 1] {
        return y[n - 1];
    }
    let i = t.partition_point(|&ti| ti <= x) - 1;
    let w = (x - t[i]) / (t[i + 1] - t[i]);
    y[i] + w * (y[i + 1] - y[i])
}

/// Time integral of the piecewise-linear `y(t)` over `[a, b]` (trapezoidal rule, exact for the
/// linear interpolant), `a ≤ b` inside the record.
pub(crate) fn integral(t: &[f64], y: &[f64], a: f64, b: f64) -> f64 {
    let ia = t.partition_point(|&ti| ti <= a);
    let ib = t.partition_point(|&ti| ti < b);
    let mut sum = 0.0;
    let mut x0 = a;
    let mut y0 = interp(t, y, a);
    for i in ia..ib {
        sum += 0.5 * (y0 + y[i]) * (t[i] - x0);
        x0 = t[i];
        y0 = y[i];
    }
    let yb = interp(t, y, b);
    sum + 0.5 * (y0 + yb) * (b - x0)
}

/// Mean of the piecewise-linear `y(t)` over `[a, b]`.
pub(crate) fn mean(t: &[f64], y: &[f64], a: f64, b: f64) -> f64 {
    integral(t, y, a, b) / (b - a)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The trapezoidal integral is exact for piecewise-linear data, also with window edges that
    /// fall between samples (analytic: ∫₀^b t dt = b²/2 on non-uniform samples).
    #[test]
    fn integral_is_exact_for_linear_data() {
        let t = [0.0, 0.1, 0.35, 0.4, 1.0];
        let y = t;
        for (a, b) in [(0.0, 1.0), (0.05, 0.37), (0.12, 0.13), (0.4, 0.9)] {
            let exact = 0.5 * (b * b - a * a);
            assert!((integral(&t, &y, a, b) - exact).abs() < 1e-15, "{a} {b}");
        }
        assert!((mean(&t, &[2.0; 5], 0.2, 0.7) - 2.0).abs() < 1e-15);
    }

    #[test]
    fn validation_names_the_problem() {
        let t = [0.0, 0.5, 1.0];
        let p = [1.0, 1.0, 1.0];
        assert_eq!(
            Record::new(&t, &p, &p[..2], 1.0).unwrap_err(),
            ClinicalError::LengthMismatch {
                t: 3,
                name: "p_d",
                other: 2
            }
        );
        assert_eq!(
            Record::new(&[0.0, 0.5, 0.5], &p, &p, 1.0).unwrap_err(),
            ClinicalError::NotIncreasing { index: 2, t: 0.5 }
        );
        assert_eq!(
            Record::new(&t, &[1.0, f64::NAN, 1.0], &p, 1.0).unwrap_err(),
            ClinicalError::NonFinite {
                name: "p_a",
                index: 1
            }
        );
        assert_eq!(
            Record::new(&t, &p, &p, 0.0).unwrap_err(),
            ClinicalError::BadPeriod(0.0)
        );
        let e = Record::new(&t, &p, &p, 1.5).unwrap_err();
        assert!(matches!(e, ClinicalError::TooShort { .. }));
        assert!(
            e.to_string().contains("less than one cardiac period"),
            "{e}"
        );
        assert!(Record::new(&t, &p, &p, 1.0).is_ok());
    }

    /// Beats are whole periods counted back from the end: 2.5 periods give 2 beats that end at
    /// the last sample.
    #[test]
    fn beats_are_counted_from_the_end() {
        let t: Vec<f64> = (0..=250).map(|i| i as f64 * 0.01).collect();
        let p = vec![1.0; t.len()];
        let r = Record::new(&t, &p, &p, 1.0).unwrap();
        let b = r.beats();
        assert_eq!(b.len(), 2);
        assert!((b[1].t_end - 2.5).abs() < 1e-12);
        assert!((b[0].t_start - 0.5).abs() < 1e-12);
        let t: Vec<f64> = (0..=200).map(|i| i as f64 * 0.01).collect();
        let p = vec![1.0; t.len()];
        assert_eq!(Record::new(&t, &p, &p, 1.0).unwrap().beats().len(), 2);
    }
}
