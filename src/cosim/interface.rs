//! The one codec between the wire messages and the coupling vectors.
//!
//! The [`Coupler`](crate::coupling::Coupler) iterates on two plain vectors; this module is the
//! only place that knows their layout and scaling:
//! - `y` (1D → 2D, what the network reports at a window end): [`InterfaceSample`], laid out as
//!   `[Q [m³/s], P_proximal [Pa], P_distal [Pa]]`; it travels as an
//!   [`InterfaceState`] and the 2D side reads it linearly in time over the window (its
//!   subcycling);
//! - `x` (2D → 1D, the fixed-point unknown): the 2D answer's linearisation
//!   `ΔP(Q) = ΔP + dΔP/dQ·(Q − Q_lin)` ([`ExternalLesion`], built from a
//!   [`LesionResponse`] by [`ExternalLesion::from_response`]), laid out as
//!   `[ΔP [Pa], Q_lin [mL/s], dΔP/dQ [Pa·s/mL]]`. The flows are scaled to mL so that every
//!   component is O(1–1000), which keeps the accelerators' least squares well conditioned.
//!   Convergence is judged per group: [`X_GROUPS`] (the pressure `ΔP`, the flow `Q_lin`).
//!
//! Decoding applies the inverse scaling in one multiplication (`x[1] · 1e-6`,
//! `x[2] · 1e6`), exactly as encoding applied it: the same numbers take the same path on
//! every transport and in replay.

use crate::msgs::InterfaceState;
#[cfg(doc)]
use crate::msgs::LesionResponse;
use crate::network1d::lumped::{ExternalLesion, PressureDrop as _, YoungTsai};
use crate::network1d::tube::Blood;
use std::ops::Range;

/// Length of the 1D → 2D vector `y`.
pub const Y_LEN: usize = 3;
/// Index of the interface flow `Q` [m³/s] in `y`.
pub const Y_Q: usize = 0;
/// Index of the proximal pressure `P_proximal` [Pa] in `y`.
pub const Y_P_PROXIMAL: usize = 1;
/// Index of the distal pressure `P_distal` [Pa] in `y`.
pub const Y_P_DISTAL: usize = 2;

/// Length of the 2D → 1D vector `x`.
pub const X_LEN: usize = 3;
/// Index of the pressure drop `ΔP` [Pa] in `x`.
pub const X_DP: usize = 0;
/// Index of the linearisation flow `Q_lin` [mL/s] in `x`.
pub const X_Q_LIN: usize = 1;
/// Index of the slope `dΔP/dQ` [Pa·s/mL] in `x`.
pub const X_DDP_DQ: usize = 2;
/// The convergence groups of `x`: the pressure drop, the linearisation flow.
pub const X_GROUPS: [Range<usize>; 2] = [X_DP..X_DP + 1, X_Q_LIN..X_Q_LIN + 1];

/// mL per m³: the scaling of flows in `x`.
const ML_PER_M3: f64 = 1e6;
/// m³ per mL.
const M3_PER_ML: f64 = 1e-6;

/// What the 1D network reports at the interface (the vector `y`), SI.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct InterfaceSample {
    /// Flow into the lesion `Q` [m³/s].
    pub q: f64,
    /// Pressure at the proximal end `P_proximal` [Pa].
    pub p_proximal: f64,
    /// Pressure at the distal end `P_distal` [Pa].
    pub p_distal: f64,
}

impl InterfaceSample {
    /// The sample carried by an interface message.
    pub fn from_state(s: &InterfaceState) -> Self {
        Self {
            q: s.q_in_m3_s,
            p_proximal: s.p_proximal_pa,
            p_distal: s.p_distal_pa,
        }
    }

    /// The sample read from a `y` vector (at least [`Y_LEN`] long).
    pub fn from_y(y: &[f64]) -> Self {
        Self {
            q: y[Y_Q],
            p_proximal: y[Y_P_PROXIMAL],
            p_distal: y[Y_P_DISTAL],
        }
    }

    /// The `y` vector.
    pub fn to_y(self) -> [f64; Y_LEN] {
        let mut y = [0.0; Y_LEN];
        y[Y_Q] = self.q;
        y[Y_P_PROXIMAL] = self.p_proximal;
        y[Y_P_DISTAL] = self.p_distal;
        y
    }

    /// An interface message at `time_s` over a window of `dt_s` carrying this sample; step,
    /// iteration and the run's sequence fields stay at their defaults.
    pub fn to_state(self, time_s: f64, dt_s: f64, flags: u32) -> InterfaceState {
        InterfaceState {
            time_s,
            dt_s,
            q_in_m3_s: self.q,
            p_proximal_pa: self.p_proximal,
            p_distal_pa: self.p_distal,
            flags,
            ..Default::default()
        }
    }
}

/// The `x` vector of the 2D answer's linearisation `lesion` (flows in mL).
pub fn lesion_to_x(lesion: &ExternalLesion) -> [f64; X_LEN] {
    let mut x = [0.0; X_LEN];
    x[X_DP] = lesion.dp;
    x[X_Q_LIN] = lesion.q0 * ML_PER_M3;
    x[X_DDP_DQ] = lesion.ddp_dq * M3_PER_ML;
    x
}

/// The linearisation read from an `x` vector (at least [`X_LEN`] long), SI.
pub fn lesion_from_x(x: &[f64]) -> ExternalLesion {
    ExternalLesion {
        dp: x[X_DP],
        q0: x[X_Q_LIN] * M3_PER_ML,
        ddp_dq: x[X_DDP_DQ] * ML_PER_M3,
    }
}

/// The coupling's first guess of `x`, before any 2D answer: the Young–Tsai lumped lesion
/// `model` linearised at flow `q` [m³/s].
pub fn young_tsai_x(model: &YoungTsai, q: f64, blood: &Blood) -> [f64; X_LEN] {
    let (dp, ddp_dq) = model.pressure_drop(q, 0.0, blood);
    lesion_to_x(&ExternalLesion { dp, ddp_dq, q0: q })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The layout round trip: a sample through `y` and a message comes back unchanged, and a
    /// linearisation through `x` comes back within one rounding of each scaled component
    /// (checked against the value itself: scaling by 1e6 then 1e-6 is exact or one ulp off).
    #[test]
    fn round_trips() {
        let s = InterfaceSample {
            q: 1.234e-6,
            p_proximal: 12_000.5,
            p_distal: 11_000.25,
        };
        assert_eq!(InterfaceSample::from_y(&s.to_y()), s);
        assert_eq!(InterfaceSample::from_state(&s.to_state(1.0, 1e-3, 0)), s);
        let l = ExternalLesion {
            dp: 230.8,
            q0: 1.81e-6,
            ddp_dq: 7.5e7,
        };
        let back = lesion_from_x(&lesion_to_x(&l));
        assert_eq!(back.dp, l.dp);
        assert!((back.q0 - l.q0).abs() <= f64::EPSILON * l.q0);
        assert!((back.ddp_dq - l.ddp_dq).abs() <= f64::EPSILON * l.ddp_dq);
        let x = lesion_to_x(&l);
        assert!((x[X_Q_LIN] - 1.81).abs() < 1e-12 && (x[X_DDP_DQ] - 75.0).abs() < 1e-9);
    }

    /// The groups cover the pressure and the flow component, one each.
    #[test]
    fn groups_are_pressure_then_flow() {
        assert_eq!(X_GROUPS, [0..1, 1..2]);
    }
}
