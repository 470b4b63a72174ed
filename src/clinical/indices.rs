//! FFR, iFR and pressure drop from a validated [`Record`].

use super::record::{mean, ClinicalError, Record};
use super::wave_free::{wave_free, WaveFreeWindow};
use crate::units::pa_to_mmhg;

/// FFR at or below this is functionally significant (FAME, DEFER trials).
pub const FFR_CUTOFF: f64 = 0.80;
/// iFR at or below this is functionally significant (DEFINE-FLAIR, iFR-SWEDEHEART).
pub const IFR_CUTOFF: f64 = 0.89;

/// Fractional flow reserve over the record's whole beats.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Ffr {
    /// mean P_d / mean P_a (dimensionless).
    pub value: f64,
    /// Mean proximal pressure [Pa].
    pub p_a_mean_pa: f64,
    /// Mean distal pressure [Pa].
    pub p_d_mean_pa: f64,
    /// Whole beats averaged.
    pub beats: usize,
}

impl Ffr {
    /// `value ≤ FFR_CUTOFF`.
    pub fn significant(&self) -> bool {
        self.value <= FFR_CUTOFF
    }
}

/// Instantaneous wave-free ratio, averaged over beats.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Ifr {
    /// Mean over beats of the per-beat ratio (dimensionless).
    pub value: f64,
    /// Per-beat ratios, oldest first.
    pub per_beat: Vec<f64>,
    /// The detected wave-free windows, one per beat.
    pub windows: Vec<WaveFreeWindow>,
}

impl Ifr {
    /// `value ≤ IFR_CUTOFF`.
    pub fn significant(&self) -> bool {
        self.value <= IFR_CUTOFF
    }
}

/// Pressure drop P_a − P_d.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PressureDrop {
    /// Mean over whole beats [Pa].
    pub mean_pa: f64,
    /// Largest value over whole beats [Pa].
    pub peak_pa: f64,
    /// Mean over the wave-free windows, averaged over beats [Pa].
    pub wave_free_mean_pa: f64,
}

impl PressureDrop {
    /// Mean [mmHg].
    pub fn mean_mmhg(&self) -> f64 {
        pa_to_mmhg(self.mean_pa)
    }
    /// Peak [mmHg].
    pub fn peak_mmhg(&self) -> f64 {
        pa_to_mmhg(self.peak_pa)
    }
    /// Wave-free mean [mmHg].
    pub fn wave_free_mean_mmhg(&self) -> f64 {
        pa_to_mmhg(self.wave_free_mean_pa)
    }
}

/// The span of the whole beats: `[first start, last end]`.
fn span(r: &Record<'_>) -> (f64, f64, usize) {
    let beats = r.beats();
    (beats[0].t_start, beats[beats.len() - 1].t_end, beats.len())
}

/// FFR = mean P_d / mean P_a over whole cardiac cycles (feed it a hyperaemic record).
pub fn ffr(r: &Record<'_>) -> Result<Ffr, ClinicalError> {
    let (a, b, beats) = span(r);
    let p_a = mean(r.t, r.p_a, a, b);
    let p_d = mean(r.t, r.p_d, a, b);
    if p_a <= 0.0 {
        return Err(ClinicalError::NonPositivePressure {
            what: "whole beats",
            p_pa: p_a,
        });
    }
    Ok(Ffr {
        value: p_d / p_a,
        p_a_mean_pa: p_a,
        p_d_mean_pa: p_d,
        beats,
    })
}

/// iFR = mean P_d / mean P_a over each beat's wave-free window, averaged over beats (feed it a
/// resting record).
pub fn ifr(r: &Record<'_>) -> Result<Ifr, ClinicalError> {
    let windows = wave_free(r)?;
    let mut per_beat = Vec::with_capacity(windows.len());
    for w in &windows {
        let p_a = w.mean(r.t, r.p_a);
        if p_a <= 0.0 {
            return Err(ClinicalError::NonPositivePressure {
                what: "the wave-free window",
                p_pa: p_a,
            });
        }
        per_beat.push(w.mean(r.t, r.p_d) / p_a);
    }
    let value = per_beat.iter().sum::<f64>() / per_beat.len() as f64;
    Ok(Ifr {
        value,
        per_beat,
        windows,
    })
}

/// Pressure drop statistics over whole beats and wave-free windows.
pub fn pressure_drop(r: &Record<'_>) -> Result<PressureDrop, ClinicalError> {
    let (a, b, _) = span(r);
    let dp: Vec<f64> = r.p_a.iter().zip(r.p_d).map(|(x, y)| x - y).collect();
    let mean_pa = mean(r.t, &dp, a, b);
    let peak_pa =
        r.t.iter()
            .zip(&dp)
            .filter(|(t, _)| **t >= a && **t <= b)
            .map(|(_, v)| *v)
            .fold(f64::NEG_INFINITY, f64::max);
    let windows = wave_free(r)?;
    let wave_free_mean_pa =
        windows.iter().map(|w| w.mean(r.t, &dp)).sum::<f64>() / windows.len() as f64;
    Ok(PressureDrop {
        mean_pa,
        peak_pa,
        wave_free_mean_pa,
    })
}
