//! Boundary conditions: the inlet ([`Inlet`]) and the outlet models ([`Outlet`]), each with its
//! explicit solve and its box-scheme linearisation side by side in one file.
//!
//! With the explicit schemes a vessel end is closed by its outgoing characteristic (traced by the
//! scheme, see [`super::explicit`]) and the condition: the model solves for the end state (A, u)
//! given the characteristic ([`End`]). The implicit box scheme instead linearises the condition at
//! its Newton iterate into one scaled relation `r_A δA + r_Q δQ = γ` at the end ([`EndPoint`]).
//! Outlets with capacitors step them by Crank–Nicolson, which makes the pressure behind the
//! proximal resistance affine in the new end flow, `p(A) = α + R Q` ([`OutletLaw::Pressure`]).
//!
//! Stages of an outlet over one step, for either scheme:
//! 1. from the model's memory ([`OutletMemory`]: capacitor pressures, last P_im) and the step
//!    ([`OutletStep`]), the law of the step;
//! 2. explicit: the end state from the law and the characteristic ([`Outlet::solve_explicit`]);
//!    box: the law's relation at every Newton iterate ([`Outlet::box_step`],
//!    [`OutletLaw::relation`]);
//! 3. the memory at the new time from the end flow (explicit: within the solve; box:
//!    [`Outlet::box_finish`] after convergence).
//!
//! One file per model ([`reflection`], [`resistance`], [`windkessel`], [`coronary`]; the inlet in
//! [`inlet`]): a new outlet model is a new file implementing [`OutletModel`], one arm of
//! [`Outlet`] and one arm of its dispatch (`Outlet::model`).

pub mod coronary;
pub mod inlet;
pub mod reflection;
pub mod resistance;
pub mod waveform;
pub mod windkessel;

use serde::{Deserialize, Serialize};

pub use coronary::Coronary;
pub use inlet::{area_for_flow, Inlet, InletValue, SigmoidPressure};
pub use resistance::outlet_resistance;
pub use waveform::{Waveform, WaveformError};

use reflection::Reflection;
use resistance::Resistance;
use windkessel::Windkessel3;

/// One vessel end closed by its outgoing characteristic: what the explicit schemes' node
/// conditions (inlet, outlets, junctions, links) solve for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct End {
    /// The known outgoing characteristic [m/s]: W1 at an outlet end, W2 at an inlet end.
    pub w: f64,
    /// +1 if this is the vessel's outlet (flow towards the node is positive Q), −1 for an inlet.
    pub sign: f64,
    /// Reference area A0 at the end [m²].
    pub a0: f64,
    /// β at the end [Pa/m].
    pub beta: f64,
    /// External pressure [Pa].
    pub p_ext: f64,
    /// Initial guess for the area [m²] (the previous time step's value).
    pub a_guess: f64,
}

/// One vessel end at the box scheme's Newton iterate: state, wall and the scales of the
/// unknowns (δA = s_A δÂ, δQ = s_Q δQ̂).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EndPoint {
    /// Area A at the iterate [m²].
    pub a: f64,
    /// Flow Q at the iterate [m³/s].
    pub q: f64,
    /// Reference area A0 [m²].
    pub a0: f64,
    /// β [Pa/m].
    pub beta: f64,
    /// External pressure [Pa].
    pub p_ext: f64,
    /// Area scale s_A [m²].
    pub scale_a: f64,
    /// Flow scale s_Q [m³/s].
    pub scale_q: f64,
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

/// What an outlet model keeps from step to step (one vessel's entries of
/// [`super::State::pc`], [`super::State::pc2`] and [`super::State::p_im`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OutletMemory {
    /// First capacitor pressure [Pa] (Windkessel C, coronary C_a).
    pub pc: f64,
    /// Second capacitor pressure [Pa] (coronary C_im).
    pub pc2: f64,
    /// Intramyocardial pressure applied at the last step [Pa] (coronary).
    pub p_im: f64,
}

/// One step as an outlet model sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutletStep {
    /// Step length [s] (for an explicit vessel, its own sub-step).
    pub dt: f64,
    /// Time at the end of the step [s].
    pub t1: f64,
    /// End flow at the start of the step [m³/s].
    pub q_old: f64,
    /// Intramyocardial pressure set by a coupled partner [Pa] (replaces the P_im table).
    pub p_im_override: Option<f64>,
    /// Area of the initial state at rest at the end [m²] (the reflection's reference).
    pub a_ref: f64,
}

/// The condition an outlet imposes on its end over one box-scheme step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum OutletLaw {
    /// `p(A) = α + R Q` (resistance, Windkessel, coronary: the capacitor pressures at the new
    /// time are affine in the end flow).
    Pressure {
        /// Pressure α behind the resistance [Pa].
        alpha: f64,
        /// Resistance R [Pa·s/m³].
        r: f64,
    },
    /// The reflection condition relative to the rest state's wave speed `c0` [m/s].
    Reflection {
        /// Reflection coefficient R_t [1].
        rt: f64,
        /// Wave speed of the rest state at the end [m/s].
        c0: f64,
    },
}

impl OutletLaw {
    /// The law linearised at the end's iterate `e`: the unnormalised scaled relation
    /// [r_A, r_Q, γ] with r_A δÂ + r_Q δQ̂ = γ.
    pub fn relation(&self, e: &EndPoint, rho: f64) -> [f64; 3] {
        match *self {
            OutletLaw::Pressure { alpha, r } => resistance::pressure_relation(alpha, r, e),
            OutletLaw::Reflection { rt, c0 } => reflection::relation(rt, c0, e, rho),
        }
    }
}

/// An outlet over one box-scheme step: its law and, for models with capacitors, the capacitor
/// pressures at the new time affine in the end flow Q, `(α1, γ1, α2, γ2)` with P1 = α1 + γ1 Q
/// and P2 = α2 + γ2 Q, and the P_im of the step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoxOutlet {
    /// The law of the step.
    pub law: OutletLaw,
    /// (α1, γ1, α2, γ2); unused entries 0.
    pub capacitor: [f64; 4],
    /// The intramyocardial pressure of the step [Pa] (coronary; otherwise 0).
    pub p_im: f64,
}

/// A model parameter outside its range: the field and the broken constraint.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldError {
    /// Field name (`outlet.r1`).
    pub field: &'static str,
    /// The broken constraint.
    pub reason: String,
}

impl FieldError {
    fn new(field: &'static str, reason: String) -> Self {
        FieldError { field, reason }
    }
}

/// One outlet model: its validation, its explicit solve and its box-scheme step side by side.
pub trait OutletModel {
    /// Name in error messages (`windkessel`).
    fn what(&self) -> &'static str;
    /// Checks the parameters' ranges.
    fn validate(&self) -> Result<(), FieldError>;
    /// Explicit schemes: the end state (A [m²], u [m/s]) at `step.t1` from the outgoing
    /// characteristic `end`, updating `mem` to the new time; `None` if there is no solution.
    fn solve_explicit(
        &self,
        end: &End,
        step: &OutletStep,
        mem: &mut OutletMemory,
        rho: f64,
    ) -> Option<(f64, f64)>;
    /// Box scheme: the law of the step from `mem`, for the end's β `beta` [Pa/m].
    fn box_step(&self, step: &OutletStep, mem: &OutletMemory, beta: f64, rho: f64) -> BoxOutlet;
    /// Box scheme, after convergence: `mem` at the new time from the end flow `q` [m³/s].
    fn box_finish(&self, out: &BoxOutlet, q: f64, mem: &mut OutletMemory) {
        let _ = (out, q, mem);
    }
}

impl Outlet {
    /// The model behind this outlet.
    fn model<R>(&self, f: impl FnOnce(&dyn OutletModel) -> R) -> R {
        match *self {
            Outlet::Reflection { rt } => f(&Reflection { rt }),
            Outlet::Resistance { r, p_out } => f(&Resistance { r, p_out }),
            Outlet::Windkessel3 { r1, r2, c, p_v } => f(&Windkessel3 { r1, r2, c, p_v }),
            Outlet::Coronary(ref k) => f(k),
        }
    }

    /// Name in error messages (`reflection`, `resistance`, `windkessel`, `coronary`).
    pub fn what(&self) -> &'static str {
        self.model(|m| m.what())
    }

    /// Checks the parameters' ranges; the error names the field.
    pub fn validate(&self) -> Result<(), FieldError> {
        self.model(|m| m.validate())
    }

    /// Explicit schemes: see [`OutletModel::solve_explicit`].
    pub fn solve_explicit(
        &self,
        end: &End,
        step: &OutletStep,
        mem: &mut OutletMemory,
        rho: f64,
    ) -> Option<(f64, f64)> {
        self.model(|m| m.solve_explicit(end, step, mem, rho))
    }

    /// Box scheme: see [`OutletModel::box_step`].
    pub fn box_step(
        &self,
        step: &OutletStep,
        mem: &OutletMemory,
        beta: f64,
        rho: f64,
    ) -> BoxOutlet {
        self.model(|m| m.box_step(step, mem, beta, rho))
    }

    /// Box scheme: see [`OutletModel::box_finish`].
    pub fn box_finish(&self, out: &BoxOutlet, q: f64, mem: &mut OutletMemory) {
        self.model(|m| m.box_finish(out, q, mem))
    }

    /// Hyperaemia: divides the outlet's resistances by `factor` (Windkessel R1, R2; coronary
    /// R_a, R_a-micro, R_v); returns whether it has any to divide.
    pub fn dilate(&mut self, factor: f64) -> bool {
        match self {
            Outlet::Windkessel3 { r1, r2, .. } => {
                *r1 /= factor;
                *r2 /= factor;
                true
            }
            Outlet::Coronary(c) => {
                c.ra /= factor;
                c.ram /= factor;
                c.rv /= factor;
                true
            }
            Outlet::Reflection { .. } | Outlet::Resistance { .. } => false,
        }
    }
}

/// `x` must be finite.
fn finite(field: &'static str, x: f64) -> Result<(), FieldError> {
    if x.is_finite() {
        Ok(())
    } else {
        Err(FieldError::new(field, format!("must be finite, is {x}")))
    }
}

/// `x` must be finite and > 0.
fn positive(field: &'static str, x: f64) -> Result<(), FieldError> {
    if x.is_finite() && x > 0.0 {
        Ok(())
    } else {
        Err(FieldError::new(field, format!("must be > 0, is {x}")))
    }
}

/// `x` must be finite and ≥ 0.
fn non_negative(field: &'static str, x: f64) -> Result<(), FieldError> {
    if x.is_finite() && x >= 0.0 {
        Ok(())
    } else {
        Err(FieldError::new(field, format!("must be ≥ 0, is {x}")))
    }
}
