//! The periodic boundary waveform of a pulsatile run: inflow Q(t) and outlet pressure P_out(t)
//! over one period, sampled at increasing times from 0 and interpolated linearly in between.
//!
//! It comes from a CSV file (`[flow] waveform_csv`, read by [`Waveform::parse_csv`]) or from
//! another model (the 1D network's lesion inflow and distal pressure in the study), and is checked
//! by [`Waveform::validate`] either way.

use serde::Serialize;

/// A periodic waveform: t [s], Q [m³/s], P_out [Pa].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Waveform {
    /// Sample times [s], from 0, increasing.
    pub t: Vec<f64>,
    /// Flow [m³/s].
    pub q: Vec<f64>,
    /// Outlet pressure [Pa].
    pub p_out: Vec<f64>,
    /// Period [s] (the last time; the waveform is periodic).
    pub period: f64,
}

/// Why samples are not a usable waveform.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WaveformError {
    /// A CSV line is not three numbers.
    #[error("line {line} is not three numbers t, Q, P_out")]
    Line {
        /// The line (1-based).
        line: usize,
    },
    /// Fewer than four samples.
    #[error("needs at least 4 rows")]
    TooShort,
    /// The first time is not 0.
    #[error("the first time must be 0, got {0}")]
    FirstTime(f64),
    /// The times do not increase strictly.
    #[error("time must increase (row {row})")]
    NotIncreasing {
        /// The first row (1-based, the first sample is row 1) whose time is not larger.
        row: usize,
    },
    /// The three series differ in length.
    #[error("t, Q and P_out must have one value per sample, got {t}, {q} and {p_out}")]
    Lengths {
        /// Times.
        t: usize,
        /// Flows.
        q: usize,
        /// Pressures.
        p_out: usize,
    },
    /// The period is not the last time.
    #[error("the period must be the last time {last} s, got {period} s")]
    Period {
        /// The period given [s].
        period: f64,
        /// The last time [s].
        last: f64,
    },
}

impl Waveform {
    /// Linear interpolation at time t (periodic), (Q, P_out).
    pub fn at(&self, t: f64) -> (f64, f64) {
        let t = t.rem_euclid(self.period);
        let k = self
            .t
            .partition_point(|&x| x <= t)
            .clamp(1, self.t.len() - 1);
        let s = ((t - self.t[k - 1]) / (self.t[k] - self.t[k - 1])).clamp(0.0, 1.0);
        (
            self.q[k - 1] + s * (self.q[k] - self.q[k - 1]),
            self.p_out[k - 1] + s * (self.p_out[k] - self.p_out[k - 1]),
        )
    }

    /// Reads CSV text: t [s], Q [m³/s], P_out [Pa] per line; a header line, blank lines and
    /// `#` comments are skipped. The result is validated.
    pub fn parse_csv(text: &str) -> Result<Waveform, WaveformError> {
        let (mut t, mut q, mut p) = (Vec::new(), Vec::new(), Vec::new());
        for (k, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let vals: Vec<Option<f64>> = line.split(',').map(|s| s.trim().parse().ok()).collect();
            match vals.as_slice() {
                [Some(a), Some(b), Some(c)] => {
                    t.push(*a);
                    q.push(*b);
                    p.push(*c);
                }
                _ if t.is_empty() && k == 0 => continue,
                _ => return Err(WaveformError::Line { line: k + 1 }),
            }
        }
        let period = t.last().copied().unwrap_or(0.0);
        let w = Waveform {
            t,
            q,
            p_out: p,
            period,
        };
        w.validate()?;
        Ok(w)
    }

    /// Checks the samples: at least 4, one (t, Q, P_out) each, times strictly increasing from 0,
    /// the period the last time.
    pub fn validate(&self) -> Result<(), WaveformError> {
        let t = &self.t;
        if t.len() != self.q.len() || t.len() != self.p_out.len() {
            return Err(WaveformError::Lengths {
                t: t.len(),
                q: self.q.len(),
                p_out: self.p_out.len(),
            });
        }
        if t.len() < 4 {
            return Err(WaveformError::TooShort);
        }
        if t[0] != 0.0 {
            return Err(WaveformError::FirstTime(t[0]));
        }
        if let Some(k) = t.windows(2).position(|w| !(w[1] > w[0])) {
            return Err(WaveformError::NotIncreasing { row: k + 2 });
        }
        let last = t[t.len() - 1];
        // `!=` rather than `!(==)`: a NaN period is refused too
        if self.period != last {
            return Err(WaveformError::Period {
                period: self.period,
                last,
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Interpolation reproduces the samples, is linear between them and periodic (hand values).
    #[test]
    fn at_interpolates_periodically() {
        let w = Waveform::parse_csv("t,q,p\n0,1,10\n1,3,30\n2,5,10\n4,1,10\n").unwrap();
        assert_eq!(w.period, 4.0);
        assert_eq!(w.at(1.0), (3.0, 30.0));
        assert_eq!(w.at(0.5), (2.0, 20.0));
        assert_eq!(w.at(3.0), (3.0, 10.0));
        assert_eq!(w.at(4.5), w.at(0.5));
    }

    /// Each broken rule is named: a bad line (1-based), too few rows, a first time other than
    /// 0, a time that does not increase (its row), a period that is not the last time.
    #[test]
    fn bad_samples_are_refused() {
        assert_eq!(
            Waveform::parse_csv("t,q,p\n0,1,2\nx,1,2\n"),
            Err(WaveformError::Line { line: 3 })
        );
        assert_eq!(
            Waveform::parse_csv("0,1,2\n1,1,2\n2,1,2\n"),
            Err(WaveformError::TooShort)
        );
        assert_eq!(
            Waveform::parse_csv("0.1,1,2\n1,1,2\n2,1,2\n3,1,2\n"),
            Err(WaveformError::FirstTime(0.1))
        );
        assert_eq!(
            Waveform::parse_csv("0,1,2\n1,1,2\n1,1,2\n3,1,2\n"),
            Err(WaveformError::NotIncreasing { row: 3 })
        );
        let mut w = Waveform::parse_csv("0,1,2\n1,1,2\n2,1,2\n3,1,2\n").unwrap();
        w.period = 2.0;
        assert!(matches!(w.validate(), Err(WaveformError::Period { .. })));
    }
}
