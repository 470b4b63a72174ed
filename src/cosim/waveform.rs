//! The last coupled cycle of a run at the window ends: `DIR/waveform.csv` (what the clinical
//! run's `waveforms.png` draws).

use super::CosimError;
use crate::units::{mmhg_to_pa, pa_to_mmhg, ML_M3};
use std::path::Path;

/// The CSV header: time since the cycle's start, P_a, P_d and the lesion's flow.
pub const HEADER: &str = "t_s,p_a_mmhg,p_d_mmhg,q_ml_s";

/// P_a, P_d and the lesion flow over one cardiac cycle, the cycle's start first.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Waveform {
    /// Time since the cycle's start [s].
    pub t_s: Vec<f64>,
    /// Proximal pressure [Pa].
    pub p_a_pa: Vec<f64>,
    /// Distal pressure [Pa].
    pub p_d_pa: Vec<f64>,
    /// Flow through the lesion [m³/s].
    pub q_m3_s: Vec<f64>,
}

impl Waveform {
    /// The samples `(t, p_a, p_d, q)` with `t` made relative to its first value.
    pub fn new(t: &[f64], p_a: &[f64], p_d: &[f64], q: &[f64]) -> Self {
        let t0 = t.first().copied().unwrap_or(0.0);
        Self {
            t_s: t.iter().map(|t| t - t0).collect(),
            p_a_pa: p_a.to_vec(),
            p_d_pa: p_d.to_vec(),
            q_m3_s: q.to_vec(),
        }
    }

    /// Writes the CSV ([`HEADER`], mmHg and mL/s, 9 significant digits).
    pub fn write_csv(&self, path: &Path) -> Result<(), CosimError> {
        let mut text = String::with_capacity(48 * (self.t_s.len() + 1));
        text.push_str(HEADER);
        text.push('\n');
        for k in 0..self.t_s.len() {
            text.push_str(&format!(
                "{:.6},{:.9e},{:.9e},{:.9e}\n",
                self.t_s[k],
                pa_to_mmhg(self.p_a_pa[k]),
                pa_to_mmhg(self.p_d_pa[k]),
                self.q_m3_s[k] / ML_M3
            ));
        }
        std::fs::write(path, text).map_err(|source| CosimError::Io {
            path: path.into(),
            source,
        })
    }

    /// Reads a CSV that [`Waveform::write_csv`] wrote; a bad header or row is an error naming
    /// the file and the line.
    pub fn read_csv(path: &Path) -> Result<Self, CosimError> {
        let text = std::fs::read_to_string(path).map_err(|source| CosimError::Io {
            path: path.into(),
            source,
        })?;
        let bad = |line: usize, what: String| CosimError::Setup {
            field: "waveform.csv",
            detail: format!("{} line {line}: {what}", path.display()),
        };
        let mut lines = text.lines();
        match lines.next() {
            Some(h) if h.trim() == HEADER => {}
            other => {
                return Err(bad(
                    1,
                    format!("expected the header {HEADER:?}, found {other:?}"),
                ))
            }
        }
        let mut w = Waveform::default();
        for (i, line) in lines.enumerate().filter(|(_, l)| !l.trim().is_empty()) {
            let v: Vec<f64> = line
                .split(',')
                .map(|x| x.trim().parse::<f64>())
                .collect::<Result<_, _>>()
                .map_err(|e| bad(i + 2, e.to_string()))?;
            if v.len() != 4 {
                return Err(bad(i + 2, format!("{} columns, expected 4", v.len())));
            }
            w.t_s.push(v[0]);
            w.p_a_pa.push(mmhg_to_pa(v[1]));
            w.p_d_pa.push(mmhg_to_pa(v[2]));
            w.q_m3_s.push(v[3] * ML_M3);
        }
        Ok(w)
    }

    /// The time-mean flow over the cycle (trapezoidal) [m³/s]; 0 without two samples.
    pub fn q_mean_m3_s(&self) -> f64 {
        trapezoid_mean(&self.t_s, &self.q_m3_s)
    }
}

/// The trapezoidal time mean of `v` over `t`; 0 without two samples.
pub fn trapezoid_mean(t: &[f64], v: &[f64]) -> f64 {
    if t.len() < 2 || t[t.len() - 1] <= t[0] {
        return 0.0;
    }
    let area: f64 = t
        .windows(2)
        .zip(v.windows(2))
        .map(|(t, v)| 0.5 * (v[0] + v[1]) * (t[1] - t[0]))
        .sum();
    area / (t[t.len() - 1] - t[0])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The CSV round trip keeps the values to 9 significant digits; the mean of a linear
    /// ramp is its midpoint (the trapezoidal rule is exact there); a wrong header and a short
    /// row are errors naming the line.
    #[test]
    fn csv_round_trip_and_mean() {
        let t = [10.0, 10.25, 10.5, 10.75, 11.0];
        let q: Vec<f64> = t.iter().map(|t| (t - 10.0) * 2e-6).collect();
        let w = Waveform::new(&t, &[1.2e4; 5], &[1.1e4; 5], &q);
        assert_eq!(w.t_s[0], 0.0);
        assert!((w.q_mean_m3_s() - 1e-6).abs() < 1e-18);
        let dir = std::env::temp_dir().join(format!("hemocosim-waveform-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("waveform.csv");
        w.write_csv(&p).unwrap();
        let back = Waveform::read_csv(&p).unwrap();
        for (a, b) in back.p_a_pa.iter().zip(&w.p_a_pa) {
            assert!((a / b - 1.0).abs() < 1e-8);
        }
        assert_eq!(back.t_s, w.t_s);
        std::fs::write(&p, "t,p\n0,1\n").unwrap();
        let e = Waveform::read_csv(&p).unwrap_err().to_string();
        assert!(e.contains("line 1"), "{e}");
        std::fs::write(&p, format!("{HEADER}\n0,1,2\n")).unwrap();
        let e = Waveform::read_csv(&p).unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("3 columns"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
