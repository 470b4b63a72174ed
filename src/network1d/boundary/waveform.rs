//! Periodic tables of (t, value) samples: inlet flow or pressure waveforms and the coronary
//! intramyocardial pressure, read from openBF's two-column format or given inline.

use serde::{Deserialize, Serialize};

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
}
