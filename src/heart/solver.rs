//! The heart's time step: one implicit (BDF2) step of the ventricle and both valves against a
//! linear relation at the aortic root, solved as two nested, bracketed scalar root searches
//! (every function involved is strictly monotone, so each search is guaranteed to converge).

use super::params::{HeartParams, ParamError};
use crate::units::ML_M3;
use serde::{Deserialize, Serialize};
use std::cell::Cell;

/// Coefficients of the variable-step BDF2 derivative
/// ẏⁿ⁺¹ ≈ a₀ yⁿ⁺¹ + a₁ yⁿ + a₂ yⁿ⁻¹ (ω = Δtₙ/Δtₙ₋₁):
/// a₀ = (1+2ω)/((1+ω)Δt), a₁ = −(1+ω)/Δt, a₂ = ω²/((1+ω)Δt).
/// Falls back to backward Euler (a₀ = 1/Δt, a₁ = −1/Δt, a₂ = 0) on the first step
/// (`dt_prev == 0`) and when ω > 2 (BDF2 is zero-stable only for ω < 1 + √2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bdf2 {
    /// Coefficient of yⁿ⁺¹ [1/s].
    pub a0: f64,
    /// Coefficient of yⁿ [1/s].
    pub a1: f64,
    /// Coefficient of yⁿ⁻¹ [1/s].
    pub a2: f64,
}

impl Bdf2 {
    /// Coefficients for the step `dt` after a step `dt_prev` (0: no history).
    pub fn new(dt: f64, dt_prev: f64) -> Self {
        if dt_prev <= 0.0 || dt / dt_prev > 2.0 {
            return Bdf2 {
                a0: 1.0 / dt,
                a1: -1.0 / dt,
                a2: 0.0,
            };
        }
        let w = dt / dt_prev;
        Bdf2 {
            a0: (1.0 + 2.0 * w) / ((1.0 + w) * dt),
            a1: -(1.0 + w) / dt,
            a2: w * w / ((1.0 + w) * dt),
        }
    }

    /// The known part a₁ yⁿ + a₂ yⁿ⁻¹.
    pub fn history(&self, y: f64, y_prev: f64) -> f64 {
        self.a1 * y + self.a2 * y_prev
    }
}

/// Plain-data state of the heart (copy it to checkpoint, assign it back to restore).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HeartState {
    /// Time t [s] of this state; the activation is periodic in t.
    pub t: f64,
    /// Left-ventricular volume V [m³].
    pub volume: f64,
    /// Aortic-valve flow Q_av [m³/s] (through the outflow inertance).
    pub aortic_flow: f64,
    /// Pressure drop across the aortic valve P_out − P_ao [Pa] (P_out: between the outflow
    /// inertance and the valve); the starting guess of the next step.
    pub outflow_drop: f64,
    /// Volume one step earlier [m³] (BDF2 history).
    pub volume_prev: f64,
    /// Aortic flow one step earlier [m³/s] (BDF2 history).
    pub aortic_flow_prev: f64,
    /// Length of the step that produced this state [s]; 0 = no history (first step is backward
    /// Euler).
    pub dt_prev: f64,
}

impl HeartState {
    /// A resting start at t = 0: volume `volume` [m³], no flow.
    pub fn at_rest(volume: f64) -> Self {
        HeartState {
            t: 0.0,
            volume,
            aortic_flow: 0.0,
            outflow_drop: 0.0,
            volume_prev: volume,
            aortic_flow_prev: 0.0,
            dt_prev: 0.0,
        }
    }
}

impl Default for HeartState {
    /// 120 mL at rest.
    fn default() -> Self {
        HeartState::at_rest(120.0 * ML_M3)
    }
}

/// The aortic root's answer to the heart for one step, linear in the aortic flow:
/// P_ao = p0 + z·Q_av at the new time level.
///
/// - a given aortic pressure (explicit coupling): `LinearLoad::pressure(p)` (z = 0);
/// - the 1D network's inlet: p0 and z from the outgoing characteristic linearised at the
///   inlet, z = ρc/A (the characteristic impedance);
/// - a Windkessel: [`super::WindkesselState::load`] gives the exact discrete relation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LinearLoad {
    /// Aortic pressure at zero flow p0 [Pa].
    pub p0: f64,
    /// Load impedance z = ∂P_ao/∂Q [Pa·s/m³], ≥ 0.
    pub z: f64,
}

impl LinearLoad {
    /// A prescribed aortic pressure `p` [Pa].
    pub fn pressure(p: f64) -> Self {
        LinearLoad { p0: p, z: 0.0 }
    }
}

/// What one heart step produced (all at the new time level).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HeartStep {
    /// Aortic-valve flow into the aortic root Q_av [m³/s].
    pub aortic_flow: f64,
    /// Aortic-root pressure P_ao = p0 + z·Q_av [Pa].
    pub aortic_pressure: f64,
    /// Left-ventricular pressure P_lv [Pa].
    pub lv_pressure: f64,
    /// Mitral flow Q_mv [m³/s].
    pub mitral_flow: f64,
    /// Elastance E(t) [Pa/m³].
    pub elastance: f64,
    /// Sensitivity of the aortic flow to the load's p0, ∂Q_av/∂p0 [m³/(Pa·s)] (for Newton or
    /// quasi-Newton coupling with the 1D inlet).
    pub dq_dp0: f64,
    /// Iterations used: outer (volume balance) plus all inner (aortic-valve) root-search
    /// iterations.
    pub iterations: u32,
    /// Final residual of the volume balance [mL/s].
    pub residual: f64,
}

/// Why a heart step failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StepError {
    /// Δt is not finite and > 0.
    #[error("heart step: dt = {dt} s must be finite and > 0")]
    BadTimeStep {
        /// The rejected step [s].
        dt: f64,
    },
    /// The load is not finite or z < 0.
    #[error(
        "heart step at t = {t} s: load p0 = {p0} Pa, z = {z} Pa·s/m³ must be finite with z >= 0"
    )]
    BadLoad {
        /// Time [s].
        t: f64,
        /// p0 [Pa].
        p0: f64,
        /// z [Pa·s/m³].
        z: f64,
    },
    /// Newton did not converge.
    #[error("heart step at t = {t} s: Newton did not converge in {iterations} iterations (scaled residual {residual:e})")]
    NoConvergence {
        /// Time [s] of the new level.
        t: f64,
        /// Iterations done.
        iterations: u32,
        /// Last scaled residual.
        residual: f64,
    },
    /// The ventricle volume became negative.
    #[error("heart step at t = {t} s: left-ventricular volume {volume_ml} mL is negative")]
    NegativeVolume {
        /// Time [s].
        t: f64,
        /// Volume [mL].
        volume_ml: f64,
    },
}

/// Residual scale of the volume balance: 1 mL/s.
const SCALE_Q: f64 = 1e-6;
/// Relative tolerance of the two scalar solves (on the unknown's update).
const REL_TOL: f64 = 1e-13;
/// Iteration limit of each scalar solve (bisection alone would need ~110 for a double).
const MAX_ITER: u32 = 200;

/// Root of a strictly increasing function `f` (returning value and derivative) in the bracket
/// `[lo, hi]`, by Newton steps safeguarded with bisection; stops when the update is below
/// `tol` or the bracket collapses. Returns (root, iterations) or `None` after `MAX_ITER`.
fn monotone_root(
    mut f: impl FnMut(f64) -> (f64, f64),
    mut lo: f64,
    mut hi: f64,
    mut x: f64,
    tol: f64,
) -> Option<(f64, u32)> {
    for it in 1..=MAX_ITER {
        let (fx, dfx) = f(x);
        if fx == 0.0 {
            return Some((x, it));
        }
        if fx < 0.0 {
            lo = x;
        } else {
            hi = x;
        }
        let newton = x - fx / dfx;
        let next = if dfx > 0.0 && newton > lo && newton < hi {
            newton
        } else {
            0.5 * (lo + hi)
        };
        if (next - x).abs() <= tol || hi - lo <= tol {
            return Some((next, it));
        }
        x = next;
    }
    None
}

/// The stepper: holds the validated parameters and the activation normalisation; no state.
#[derive(Debug, Clone)]
pub struct HeartSolver {
    params: HeartParams,
    k_act: f64,
}

impl HeartSolver {
    /// Validates `params` and prepares the stepper.
    pub fn new(params: HeartParams) -> Result<Self, ParamError> {
        params.validate()?;
        let k_act = params.ventricle.activation.normalisation(params.period);
        Ok(HeartSolver { params, k_act })
    }

    /// The parameters.
    pub fn params(&self) -> &HeartParams {
        &self.params
    }

    /// Activation A(t), elastance E(t) and rest volume V_rest(t).
    pub fn elastance(&self, t: f64) -> (f64, f64, f64) {
        let v = &self.params.ventricle;
        let a = v.activation.value(t, self.params.period, self.k_act);
        let e = v.e_min + (v.e_max - v.e_min) * a;
        let v_rest = v.v_rest_systolic + (1.0 - a) * (v.v_rest_diastolic - v.v_rest_systolic);
        (a, e, v_rest)
    }

    /// LV pressure of a state [Pa].
    pub fn lv_pressure(&self, state: &HeartState) -> f64 {
        let (_, e, vr) = self.elastance(state.t);
        e * (state.volume - vr)
    }

    /// Advances `state` by `dt` against `load` (see the module docs for the equations) and
    /// returns the flow into the aortic root with the other outputs. On error `state` is left
    /// unchanged.
    pub fn step(
        &self,
        state: &mut HeartState,
        dt: f64,
        load: LinearLoad,
    ) -> Result<HeartStep, StepError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(StepError::BadTimeStep { dt });
        }
        if !(load.p0.is_finite() && load.z.is_finite() && load.z >= 0.0) {
            return Err(StepError::BadLoad {
                t: state.t,
                p0: load.p0,
                z: load.z,
            });
        }
        let p = &self.params;
        let t1 = state.t + dt;
        let (_, e, vr) = self.elastance(t1);
        let c = Bdf2::new(dt, state.dt_prev);
        let hv = c.history(state.volume, state.volume_prev);
        let hq = c.history(state.aortic_flow, state.aortic_flow_prev);
        let l = p.ventricle.inductance;
        let p_la = p.atrium.pressure;

        // Aortic valve written with its pressure drop D = P_out − P_ao as unknown:
        // Q_av = g(D) (strictly increasing). Eliminating P_out = p0 + z·g(D) + D, the inertance
        // equation for a given P_lv is the increasing scalar equation
        //   F(D) = (L·a₀ + z)·g(D) + D + c = 0,  c = L·h_Q + p0 − P_lv,
        // with its root in [min(0, −c), max(0, −c)].
        let av = p.aortic_valve;
        let lz = l * c.a0 + load.z;
        let mut inner_iter = 0;
        let solve_drop = |plv: f64, guess: f64, count: &mut u32| -> Option<f64> {
            let cc = l * hq + load.p0 - plv;
            let (lo, hi) = ((-cc).min(0.0), (-cc).max(0.0));
            let tol = REL_TOL * cc.abs().max(1.0);
            let (d, it) = monotone_root(
                |d| {
                    let (g, dg) = av.flow(d);
                    (lz * g + d + cc, lz * dg + 1.0)
                },
                lo,
                hi,
                guess.clamp(lo, hi),
                tol,
            )?;
            *count += it;
            Some(d)
        };
        // Volume balance R(V) = a₀V + h_V − Q_mv(P_la − P_lv(V)) + g(D(V)) = 0 is increasing in V
        // with slope ≥ a₀, so from a guess V* the root lies between V* and V* − R(V*)/a₀.
        let d_guess = Cell::new(state.outflow_drop);
        let failed = Cell::new(false);
        let mut balance = |v: f64| -> (f64, f64) {
            let plv = e * (v - vr);
            let d = match solve_drop(plv, d_guess.get(), &mut inner_iter) {
                Some(d) => d,
                None => {
                    failed.set(true);
                    d_guess.get()
                }
            };
            d_guess.set(d);
            let (qmv, dqmv) = p.mitral_valve.flow(p_la - plv);
            let (g, dg) = av.flow(d);
            let dd_dv = e / (lz * dg + 1.0);
            (c.a0 * v + hv - qmv + g, c.a0 + dqmv * e + dg * dd_dv)
        };
        let v0 = state.volume;
        let r0 = balance(v0).0;
        let v1 = v0 - r0 / c.a0;
        let (lo, hi) = (v0.min(v1), v0.max(v1));
        let tol = REL_TOL * v0.abs().max(ML_M3);
        let root = monotone_root(&mut balance, lo, hi, v1, tol);
        let (res, _) = match root {
            Some((v, _)) => balance(v),
            None => (f64::NAN, 0.0),
        };
        let Some((v, outer_iter)) = root.filter(|_| !failed.get()) else {
            return Err(StepError::NoConvergence {
                t: t1,
                iterations: MAX_ITER,
                residual: f64::NAN,
            });
        };
        let plv = e * (v - vr);
        let d = d_guess.get();
        let (q, dg) = av.flow(d);
        if v < 0.0 {
            return Err(StepError::NegativeVolume {
                t: t1,
                volume_ml: v / ML_M3,
            });
        }
        // Sensitivity: J·(dV, dD) = −(0, 1) for ∂/∂p0, J = [[a₀ + Q_mv'·E, g'], [−E, (La₀+z)g' + 1]].
        let dqmv = p.mitral_valve.flow(p_la - plv).1;
        let (j11, j12, j21, j22) = (c.a0 + dqmv * e, dg, -e, lz * dg + 1.0);
        let det = j11 * j22 - j12 * j21;
        let dq_dp0 = dg * (-j11 / det);
        let iterations = outer_iter + inner_iter;
        let norm = res.abs() / SCALE_Q;
        let out = HeartStep {
            aortic_flow: q,
            aortic_pressure: load.p0 + load.z * q,
            lv_pressure: plv,
            mitral_flow: p.mitral_valve.flow(p_la - plv).0,
            elastance: e,
            dq_dp0,
            iterations,
            residual: norm,
        };
        *state = HeartState {
            t: t1,
            volume: v,
            aortic_flow: q,
            outflow_drop: d,
            volume_prev: state.volume,
            aortic_flow_prev: state.aortic_flow,
            dt_prev: dt,
        };
        Ok(out)
    }
}
