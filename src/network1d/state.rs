//! What a step reads and writes: the solution ([`State`]), what the solver lends a step
//! ([`StepInputs`]: the grids and the values coupled partners set), and what a step returns —
//! its statistics ([`StepStats`]) or an error that says where and when ([`StepError`], with the
//! failures of junctions and links as [`JunctionError`]). Plain data, shared by the explicit and
//! the implicit schemes.

use super::boundary::InletValue;
use super::grid::VesselGrid;
use super::lumped::ExternalLesion;
use super::network::{NodeId, MAX_JUNCTION_VESSELS};

/// The solution: areas and flows at every grid point (flat, vessel after vessel), the
/// Windkessel capacitor pressures and the link flows.
#[derive(Debug, Clone, PartialEq)]
pub struct State {
    /// Time [s].
    pub t: f64,
    /// Area A [m²] at every point.
    pub a: Vec<f64>,
    /// Volume flow Q [m³/s] at every point.
    pub q: Vec<f64>,
    /// Windkessel capacitor pressure [Pa] per vessel (unused entries 0).
    pub pc: Vec<f64>,
    /// Coronary intramyocardial-node pressure P2 [Pa] per vessel (unused entries 0).
    pub pc2: Vec<f64>,
    /// Flow through each link at the last step [m³/s].
    pub link_q: Vec<f64>,
    /// Intramyocardial pressure P_im applied at each coronary outlet's last step [Pa] per vessel
    /// (unused entries 0); its change over a step drives the intramyocardial capacitor.
    pub p_im: Vec<f64>,
}

/// Statistics of one step (or, folded with [`StepStats::fold`], of many).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepStats {
    /// The step size used [s].
    pub dt: f64,
    /// Largest Newton iteration count over junctions and links (box scheme: the Newton
    /// iterations of the whole network's step).
    pub max_junction_iterations: u32,
    /// Largest final junction residual (scaled; box scheme: the last scaled Newton update).
    pub max_junction_residual: f64,
    /// Largest mass imbalance |Σ s Q| at any junction relative to the largest flow there.
    pub max_junction_mass_error: f64,
}

impl StepStats {
    /// Folds one step's statistics into this running total: the largest of each (`dt` is left
    /// as it is).
    pub fn fold(&mut self, step: &StepStats) {
        self.max_junction_iterations = self
            .max_junction_iterations
            .max(step.max_junction_iterations);
        self.max_junction_residual = self.max_junction_residual.max(step.max_junction_residual);
        self.max_junction_mass_error = self
            .max_junction_mass_error
            .max(step.max_junction_mass_error);
    }
}

/// A failed time step; says where and when.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StepError {
    /// The area became non-positive or not finite.
    #[error("vessel `{vessel}` point {point}: area became {value:e} m² at t = {t:.6} s (unstable: reduce the CFL or refine)")]
    NegativeArea {
        /// Vessel name.
        vessel: String,
        /// Point index along the vessel.
        point: usize,
        /// Simulation time [s].
        t: f64,
        /// The offending value [m²].
        value: f64,
    },
    /// A boundary condition could not be satisfied.
    #[error("vessel `{vessel}`: {what} boundary condition has no solution at t = {t:.6} s")]
    Boundary {
        /// Vessel name.
        vessel: String,
        /// Which condition.
        what: &'static str,
        /// Simulation time [s].
        t: f64,
    },
    /// A junction or link failed.
    #[error(transparent)]
    Junction(#[from] JunctionError),
    /// The implicit box scheme's Newton iteration did not converge; names the point with the
    /// largest update.
    #[error("vessel `{vessel}` point {point}: the box scheme's Newton iteration did not converge at t = {t:.6} s (largest scaled update {update:.3e} after {iterations} iterations; reduce `dt`)")]
    NoConvergence {
        /// Vessel name.
        vessel: String,
        /// Point index along the vessel.
        point: usize,
        /// Simulation time [s].
        t: f64,
        /// Largest scaled Newton update of the last iteration.
        update: f64,
        /// Iterations used.
        iterations: u32,
    },
}

/// A junction or link solve that failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum JunctionError {
    /// Newton did not reach the tolerance.
    #[error("junction at node {} did not converge at t = {t:.6} s: scaled residual {residual:.3e} after {iterations} iterations", node.0)]
    NoConvergence {
        /// The node.
        node: NodeId,
        /// Simulation time [s].
        t: f64,
        /// Final scaled residual.
        residual: f64,
        /// Iterations used.
        iterations: u32,
    },
    /// Newton converged to a collapsed or exploded vessel end (A/A0 outside [10⁻³, 10³]): the
    /// characteristics admit no physical state.
    #[error("junction at node {} has no physical solution at t = {t:.6} s: end {end} reaches A/A0 = {ratio:.3e}", node.0)]
    Collapse {
        /// The node.
        node: NodeId,
        /// Simulation time [s].
        t: f64,
        /// Index of the end (incoming vessels first, then outgoing).
        end: usize,
        /// The area ratio A/A0 reached.
        ratio: f64,
    },
    /// The box scheme's linearised equations of a junction or link are singular (a zero or
    /// not-finite pivot): they do not determine the updates of the node's vessel ends.
    #[error("junction at node {} has singular linearised equations at t = {t:.6} s (box scheme, pivot {pivot})", node.0)]
    Singular {
        /// The node.
        node: NodeId,
        /// Simulation time [s].
        t: f64,
        /// Column of the node system whose pivot vanished (2 per child end: δA, δQ).
        pivot: usize,
    },
    /// More ends than supported.
    #[error("junction at node {} joins {count} vessels (at most {MAX_JUNCTION_VESSELS})", node.0)]
    TooManyEnds {
        /// The node.
        node: NodeId,
        /// Number of ends.
        count: usize,
    },
}

/// What a step borrows from the solver: the vessels' grids and the values set by coupled
/// partners, the same for the explicit and the implicit schemes.
#[derive(Debug, Clone, Copy)]
pub struct StepInputs<'a> {
    /// The vessels' grids.
    pub grids: &'a [VesselGrid],
    /// The coupled inlet value, replacing the network's inlet.
    pub inlet_override: Option<InletValue>,
    /// Per link: the external lesion replacing its Young–Tsai model.
    pub external: &'a [Option<ExternalLesion>],
    /// Per vessel: the coupled intramyocardial pressure.
    pub p_im_override: &'a [Option<f64>],
    /// Per vessel: the reference area of the reflection condition at its outlet [m²].
    pub a_ref_out: &'a [f64],
}
