//! The wave-free period of a beat (Sen et al. 2012): diastole runs from the dicrotic notch of
//! P_a to end-diastole; the window starts [`START_FRACTION`] into diastole and ends
//! [`END_MARGIN_S`] before end-diastole.
//!
//! A beat is analysed foot to foot: the record's beat window `[a, a + T)` is rotated to start at
//! its foot (end-diastole of the previous beat), using the periodicity of the converged state
//! (`p(t + T) = p(t)`), so that every beat is complete without the next one. The foot is found
//! by the intersecting tangents: the tangent to P_a at its steepest systolic rise meets the
//! horizontal through the lowest P_a of the half beat before that rise. (The P_a minimum alone
//! is no foot where diastole is flat: the minimum can then fall anywhere in diastole, and the
//! window with it.) On the rotated beat, resampled uniformly:
//! 1. the systolic peak is the P_a maximum;
//! 2. after the steepest systolic fall, the dicrotic notch is the first local minimum of P_a
//!    (dP/dt turns non-negative) or, where the fall only pauses (a shoulder), the point of largest
//!    curvature before dP/dt's local maximum; the last 5 % of the beat is not searched, so a
//!    waveform that falls without a pause until the next upstroke has no notch (an error);
//! 3. end-diastole is the foot one period later.

use super::record::{Beat, ClinicalError, Record};

/// The window starts this fraction of diastole after the dicrotic notch.
pub const START_FRACTION: f64 = 0.25;
/// The window ends this long before end-diastole [s].
pub const END_MARGIN_S: f64 = 0.005;

/// Fraction of the beat at its end where no notch is searched.
const TAIL_FRACTION: f64 = 0.05;

/// The landmarks of one beat and its wave-free window. Times are record times [s]; those of the
/// rotated beat that fall past the beat window are its periodic continuation (`t − T` is sampled).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct WaveFreeWindow {
    /// The beat window of the record this comes from.
    pub beat: Beat,
    /// Foot of the beat (start of the systolic upstroke, by intersecting tangents) [s].
    pub t_foot_s: f64,
    /// Systolic peak of P_a [s].
    pub t_peak_s: f64,
    /// Dicrotic notch (start of diastole) [s].
    pub t_notch_s: f64,
    /// End-diastole (the next foot) [s].
    pub t_end_diastole_s: f64,
    /// Start of the wave-free window [s].
    pub t_start_s: f64,
    /// End of the wave-free window [s].
    pub t_end_s: f64,
}

impl WaveFreeWindow {
    /// Duration of the wave-free window [s].
    pub fn duration_s(&self) -> f64 {
        self.t_end_s - self.t_start_s
    }

    /// Mean of `y` over the window, reading the periodic continuation where the window passes
    /// the beat's end.
    pub(crate) fn mean(&self, t: &[f64], y: &[f64]) -> f64 {
        periodic_integral(t, y, self.beat, self.t_start_s, self.t_end_s) / self.duration_s()
    }
}

/// ∫ y over `[s, e]` of the beat's periodic extension, `beat.t_start ≤ s ≤ e ≤ s + T`.
fn periodic_integral(t: &[f64], y: &[f64], beat: Beat, s: f64, e: f64) -> f64 {
    use super::record::integral;
    let period = beat.t_end - beat.t_start;
    let b = beat.t_end;
    if e <= b {
        integral(t, y, s, e)
    } else if s >= b {
        integral(t, y, s - period, e - period)
    } else {
        integral(t, y, s, b) + integral(t, y, beat.t_start, e - period)
    }
}

/// Value of the beat's periodic extension at `x ∈ [t_start, t_start + 2T)`.
fn periodic_value(t: &[f64], y: &[f64], beat: Beat, x: f64) -> f64 {
    let period = beat.t_end - beat.t_start;
    let x = if x >= beat.t_end { x - period } else { x };
    super::record::interp(t, y, x)
}

/// Finds the wave-free window of every whole beat of the record.
pub fn wave_free(record: &Record<'_>) -> Result<Vec<WaveFreeWindow>, ClinicalError> {
    record
        .beats()
        .into_iter()
        .enumerate()
        .map(|(k, beat)| beat_window(record, k, beat))
        .collect()
}

fn beat_window(r: &Record<'_>, k: usize, beat: Beat) -> Result<WaveFreeWindow, ClinicalError> {
    let period = r.period_s;
    // Uniform resampling at least as fine as the record and as 1/400 of the beat.
    let in_beat =
        r.t.iter()
            .filter(|&&x| x >= beat.t_start && x < beat.t_end)
            .count();
    let n = in_beat.max(400);
    let h = period / n as f64;

    let t_foot = foot(r, beat, n);
    // The rotated beat, foot to foot (n + 1 samples, the last is the next foot).
    let p: Vec<f64> = (0..=n)
        .map(|i| periodic_value(r.t, r.p_a, beat, t_foot + i as f64 * h))
        .collect();
    let time = |i: usize| t_foot + i as f64 * h;

    let peak = argmax(&p[..n]);
    let t_peak = time(peak);
    let no_notch = ClinicalError::NoDicroticNotch {
        beat: k,
        t_peak_s: t_peak,
    };
    let last = ((1.0 - TAIL_FRACTION) * n as f64) as usize;
    // No pulse (a flat or nearly flat P_a) has no systole and so no notch.
    let pulse = p[peak] - p[0];
    if peak + 3 >= last || pulse <= 1e-9 * p[peak].abs().max(1.0) {
        return Err(no_notch);
    }
    // Forward differences: dp[i] = p[i+1] − p[i].
    let dp: Vec<f64> = p.windows(2).map(|w| w[1] - w[0]).collect();
    let steep = peak + argmin(&dp[peak..last]);
    if dp[steep] >= 0.0 {
        return Err(no_notch);
    }
    let mut notch = None;
    for j in steep + 1..last {
        if dp[j] >= 0.0 {
            // P_a stops falling between samples j and j + 1: the notch is the lower of the two.
            notch = Some(if p[j] <= p[j + 1] { j } else { j + 1 });
            break;
        }
        // A shoulder: dp has a local maximum well above its steepest value.
        if j + 1 < last && dp[j] > dp[j - 1] && dp[j] >= dp[j + 1] {
            let rise = dp[j] - dp[steep];
            let later_min = dp[j + 1..last]
                .iter()
                .cloned()
                .fold(f64::INFINITY, f64::min);
            if rise > 0.1 * dp[steep].abs() && later_min < dp[j] - 0.05 * dp[steep].abs() {
                // Largest curvature between the steepest fall and the shoulder.
                let curv = (steep + 1..=j)
                    .max_by(|&a, &b| (dp[a] - dp[a - 1]).total_cmp(&(dp[b] - dp[b - 1])))
                    .unwrap_or(j);
                notch = Some(curv);
                break;
            }
        }
    }
    let notch = notch.ok_or(no_notch)?;
    let t_notch = time(notch);
    let t_ed = t_foot + period;
    let t_start = t_notch + START_FRACTION * (t_ed - t_notch);
    let t_end = t_ed - END_MARGIN_S;
    if t_end <= t_start {
        return Err(ClinicalError::EmptyWindow {
            beat: k,
            notch_s: t_notch,
            end_s: t_ed,
        });
    }
    Ok(WaveFreeWindow {
        beat,
        t_foot_s: t_foot,
        t_peak_s: t_peak,
        t_notch_s: t_notch,
        t_end_diastole_s: t_ed,
        t_start_s: t_start,
        t_end_s: t_end,
    })
}

/// The foot of `beat` sampled at `n` uniform points (intersecting tangents, see the module
/// documentation), in `[beat.t_start, beat.t_end)`.
fn foot(r: &Record<'_>, beat: Beat, n: usize) -> f64 {
    let period = beat.t_end - beat.t_start;
    let h = period / n as f64;
    let p: Vec<f64> = (0..n)
        .map(|i| super::record::interp(r.t, r.p_a, beat.t_start + i as f64 * h))
        .collect();
    let next = |i: usize| p[(i + 1) % n];
    // steepest rise over the cyclic beat, between samples `up` and `up + 1`
    let rise: Vec<f64> = (0..n).map(|i| next(i) - p[i]).collect();
    let up = argmax(&rise);
    let slope = (next(up) - p[up]) / h;
    let p_mid = 0.5 * (p[up] + next(up));
    let p_min = (0..=n / 2)
        .map(|k| p[(up + n - k) % n])
        .fold(f64::INFINITY, f64::min);
    let t = beat.t_start + (up as f64 + 0.5) * h;
    let t_foot = if slope > 0.0 {
        t - (p_mid - p_min) / slope
    } else {
        t
    };
    beat.t_start + (t_foot - beat.t_start).rem_euclid(period)
}

fn argmax(v: &[f64]) -> usize {
    (0..v.len()).fold(0, |m, i| if v[i] > v[m] { i } else { m })
}

fn argmin(v: &[f64]) -> usize {
    (0..v.len()).fold(0, |m, i| if v[i] < v[m] { i } else { m })
}
