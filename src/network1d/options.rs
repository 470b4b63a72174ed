//! The solver's parameters: which scheme ([`SchemeKind`]), the grid resolution, the Courant
//! number and local or global time stepping of the explicit schemes ([`TimeStepping`]), the time
//! step and weight of the implicit box scheme ([`SolverOptions`]), validated once by
//! [`SolverOptions::validate`] ([`OptionsError`] names the field).

use serde::{Deserialize, Serialize};

/// Default grid points per segment (the seed's 100).
pub const DEFAULT_POINTS: usize = 100;

/// Which scheme.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SchemeKind {
    /// Locally conservative Galerkin (two-step Taylor–Galerkin, Mynard & Nithiarasu 2008).
    #[default]
    Lcg,
    /// Second-order MUSCL finite volume (the independent cross-check).
    Muscl,
    /// The implicit box scheme (Preissmann) for the whole network, time step by accuracy
    /// ([`super::implicit`]); not an interior scheme behind [`super::explicit::Scheme`].
    Box,
}

impl SchemeKind {
    /// Lower-case name as on the command line.
    pub fn name(self) -> &'static str {
        match self {
            SchemeKind::Lcg => "lcg",
            SchemeKind::Muscl => "muscl",
            SchemeKind::Box => "box",
        }
    }
}

impl std::str::FromStr for SchemeKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "lcg" => Ok(SchemeKind::Lcg),
            "muscl" => Ok(SchemeKind::Muscl),
            "box" => Ok(SchemeKind::Box),
            other => Err(format!(
                "unknown scheme `{other}` (expected `lcg`, `muscl` or `box`)"
            )),
        }
    }
}

/// How [`super::Solver::step`] advances the vessels with an explicit scheme.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TimeStepping {
    /// Every vessel at its own stable step: 2^k sub-steps of the step, per vessel, with the
    /// junctions between vessels of different steps solved at the finer side's times.
    #[default]
    Local,
    /// One step for the whole network (the smallest vessel's stable step bounds it).
    Global,
}

/// Solver parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SolverOptions {
    /// Interior scheme.
    pub scheme: SchemeKind,
    /// Courant number for the time step, in (0, 1] (default 0.9).
    pub cfl: f64,
    /// Points per segment for every vessel (overrides each vessel's `points`); when `None`, a
    /// vessel's own `points` or [`DEFAULT_POINTS`].
    pub points: Option<usize>,
    /// Target grid spacing Δx [m] for every vessel (points = ⌈L/Δx⌉ + 1, at least 3); used when
    /// `points` is `None`, before each vessel's own `points`.
    pub dx: Option<f64>,
    /// Time step Δt [s] of the implicit box scheme ([`SchemeKind::Box`]), > 0 (default
    /// [`super::implicit::DEFAULT_DT`], 2 ms); the explicit schemes ignore it (their step
    /// follows `cfl`).
    pub dt: Option<f64>,
    /// Time weight θ of the box scheme, in [0.5, 1] (default
    /// [`super::implicit::DEFAULT_THETA`], 0.5): ½ is second order and undamped, larger values
    /// damp the modes the step does not resolve.
    pub theta: Option<f64>,
}

impl Default for SolverOptions {
    fn default() -> Self {
        SolverOptions {
            scheme: SchemeKind::Lcg,
            cfl: 0.9,
            points: None,
            dx: None,
            dt: None,
            theta: None,
        }
    }
}

/// Why solver options were rejected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OptionsError {
    /// CFL outside (0, 1].
    #[error("field `cfl` must be in (0, 1], is {0}")]
    Cfl(f64),
    /// Too few points.
    #[error("field `points` must be at least 3, is {0}")]
    Points(usize),
    /// Non-positive target spacing.
    #[error("field `dx` must be > 0, is {0}")]
    Dx(f64),
    /// Non-positive box-scheme step.
    #[error("field `dt` must be > 0 s, is {0}")]
    Dt(f64),
    /// Box-scheme time weight outside [0.5, 1].
    #[error("field `theta` must be in [0.5, 1], is {0}")]
    Theta(f64),
    /// The box scheme eliminates on a tree; a node where two or more vessels end (a merge)
    /// closes a loop.
    #[error("field `scheme`: the box scheme needs a tree, but {count} vessels end at node {node} (merging vessels); use `lcg` or `muscl`")]
    BoxNeedsTree {
        /// Label of the merging node.
        node: u32,
        /// Number of vessels ending there.
        count: usize,
    },
}

impl SolverOptions {
    /// Checks the ranges.
    pub fn validate(&self) -> Result<(), OptionsError> {
        if !(self.cfl > 0.0 && self.cfl <= 1.0) {
            return Err(OptionsError::Cfl(self.cfl));
        }
        if let Some(n) = self.points {
            if n < 3 {
                return Err(OptionsError::Points(n));
            }
        }
        if let Some(dx) = self.dx {
            if !(dx.is_finite() && dx > 0.0) {
                return Err(OptionsError::Dx(dx));
            }
        }
        if let Some(dt) = self.dt {
            if !(dt.is_finite() && dt > 0.0) {
                return Err(OptionsError::Dt(dt));
            }
        }
        if let Some(th) = self.theta {
            if !(0.5..=1.0).contains(&th) {
                return Err(OptionsError::Theta(th));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each range of the documented fields is enforced at its bounds, and the error names the
    /// field.
    #[test]
    fn validation_names_the_field() {
        let ok = SolverOptions::default();
        assert_eq!(ok.validate(), Ok(()));
        let cases = [
            (SolverOptions { cfl: 0.0, ..ok }, "cfl"),
            (SolverOptions { cfl: 1.01, ..ok }, "cfl"),
            (
                SolverOptions {
                    points: Some(2),
                    ..ok
                },
                "points",
            ),
            (
                SolverOptions {
                    dx: Some(0.0),
                    ..ok
                },
                "dx",
            ),
            (
                SolverOptions {
                    dt: Some(f64::NAN),
                    ..ok
                },
                "dt",
            ),
            (
                SolverOptions {
                    theta: Some(0.49),
                    ..ok
                },
                "theta",
            ),
        ];
        for (opts, field) in cases {
            let e = opts.validate().unwrap_err().to_string();
            assert!(e.contains(&format!("field `{field}`")), "{e}");
        }
        for fine in [
            SolverOptions { cfl: 1.0, ..ok },
            SolverOptions {
                points: Some(3),
                ..ok
            },
            SolverOptions {
                theta: Some(1.0),
                ..ok
            },
        ] {
            assert_eq!(fine.validate(), Ok(()));
        }
        for name in ["lcg", "muscl", "box"] {
            assert_eq!(name.parse::<SchemeKind>().unwrap().name(), name);
        }
    }
}
