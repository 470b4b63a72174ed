//! svOneDSolver input files (SimVascular's 1D solver, `.in`) read into a [`NetworkSpec`].
//!
//! Two stages: [`cards`] splits the text into typed cards with their lines (syntax, arity,
//! numbers); [`convert`] resolves the references between them, converts CGS to SI and maps each
//! card to our model. Any problem is one [`SvError`] naming the line.
//!
//! ## The cards
//! - `MODEL name`: the network's name.
//! - `NODE id x y z`: positions [cm]; every segment's nodes and every joint's node need one. They
//!   place the segments in space ([`SvModel::geometry`]), not in the network.
//! - `JOINT name node inlets outlets`, `JOINTINLET` / `JOINTOUTLET name n ids…`: the network.
//!   As in svOneDSolver, segments are joined by these lists alone: an image-based model's branch
//!   starts at its own node beside the joint's. Each joint is a network node (labels 0, 1, … in
//!   file order), each free segment end one more: the root's inlet, the terminals' outlets.
//! - `SEGMENT` (16 fields): a vessel from its inlet node to its outlet node, the radius tapering
//!   linearly between √(A_in/π) and √(A_out/π) (svOneDSolver's taper is linear in radius too),
//!   `elements + 1` grid points. The initial flow, branch angle and branch segment are read and
//!   not used (runs start at rest). Loss `NONE`, or `STENOSIS`: the segment becomes a Young–Tsai
//!   link between its upstream segment and the one after it ([`crate::network1d::lumped`]:
//!   K_t = 1.52, K_u = 1.2; reference area the upstream segment's outlet area, throat the
//!   segment's smaller area, its length), which is what svOneDSolver's closed form counts: no
//!   wall friction of its own. Outlets `NOBOUND`, `RESISTANCE` (R, optionally P_d), `RCR` (R_p,
//!   C, R_d, optionally P_d), `CORONARY` (Kim et al. 2010: six rows at a negative time, R_a1,
//!   R_a2, C_a, C_c, R_v1, P_v, then the periodic P_im(t) rows).
//! - `MATERIAL name OLUFSEN ρ μ p_ref n k1 k2 k3`, or `LINEAR ρ μ p_ref n k1`: the wall as the
//!   pressure-strain modulus `(4/3) E h / r0 = (4/3)(k1 e^(k2 r0) + k3)` ([`StiffnessFit`]);
//!   `p_ref` is the pressure at which the segment has its given areas (our external pressure); n
//!   is the velocity-profile exponent (friction 2π(n + 2)ν, as svOneDSolver's). All materials
//!   used must share ρ and μ: the network has one blood.
//! - `DATATABLE name LIST` … `ENDDATATABLE`: rows `time value`; the inlet and P_im waveforms are
//!   periodic with the last time as the period, and start at t = 0.
//! - `SOLVEROPTIONS dt save steps quadrature table FLOW|PRESSURE_WAVE tol formulation stab`: the
//!   inlet condition, and the run length `dt × steps` ([`SvSolverOptions`]). The time step,
//!   quadrature and formulation are svOneDSolver's finite-element settings: our schemes choose
//!   their own.
//! - `OUTPUT`: accepted, not used. `INCLUDE` is refused (merge the file); any other card is an
//!   unknown card.
//!
//! ## Where the model differs from svOneDSolver's
//! Our tube law is Sherwin's, `p = p_ref + G (√(A/A0) − 1)` with `G = (4/3) E h / r0` ([`tube`]).
//! svOneDSolver's `LINEAR` material is the same law; its `OLUFSEN` material is
//! `p = p_ref + G (1 − √(A0/A))`: the same stiffness at A0, a softer wall above it (at an area
//! 10 % above A0 the pressure above p_ref is 4.7 % lower). The momentum-flux coefficient is 1
//! here (svOneDSolver: 1 + 1/(n + 1)). Pressures are those of the closed forms: a steady case
//! does not depend on the wall at all.
//!
//! Units on input (svOneDSolver's): cm, s, g; pressure dyn/cm², flow mL/s, resistance
//! dyn·s/cm⁵, compliance cm⁵/dyn, viscosity poise.
//!
//! [`tube`]: crate::network1d::tube
//! [`StiffnessFit`]: crate::network1d::vessel::StiffnessFit

pub mod cards;
pub mod convert;

use super::network::NetworkSpec;

/// Why an svOneDSolver file was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SvError {
    /// A problem on one line.
    #[error("line {line}: {reason}")]
    Line {
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        reason: String,
    },
    /// A problem of the file as a whole (a card missing).
    #[error("{0}")]
    File(String),
}

impl SvError {
    fn at(line: usize, reason: impl Into<String>) -> Self {
        SvError::Line {
            line,
            reason: reason.into(),
        }
    }

    fn file(reason: impl Into<String>) -> Self {
        SvError::File(reason.into())
    }
}

/// What the `SOLVEROPTIONS` card asks of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SvSolverOptions {
    /// svOneDSolver's time step [s].
    pub time_step: f64,
    /// Its number of steps.
    pub steps: u64,
    /// Steps between saved results.
    pub save_every: u64,
}

impl SvSolverOptions {
    /// The simulated time the file asks for, `time_step × steps` [s].
    pub fn duration(&self) -> f64 {
        self.time_step * self.steps as f64
    }
}

/// The positions of one segment's ends, from its `NODE` cards.
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentGeometry {
    /// Segment (vessel) name.
    pub name: String,
    /// Inlet position [m].
    pub inlet: [f64; 3],
    /// Outlet position [m].
    pub outlet: [f64; 3],
}

/// An svOneDSolver model: the network and what else the file says.
#[derive(Debug, Clone, PartialEq)]
pub struct SvModel {
    /// The network (SI), not yet validated ([`crate::network1d::Network::new`]).
    pub spec: NetworkSpec,
    /// Where each segment lies, in file order (`STENOSIS` segments included).
    pub geometry: Vec<SegmentGeometry>,
    /// The run the file asks for.
    pub options: SvSolverOptions,
}

/// Parses the text of an svOneDSolver input file.
pub fn parse(text: &str) -> Result<SvModel, SvError> {
    convert::convert(cards::parse(text)?)
}

#[cfg(test)]
mod tests;
