//! [`LesionSpec`]: the validated description of one 2D lesion case in SI units — geometry, blood,
//! boundary flow, mesh resolution, solver controls and outputs — from which the discrete model
//! is built.
//!
//! The case file ([`super::file::CaseFile`], file units) converts to it at the edge; the
//! co-simulation, the study and the FMU build it directly (a struct literal with
//! `..LesionSpec::default()`). [`LesionSpec::validate`] checks it once: its errors name the
//! field as the case file does (`solver.tol`, `flow.cycles`), by its SI name where the units
//! differ (`flow.q`), and as `newton.<field>` for the Newton controls the file does not set.

use super::assembly::Physics;
use super::geometry::{GeometryError, LesionShape, SeverityKind, Vessel};
use super::mesh::{Mesh, MeshError, MeshSpec};
use super::model::{throat_reynolds, InletProfile, LesionModel};
use super::rheology::{Rheology, RheologyError};
use super::solver::NewtonParams;
use super::waveform::{Waveform, WaveformError};
use super::womersley::Womersley;
use crate::units::{ML_M3, MM_M};
use serde::Serialize;

/// The boundary flow of a case.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum Flow {
    /// Steady: Q [m³/s], P_out [Pa].
    Steady {
        /// Flow [m³/s], > 0.
        q: f64,
        /// Outlet pressure [Pa].
        p_out: f64,
    },
    /// Periodic waveform.
    Waveform(Waveform),
}

/// How the inlet velocity profile is prescribed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum InletSpec {
    /// Poiseuille for the instantaneous flow.
    Parabolic,
    /// The Womersley profile of the waveform (waveform flow only), built with the rheology's
    /// high-shear viscosity ([`Rheology::mu_reference`]).
    Womersley {
        /// Harmonics of the waveform kept, ≥ 1.
        harmonics: u32,
    },
}

/// A validated 2D lesion case, SI.
#[derive(Debug, Clone, PartialEq)]
pub struct LesionSpec {
    /// Geometry [m] (default: R0 = 1.5 mm, 5 D before and 15 D after a 2 D long cosine lesion
    /// of 50 % area).
    pub vessel: Vessel,
    /// Blood model (default Newtonian, μ = 0.00345 Pa·s).
    pub rheology: Rheology,
    /// Blood density [kg/m³], > 0 (default 1060).
    pub density: f64,
    /// Boundary flow (default steady 2 ml/s at 0 Pa).
    pub flow: Flow,
    /// Inlet velocity profile (default parabolic).
    pub inlet: InletSpec,
    /// Cycles of a waveform run, ≥ 1; the summary reports the last (default 2).
    pub cycles: u32,
    /// Time steps per cycle of a waveform run, ≥ 8 (default 200).
    pub steps_per_cycle: u32,
    /// Mesh resolution (default the graded layout at refinement 1).
    pub mesh: MeshSpec,
    /// Newton controls (default [`NewtonParams::default`]).
    pub newton: NewtonParams,
    /// Backflow stabilisation β at the outlet, in [0, 10] (default 1).
    pub backflow_beta: f64,
    /// Threads of the sparse LU and of the element assembly, ≥ 1 (default 1).
    pub threads: u32,
    /// Distal probe: the section this many diameters past the lesion centre, finite (default
    /// 10), clamped into the vessel; its pressure is area-averaged over the section.
    pub probe_d: f64,
    /// Write `solution.vtu` (default true).
    pub vtk: bool,
}

impl Default for LesionSpec {
    fn default() -> Self {
        let radius = 1.5 * MM_M;
        let d = 2.0 * radius;
        LesionSpec {
            vessel: Vessel {
                radius,
                outlet_radius: radius,
                upstream: 5.0 * d,
                lesion_length: 2.0 * d,
                downstream: 15.0 * d,
                severity: 0.5,
                severity_kind: SeverityKind::Area,
                shape: LesionShape::Cosine,
            },
            rheology: Rheology::default(),
            density: 1060.0,
            flow: Flow::Steady {
                q: 2.0 * ML_M3,
                p_out: 0.0,
            },
            inlet: InletSpec::Parabolic,
            cycles: 2,
            steps_per_cycle: 200,
            mesh: MeshSpec::default(),
            newton: NewtonParams::default(),
            backflow_beta: 1.0,
            threads: 1,
            probe_d: 10.0,
            vtk: true,
        }
    }
}

/// Why a [`LesionSpec`] is not usable.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SpecError {
    /// A field is outside its range.
    #[error("{field} must be {constraint}, got {value}")]
    Field {
        /// The field (`section.key`).
        field: &'static str,
        /// The constraint.
        constraint: &'static str,
        /// The value.
        value: String,
    },
    /// Geometry.
    #[error("lesion geometry: {0}")]
    Geometry(#[from] GeometryError),
    /// Rheology.
    #[error(transparent)]
    Rheology(#[from] RheologyError),
    /// Mesh.
    #[error(transparent)]
    Mesh(#[from] MeshError),
    /// The waveform of a pulsatile case.
    #[error("flow waveform: {0}")]
    Waveform(#[from] WaveformError),
    /// The flow is far outside the laminar axisymmetric model's range.
    #[error("flow.q: the throat Reynolds number 4ρQ/(π D_throat μ_ref) at the largest flow is {re:.4e}, above {limit}: the steady/periodic laminar axisymmetric model does not apply (check the flow's units)")]
    Reynolds {
        /// The throat Reynolds number.
        re: f64,
        /// The largest accepted.
        limit: f64,
    },
}

/// The largest throat Reynolds number a case may have: twice the ~2 000 of a 70 % diameter
/// lesion at hyperaemic coronary flow; beyond it the jet is turbulent in any real vessel and an
/// answer of this model would be meaningless.
pub const MAX_THROAT_REYNOLDS: f64 = 4000.0;

fn field(field: &'static str, constraint: &'static str, value: impl ToString) -> SpecError {
    SpecError::Field {
        field,
        constraint,
        value: value.to_string(),
    }
}

impl LesionSpec {
    /// The throat Reynolds number 4ρQ/(π D_t μ_ref) at the largest |Q| of the flow, D_t the
    /// smallest wall diameter (sampled every 1/4000 of the vessel), μ_ref the high-shear
    /// viscosity.
    pub fn throat_reynolds(&self) -> f64 {
        let q = match &self.flow {
            Flow::Steady { q, .. } => q.abs(),
            Flow::Waveform(w) => w.q.iter().fold(0.0f64, |m, q| m.max(q.abs())),
        };
        let l = self.vessel.length();
        let n = 4000;
        let r_t = (0..=n)
            .map(|k| self.vessel.wall_radius(l * k as f64 / n as f64))
            .fold(f64::INFINITY, f64::min);
        throat_reynolds(self.density, q, r_t, self.rheology.mu_reference())
    }

    /// Checks every field; the error names the field and the broken constraint.
    pub fn validate(&self) -> Result<(), SpecError> {
        self.vessel.validate()?;
        self.rheology.validate()?;
        let density = self.density;
        if !(density > 0.0 && density.is_finite()) {
            return Err(field("blood.density", "positive", density));
        }
        match &self.flow {
            Flow::Steady { q, .. } => {
                if !(*q > 0.0 && q.is_finite()) {
                    return Err(field("flow.q", "positive", q));
                }
                if let InletSpec::Womersley { .. } = self.inlet {
                    return Err(field(
                        "flow.inlet_profile",
                        "\"parabolic\" for steady flow (womersley needs mode = \"waveform\")",
                        "womersley",
                    ));
                }
            }
            Flow::Waveform(w) => w.validate()?,
        }
        let re = self.throat_reynolds();
        if !(re <= MAX_THROAT_REYNOLDS) {
            return Err(SpecError::Reynolds {
                re,
                limit: MAX_THROAT_REYNOLDS,
            });
        }
        if self.cycles < 1 {
            return Err(field("flow.cycles", "≥ 1", self.cycles));
        }
        if self.steps_per_cycle < 8 {
            return Err(field("flow.steps_per_cycle", "≥ 8", self.steps_per_cycle));
        }
        if let InletSpec::Womersley { harmonics } = self.inlet {
            if harmonics < 1 {
                return Err(field("flow.harmonics", "≥ 1", harmonics));
            }
        }
        self.mesh.validate()?;
        let n = &self.newton;
        if !(n.tol > 0.0 && n.tol < 1e-2) {
            return Err(field("solver.tol", "in (0, 1e-2)", n.tol));
        }
        if n.max_iter < 1 {
            return Err(field("solver.max_iter", "≥ 1", n.max_iter));
        }
        if n.max_continuation < 1 {
            return Err(field("newton.max_continuation", "≥ 1", n.max_continuation));
        }
        if !(n.first_continuation_step > 0.0 && n.first_continuation_step <= 1.0) {
            return Err(field(
                "newton.first_continuation_step",
                "in (0, 1]",
                n.first_continuation_step,
            ));
        }
        if !(n.refactor_ratio > 0.0 && n.refactor_ratio < 1.0) {
            return Err(field(
                "newton.refactor_ratio",
                "in (0, 1)",
                n.refactor_ratio,
            ));
        }
        if !(n.step_tol > 0.0 && n.step_tol.is_finite()) {
            return Err(field("solver.step_tol", "positive", n.step_tol));
        }
        if n.anderson_depth > super::anderson::MAX_ANDERSON_DEPTH {
            return Err(field(
                "newton.anderson_depth",
                "in [0, 8]",
                n.anderson_depth,
            ));
        }
        if !(self.backflow_beta >= 0.0 && self.backflow_beta <= 10.0) {
            return Err(field(
                "solver.backflow_beta",
                "in [0, 10]",
                self.backflow_beta,
            ));
        }
        if self.threads < 1 {
            return Err(field("solver.threads", "≥ 1", self.threads));
        }
        if !self.probe_d.is_finite() {
            return Err(field("output.probe_d", "finite", self.probe_d));
        }
        Ok(())
    }

    /// The discrete model of this (validated) case at resolution `mesh`: the mesh, the physics,
    /// the inlet profile and the distal probe.
    pub fn model(&self, mesh: &MeshSpec) -> Result<LesionModel, MeshError> {
        let grid = Mesh::build(&self.vessel, mesh)?;
        let phys = Physics {
            density: self.density,
            rheology: self.rheology,
            backflow_beta: self.backflow_beta,
        };
        let r_in = self.vessel.wall_radius(0.0);
        let inlet = match (&self.flow, self.inlet) {
            (Flow::Waveform(w), InletSpec::Womersley { harmonics }) => {
                let m = 512;
                let q: Vec<f64> = (0..m)
                    .map(|k| w.at(w.period * k as f64 / m as f64).0)
                    .collect();
                InletProfile::Womersley(Box::new(Womersley::from_samples(
                    r_in,
                    self.density,
                    self.rheology.mu_reference(),
                    w.period,
                    &q,
                    harmonics as usize,
                )))
            }
            _ => InletProfile::Parabolic,
        };
        let probe_z = self.vessel.lesion_centre() + self.probe_d * self.vessel.diameter();
        Ok(LesionModel::new(
            self.vessel.clone(),
            grid,
            phys,
            inlet,
            probe_z,
        ))
    }

    /// The parallelism of the sparse LU: sequential for one thread.
    pub fn par(&self) -> faer::Par {
        if self.threads > 1 {
            faer::Par::rayon(self.threads as usize)
        } else {
            faer::Par::Seq
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stenosis2d::mesh::GradedSpec;

    /// The default case is valid, and each broken constraint is reported with the field's name
    /// (the case-file name where the unit is the same, the SI name otherwise).
    #[test]
    fn validate_names_the_field() {
        LesionSpec::default().validate().unwrap();
        let name = |s: LesionSpec| match s.validate() {
            Err(SpecError::Field { field, .. }) => field,
            other => panic!("{other:?}"),
        };
        let d = LesionSpec::default;
        assert_eq!(
            name(LesionSpec {
                density: 0.0,
                ..d()
            }),
            "blood.density"
        );
        assert_eq!(
            name(LesionSpec {
                flow: Flow::Steady {
                    q: -1e-6,
                    p_out: 0.0
                },
                ..d()
            }),
            "flow.q"
        );
        assert_eq!(
            name(LesionSpec {
                inlet: InletSpec::Womersley { harmonics: 16 },
                ..d()
            }),
            "flow.inlet_profile"
        );
        assert_eq!(
            name(LesionSpec {
                steps_per_cycle: 4,
                ..d()
            }),
            "flow.steps_per_cycle"
        );
        let mut s = d();
        s.newton.tol = 0.1;
        assert_eq!(name(s), "solver.tol");
        let mut s = d();
        s.newton.refactor_ratio = 1.0;
        assert_eq!(name(s), "newton.refactor_ratio");
        let mut s = d();
        s.newton.anderson_depth = 9;
        assert_eq!(name(s), "newton.anderson_depth");
        assert_eq!(name(LesionSpec { threads: 0, ..d() }), "solver.threads");
        assert_eq!(
            name(LesionSpec {
                probe_d: f64::NAN,
                ..d()
            }),
            "output.probe_d"
        );
        let mut s = d();
        s.vessel.severity = 1.0;
        assert_eq!(s.validate(), Err(GeometryError::Severity(1.0).into()));
        let mut s = d();
        s.mesh = MeshSpec::Graded(GradedSpec {
            radial_cells: 1,
            ..GradedSpec::default()
        });
        assert!(matches!(s.validate(), Err(SpecError::Mesh(_))));
    }

    /// A waveform that breaks its own rules is refused through the spec.
    #[test]
    fn waveform_is_checked() {
        let w = Waveform {
            t: vec![0.0, 0.5, 0.4, 1.0],
            q: vec![1e-6; 4],
            p_out: vec![0.0; 4],
            period: 1.0,
        };
        let s = LesionSpec {
            flow: Flow::Waveform(w),
            ..LesionSpec::default()
        };
        assert_eq!(
            s.validate(),
            Err(SpecError::Waveform(WaveformError::NotIncreasing { row: 3 }))
        );
    }
}
