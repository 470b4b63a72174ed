//! The explicit schemes: an interior scheme advances each vessel's interior points from the old
//! state ([`Scheme`]: [`lcg`], the seed's, and [`muscl`], the cross-check), then the vessel ends
//! are set by the node conditions — inlet, outlets ([`crate::network1d::boundary`]), junctions
//! and links ([`crate::network1d::junction`]) — from the outgoing characteristics
//! ([`characteristic`]), the same for every scheme. The equations are those of
//! [`crate::network1d::grid`].
//!
//! Local time stepping ([`crate::network1d::TimeStepping::Local`], the default; [`local`]): one
//! step over Δt gives every vessel v its own m_v = 2^k equal sub-steps, the smallest power of two
//! with Δt/m_v within its stable (CFL) step, so the 5 mm left main of `arterial61` sub-steps many
//! times while the long segments take one step. The step is cut into ticks of the finest
//! sub-step. Stages of one tick:
//! 1. every vessel whose sub-step starts at this tick keeps its state ("old") and the scheme
//!    advances its interior points by its own sub-step;
//! 2. every node with a vessel whose sub-step ends at the next tick is solved there: each vessel
//!    end gets its outgoing characteristic at that time by tracing it back from the start of its
//!    own sub-step (linear interpolation of W at the foot, friction integrated along it), so a
//!    coarser neighbour enters a finer vessel's junction with its characteristic interpolated in
//!    time; the junction enforces mass conservation and total-pressure continuity at every solve
//!    (junction mass to round-off at every tick); a coarser vessel's end values written at
//!    intermediate ticks are replaced by the solve at the end of its own sub-step;
//! 3. inlet, outlets, junctions and links set the end points from those characteristics. The
//!    two vessels of a lumped link always share one sub-step (the link's inertance integrates
//!    over it).
//!
//! [`crate::network1d::TimeStepping::Global`] is the plain scheme: every vessel takes the one
//! step Δt ≤ the smallest vessel's stable step (one tick).

pub mod characteristic;
pub mod lcg;
pub mod local;
pub mod muscl;

use characteristic::outgoing_characteristic;

use super::boundary::{End, OutletMemory, OutletStep};
use super::grid::VesselGrid;
use super::junction::{solve_junction, solve_link, JunctionStats};
use super::lumped::PressureDrop;
use super::network::{Network, NodeId, NodeKind, VesselId, MAX_JUNCTION_VESSELS};
use super::options::SchemeKind;
use super::state::{State, StepError, StepInputs, StepStats};
use super::tube;

/// A scheme advances the interior points `1..n-1` of one vessel.
pub trait Scheme: std::fmt::Debug + Send {
    /// Writes the new interior values into `a`, `q` (end points untouched) from `a_old`, `q_old`.
    #[allow(clippy::too_many_arguments)]
    fn advance_interior(
        &mut self,
        g: &VesselGrid,
        rho: f64,
        a_old: &[f64],
        q_old: &[f64],
        a: &mut [f64],
        q: &mut [f64],
        dt: f64,
    );
}

/// Builds an explicit scheme with scratch buffers for vessels of up to `max_points` points;
/// `None` for the box scheme, which steps the whole network itself.
pub fn build(kind: SchemeKind, max_points: usize) -> Option<Box<dyn Scheme>> {
    match kind {
        SchemeKind::Lcg => Some(Box::new(lcg::Lcg::new(max_points))),
        SchemeKind::Muscl => Some(Box::new(muscl::Muscl::new(max_points))),
        SchemeKind::Box => None,
    }
}

/// Momentum flux F = Q²/A + b3·A√A [m⁴/s²] and source S = −K_R Q/A + A(c1·√A + c2) [m³/s²]
/// at one point with coefficients `b3`, `c1`, `c2` ([`crate::network1d::grid::FluxCoefficients`]).
#[inline(always)]
fn flux_and_source(a: f64, q: f64, b3: f64, c1: f64, c2: f64, kr: f64) -> (f64, f64) {
    let sa = a.sqrt();
    let inv_a = 1.0 / a;
    let f = q * q * inv_a + b3 * a * sa;
    let s = -kr * q * inv_a + a * (c1 * sa + c2);
    (f, s)
}

/// The explicit solver's scheme and scratch; owned by [`crate::network1d::Solver`], which lends
/// it the grids and the coupled inputs on every step.
#[derive(Debug)]
pub struct Explicit {
    scheme: Box<dyn Scheme>,
    /// The state at the start of each vessel's current sub-step.
    a_old: Vec<f64>,
    q_old: Vec<f64>,
    junction_out: [(f64, f64); MAX_JUNCTION_VESSELS],
    /// Per vessel: the length of its sub-step in ticks of the current step (see `plan`).
    stride: Vec<usize>,
    /// Per vessel: its stable step at the start of the current step [s].
    vessel_dt: Vec<f64>,
    /// Per node: the smallest stride of its vessels (the node is solved every that many ticks).
    node_stride: Vec<usize>,
}

impl Explicit {
    /// Scheme `kind` (LCG or MUSCL) and scratch for `net` discretised on `grids`; `None` for the
    /// box scheme.
    pub fn new(kind: SchemeKind, net: &Network, grids: &[VesselGrid]) -> Option<Self> {
        let max_n = grids.iter().map(|g| g.n).max().unwrap_or(3);
        let points = super::grid::total_points(grids);
        Some(Explicit {
            scheme: build(kind, max_n)?,
            a_old: vec![0.0; points],
            q_old: vec![0.0; points],
            junction_out: [(0.0, 0.0); MAX_JUNCTION_VESSELS],
            stride: vec![1; net.vessels.len()],
            vessel_dt: vec![0.0; net.vessels.len()],
            node_stride: vec![1; net.nodes.len()],
        })
    }

    /// Runs the `ticks` ticks of a planned step of `dt` [s] ([`Explicit::plan`]).
    pub fn run_ticks(
        &mut self,
        net: &Network,
        inp: &StepInputs<'_>,
        st: &mut State,
        dt: f64,
        ticks: usize,
    ) -> Result<StepStats, StepError> {
        let rho = net.blood.density;
        let h = dt / ticks as f64;
        let t0 = st.t;
        let mut stats = StepStats {
            dt,
            ..Default::default()
        };
        for k in 0..ticks {
            // vessels whose step starts at tick k: keep the old state, advance the interior
            for (v, g) in inp.grids.iter().enumerate() {
                let stride = self.stride[v];
                if k % stride != 0 {
                    continue;
                }
                let r = g.offset..g.offset + g.n;
                self.a_old[r.clone()].copy_from_slice(&st.a[r.clone()]);
                self.q_old[r.clone()].copy_from_slice(&st.q[r.clone()]);
                let dtv = stride as f64 * h;
                self.scheme.advance_interior(
                    g,
                    rho,
                    &self.a_old[r.clone()],
                    &self.q_old[r.clone()],
                    &mut st.a[r.clone()],
                    &mut st.q[r],
                    dtv,
                );
                let interior = &st.a[g.offset + 1..g.offset + g.n - 1];
                // one branch-free pass (NaN fails `a > 0`), the position only on failure
                let positive = interior.iter().fold(true, |ok, &a| ok & (a > 0.0));
                if !positive {
                    let i = interior
                        .iter()
                        .position(|&a| a.is_nan() || a <= 0.0)
                        .unwrap_or(0);
                    return Err(StepError::NegativeArea {
                        vessel: net.vessels[v].name.clone(),
                        point: i + 1,
                        t: t0 + (k + stride) as f64 * h,
                        value: interior[i],
                    });
                }
            }
            // nodes with a vessel whose step ends at tick k + 1
            let k1 = k + 1;
            let t1 = if k1 == ticks {
                t0 + dt
            } else {
                t0 + k1 as f64 * h
            };
            for n in 0..net.nodes.len() {
                if k1 % self.node_stride[n] == 0 {
                    self.solve_node(net, inp, st, n, k1, h, t1, &mut stats)?;
                }
            }
        }
        st.t = t0 + dt;
        Ok(stats)
    }

    /// Solves node `n` at tick `k1` (time `t1`): inlet, outlet, junction or link. A vessel whose
    /// step ends later contributes its characteristic traced from the start of its step; the
    /// end values written for it are overwritten by the solve at the end of its step.
    #[allow(clippy::too_many_arguments)]
    fn solve_node(
        &self,
        net: &Network,
        inp: &StepInputs<'_>,
        st: &mut State,
        n: usize,
        k1: usize,
        h: f64,
        t1: f64,
        stats: &mut StepStats,
    ) -> Result<(), StepError> {
        let rho = net.blood.density;
        let node = &net.nodes[n];
        let trace = |v: VesselId| self.trace_dt(v.index(), k1, h);
        match node.kind {
            NodeKind::Inlet => {
                let v = net.inlet_vessel;
                self.apply_inlet(net, inp, st, trace(v), t1)?
            }
            NodeKind::Terminal => {
                let v = node.incoming[0];
                self.apply_outlet(net, inp, st, v, trace(v), t1)?
            }
            NodeKind::Junction => {
                let mut ends = [End {
                    w: 0.0,
                    sign: 1.0,
                    a0: 1.0,
                    beta: 1.0,
                    p_ext: 0.0,
                    a_guess: 1.0,
                }; MAX_JUNCTION_VESSELS];
                let mut m = 0;
                for &v in &node.incoming {
                    ends[m] = self.end_of(inp.grids, st, v, true, trace(v), rho);
                    m += 1;
                }
                for &v in &node.outgoing {
                    ends[m] = self.end_of(inp.grids, st, v, false, trace(v), rho);
                    m += 1;
                }
                let mut out = self.junction_out;
                let js = solve_junction(&ends[..m], rho, NodeId(n as u32), t1, &mut out[..m])?;
                // relative imbalance |Σ s Q| / max(max |Q|, 10⁻³ Σ A0 c0)
                let mut qmax: f64 = ends[..m]
                    .iter()
                    .map(|e| 1e-3 * e.a0 * tube::wave_speed(e.a0, e.beta, rho))
                    .sum();
                let mut qsum = 0.0;
                for (k, &v) in node.incoming.iter().chain(&node.outgoing).enumerate() {
                    let outlet_end = k < node.incoming.len();
                    set_end(inp.grids, st, v, outlet_end, out[k].0, out[k].1);
                    let qk = out[k].0 * out[k].1;
                    qmax = qmax.max(qk.abs());
                    qsum += ends[k].sign * qk;
                }
                stats.max_junction_mass_error =
                    stats.max_junction_mass_error.max(qsum.abs() / qmax);
                merge(stats, &js);
            }
            NodeKind::Link(li) => {
                // both vessels share one stride (see `plan`)
                let dt = trace(node.incoming[0]);
                let up = self.end_of(inp.grids, st, node.incoming[0], true, dt, rho);
                let down = self.end_of(inp.grids, st, node.outgoing[0], false, dt, rho);
                let model: &dyn PressureDrop = match &inp.external[li] {
                    Some(ext) => ext,
                    None => &net.links[li].model,
                };
                let (out, js) = solve_link(
                    &up,
                    &down,
                    model,
                    &net.blood,
                    st.link_q[li],
                    dt,
                    NodeId(n as u32),
                    t1,
                )?;
                set_end(inp.grids, st, node.incoming[0], true, out[0].0, out[0].1);
                set_end(inp.grids, st, node.outgoing[0], false, out[1].0, out[1].1);
                st.link_q[li] = out[0].0 * out[0].1;
                merge(stats, &js);
            }
        }
        Ok(())
    }

    fn apply_inlet(
        &self,
        net: &Network,
        inp: &StepInputs<'_>,
        st: &mut State,
        dt: f64,
        t1: f64,
    ) -> Result<(), StepError> {
        let rho = net.blood.density;
        let v = net.inlet_vessel;
        let e = self.end_of(inp.grids, st, v, false, dt, rho);
        let value = inp.inlet_override.unwrap_or_else(|| net.inlet.value(t1));
        let (a, u) = value
            .solve_explicit(&e, rho)
            .ok_or_else(|| StepError::Boundary {
                vessel: net.vessels[v.index()].name.clone(),
                what: "inlet",
                t: t1,
            })?;
        set_end(inp.grids, st, v, false, a, u);
        Ok(())
    }

    fn apply_outlet(
        &self,
        net: &Network,
        inp: &StepInputs<'_>,
        st: &mut State,
        v: VesselId,
        dt: f64,
        t1: f64,
    ) -> Result<(), StepError> {
        let rho = net.blood.density;
        let e = self.end_of(inp.grids, st, v, true, dt, rho);
        let outlet = net.vessels[v.index()]
            .outlet
            .as_ref()
            .expect("validated: terminal vessels have an outlet");
        let (k, g) = (v.index(), &inp.grids[v.index()]);
        let step = OutletStep {
            dt,
            t1,
            q_old: self.q_old[g.offset + g.n - 1],
            p_im_override: inp.p_im_override[k],
            a_ref: inp.a_ref_out[k],
        };
        let mut mem = OutletMemory {
            pc: st.pc[k],
            pc2: st.pc2[k],
            p_im: st.p_im[k],
        };
        let solved = outlet.solve_explicit(&e, &step, &mut mem, rho);
        (st.pc[k], st.pc2[k], st.p_im[k]) = (mem.pc, mem.pc2, mem.p_im);
        let (a, u) = solved.ok_or_else(|| StepError::Boundary {
            vessel: net.vessels[k].name.clone(),
            what: outlet.what(),
            t: t1,
        })?;
        set_end(inp.grids, st, v, true, a, u);
        Ok(())
    }

    /// Vessel `v`'s end with its outgoing characteristic traced over `dt` [s] from the start of
    /// its sub-step.
    fn end_of(
        &self,
        grids: &[VesselGrid],
        st: &State,
        v: VesselId,
        outlet_end: bool,
        dt: f64,
        rho: f64,
    ) -> End {
        let g = &grids[v.index()];
        let i = if outlet_end { g.n - 1 } else { 0 };
        End {
            w: outgoing_characteristic(g, &self.a_old, &self.q_old, outlet_end, dt, rho),
            sign: if outlet_end { 1.0 } else { -1.0 },
            a0: g.profile.a0[i],
            beta: g.profile.beta[i],
            p_ext: g.p_ext,
            a_guess: st.a[g.offset + i],
        }
    }
}

/// Writes (A, u) at one end of vessel `v`.
fn set_end(grids: &[VesselGrid], st: &mut State, v: VesselId, outlet_end: bool, a: f64, u: f64) {
    let g = &grids[v.index()];
    let k = g.offset + if outlet_end { g.n - 1 } else { 0 };
    st.a[k] = a;
    st.q[k] = a * u;
}

fn merge(stats: &mut StepStats, js: &JunctionStats) {
    stats.max_junction_iterations = stats.max_junction_iterations.max(js.iterations);
    stats.max_junction_residual = stats.max_junction_residual.max(js.residual);
}

/// The test vessel of the schemes' closed-form checks: `boileau-cca` without friction, taper or
/// stenosis, at 21 points.
#[cfg(test)]
pub(super) fn frictionless_cca() -> (Network, Vec<VesselGrid>) {
    use crate::network1d::options::SolverOptions;
    use crate::network1d::{builtin, grid};
    let mut spec = builtin::by_name("boileau-cca").unwrap().into_spec();
    spec.blood.viscosity = 0.0;
    spec.vessels[0].radius_out = None;
    spec.vessels[0].stenosis = None;
    let net = Network::new(spec).unwrap();
    let opts = SolverOptions {
        points: Some(21),
        ..Default::default()
    };
    let grids = grid::build(&net, &opts);
    (net, grids)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A uniform flow in an untapered vessel without friction is an exact steady solution
    /// (closed form: F constant, S = 0): one step of LCG and of MUSCL leaves every interior
    /// point unchanged, bit for bit.
    #[test]
    fn uniform_flow_is_steady() {
        let (net, grids) = frictionless_cca();
        let g = &grids[0];
        let n = g.n;
        let a_old = vec![1.1 * g.profile.a0[0]; n];
        let q_old = vec![0.3 * a_old[0]; n];
        for kind in [SchemeKind::Lcg, SchemeKind::Muscl] {
            let mut scheme = build(kind, n).unwrap();
            let (mut a, mut q) = (vec![0.0; n], vec![0.0; n]);
            scheme.advance_interior(g, net.blood.density, &a_old, &q_old, &mut a, &mut q, 1e-4);
            for i in 1..n - 1 {
                assert_eq!((a[i], q[i]), (a_old[i], q_old[i]), "{kind:?} point {i}");
            }
        }
    }
}
