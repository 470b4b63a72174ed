//! The node equations of the box scheme, linearised at the Newton iterate: the inlet and the
//! outlets (one relation at a vessel end, from `crate::network1d::boundary`), junctions (mass and
//! total-pressure continuity) and lumped links (mass and ΔP(Q) + L dQ/dt, Young–Tsai or the
//! external lesion).
//!
//! A junction or link joins its parent end (towards the inlet) and its children's near ends,
//! each child presenting one relation from its sweep. Stages for one node and Newton iteration:
//! 1. the node's 2m − 1 linearised equations with the m − 1 child relations, in the 2m unknowns
//!    of its ends (`BoxScheme::eliminate_node`);
//! 2. Gauss elimination with partial pivoting of the children's unknowns, which leaves one
//!    relation at the parent end — the far relation of the parent vessel;
//! 3. once the parent end's update is known, back substitution for the children's
//!    (`BoxScheme::node_back_substitute`).

use super::cell::normalised;
use super::BoxScheme;
use crate::network1d::boundary::{EndPoint, InletValue};
use crate::network1d::grid::VesselGrid;
use crate::network1d::lumped::PressureDrop;
use crate::network1d::network::{Network, NodeId, NodeKind, MAX_JUNCTION_VESSELS};
use crate::network1d::state::{JunctionError, State, StepError, StepInputs};
use crate::network1d::tube;

impl BoxScheme {
    /// The outlet condition at the outlet end of terminal vessel `v`, linearised, as a scaled
    /// relation.
    pub(super) fn outlet_relation(
        &self,
        g: &VesselGrid,
        v: usize,
        st: &State,
        rho: f64,
    ) -> [f64; 3] {
        let i = g.n - 1;
        let k = g.offset + i;
        let law = self.outlet[v]
            .as_ref()
            .expect("validated: terminal vessels have an outlet")
            .law;
        normalised(law.relation(&self.end_point(g, v, st, i, k), rho))
    }

    /// The inlet condition `inlet` at the inlet end of the inlet vessel `v`, linearised, as a
    /// scaled relation.
    pub(super) fn inlet_relation(
        &self,
        g: &VesselGrid,
        v: usize,
        st: &State,
        inlet: InletValue,
    ) -> [f64; 3] {
        inlet.relation(&self.end_point(g, v, st, 0, g.offset))
    }

    /// Point `i` (flat index `k`) of vessel `v` at the iterate, as a boundary model sees it.
    fn end_point(&self, g: &VesselGrid, v: usize, st: &State, i: usize, k: usize) -> EndPoint {
        EndPoint {
            a: st.a[k],
            q: st.q[k],
            a0: g.profile.a0[i],
            beta: g.profile.beta[i],
            p_ext: g.p_ext,
            scale_a: self.scale_a[v],
            scale_q: self.scale_q[v],
        }
    }

    pub(super) fn end_index(g: &VesselGrid, outlet_end: bool) -> usize {
        g.offset + if outlet_end { g.n - 1 } else { 0 }
    }

    /// Node `n` (junction or link): its linearised equations with the relations of its child
    /// ends eliminated; returns the relation of its parent end. Stores the eliminated system for
    /// [`BoxScheme::node_back_substitute`].
    #[allow(clippy::too_many_arguments)]
    pub(super) fn eliminate_node(
        &mut self,
        net: &Network,
        inp: &StepInputs<'_>,
        st: &State,
        n: usize,
        dt: f64,
        rho: f64,
        t1: f64,
    ) -> Result<[f64; 3], StepError> {
        let ends = &self.tree.ends[n];
        let m = ends.len();
        let rows = 2 * m - 1;
        let cols = 2 * m + 1;
        let rhs = 2 * m;
        // column of end j's (δA, δQ): children 1..m first (2(j − 1)), the parent (j = 0) last
        let col = |j: usize| if j == 0 { 2 * (m - 1) } else { 2 * (j - 1) };
        let sys = &mut self.node_sys[n];
        sys[..rows * cols].fill(0.0);
        // end states and scales
        let mut qs: f64 = 0.0;
        let mut ps: f64 = 0.0;
        let mut state = [(0.0, 0.0, 0.0, 0.0, 0.0, 0.0); MAX_JUNCTION_VESSELS];
        for (j, e) in ends.iter().enumerate() {
            let g = &inp.grids[e.vessel];
            let i = if e.outlet_end { g.n - 1 } else { 0 };
            let k = g.offset + i;
            let (a0, b) = (g.profile.a0[i], g.profile.beta[i]);
            state[j] = (
                st.a[k],
                st.q[k],
                a0,
                b,
                g.p_ext,
                if e.outlet_end { 1.0 } else { -1.0 },
            );
            qs = qs.max(self.scale_q[e.vessel]);
            ps = ps.max(b * a0.sqrt());
        }
        // child relations: rows 0..m−1
        for j in 1..m {
            // a child presents the relation at its near end
            let r = self.rel_near[ends[j].vessel];
            let row = j - 1;
            sys[row * cols + col(j)] = r[0];
            sys[row * cols + col(j) + 1] = r[1];
            sys[row * cols + rhs] = r[2];
        }
        let base = m - 1;
        match net.nodes[n].kind {
            NodeKind::Junction => {
                // mass: Σ s Q = 0
                let mut sum = 0.0;
                for (j, e) in ends.iter().enumerate() {
                    let (_, q, _, _, _, s) = state[j];
                    sum += s * q;
                    sys[base * cols + col(j) + 1] = s * self.scale_q[e.vessel] / qs;
                }
                sys[base * cols + rhs] = -sum / qs;
                // total pressure of every child end equals the parent's
                let pt = |j: usize| {
                    let (a, q, a0, b, pe, _) = state[j];
                    let u = q / a;
                    (
                        pe + tube::transmural_pressure(a, a0, b) + 0.5 * rho * u * u,
                        b / (2.0 * a.sqrt()) - rho * u * u / a,
                        rho * u / a,
                    )
                };
                let (p0, p0a, p0q) = pt(0);
                let e0 = ends[0].vessel;
                for j in 1..m {
                    let (pj, pja, pjq) = pt(j);
                    let row = base + j;
                    let ej = ends[j].vessel;
                    sys[row * cols + col(j)] = pja * self.scale_a[ej] / ps;
                    sys[row * cols + col(j) + 1] = pjq * self.scale_q[ej] / ps;
                    sys[row * cols + col(0)] = -p0a * self.scale_a[e0] / ps;
                    sys[row * cols + col(0) + 1] = -p0q * self.scale_q[e0] / ps;
                    sys[row * cols + rhs] = -(pj - p0) / ps;
                }
            }
            NodeKind::Link(li) => {
                let up = if ends[0].outlet_end { 0 } else { 1 };
                let down = 1 - up;
                let model: &dyn PressureDrop = match &inp.external[li] {
                    Some(ext) => ext,
                    None => &net.links[li].model,
                };
                let (au, qu, a0u, bu, peu, _) = state[up];
                let (ad, qd, a0d, bd, ped, _) = state[down];
                let (vu, vd) = (ends[up].vessel, ends[down].vessel);
                // mass: Q_up − Q_down = 0
                sys[base * cols + col(up) + 1] = self.scale_q[vu] / qs;
                sys[base * cols + col(down) + 1] = -self.scale_q[vd] / qs;
                sys[base * cols + rhs] = -(qu - qd) / qs;
                // p_up − p_down = ΔP(Q, dQ/dt) with dQ/dt = (Q − Q_prev)/Δt
                let q_prev = st.link_q[li];
                let (drop, ddrop) = model.pressure_drop(qu, (qu - q_prev) / dt, &net.blood);
                let ddrop = ddrop + model.inertance(&net.blood) / dt;
                let pu = peu + tube::transmural_pressure(au, a0u, bu);
                let pd = ped + tube::transmural_pressure(ad, a0d, bd);
                let row = base + 1;
                sys[row * cols + col(up)] = bu / (2.0 * au.sqrt()) * self.scale_a[vu] / ps;
                sys[row * cols + col(up) + 1] = -ddrop * self.scale_q[vu] / ps;
                sys[row * cols + col(down)] = -bd / (2.0 * ad.sqrt()) * self.scale_a[vd] / ps;
                sys[row * cols + rhs] = -(pu - pd - drop) / ps;
            }
            NodeKind::Inlet | NodeKind::Terminal => unreachable!("not an inner node"),
        }
        // Gauss elimination with partial pivoting on the children's columns
        let nc = 2 * (m - 1);
        for c in 0..nc {
            let mut piv = c;
            for r in c + 1..rows {
                if sys[r * cols + c].abs() > sys[piv * cols + c].abs() {
                    piv = r;
                }
            }
            let pv = sys[piv * cols + c];
            if pv.is_nan() || pv.abs() <= 1e-300 {
                return Err(StepError::Junction(JunctionError::Singular {
                    node: NodeId(n as u32),
                    t: t1,
                    pivot: c,
                }));
            }
            if piv != c {
                for x in 0..cols {
                    sys.swap(piv * cols + x, c * cols + x);
                }
            }
            for r in c + 1..rows {
                let f = sys[r * cols + c] / pv;
                if f != 0.0 {
                    for x in c..cols {
                        sys[r * cols + x] -= f * sys[c * cols + x];
                    }
                }
            }
        }
        let last = (rows - 1) * cols;
        Ok(normalised([
            sys[last + nc],
            sys[last + nc + 1],
            sys[last + rhs],
        ]))
    }

    /// Node `n`: the children's end updates from the parent's (known) update.
    pub(super) fn node_back_substitute(&mut self, inp: &StepInputs<'_>, n: usize) {
        let ends = &self.tree.ends[n];
        let m = ends.len();
        let cols = 2 * m + 1;
        let rhs = 2 * m;
        let nc = 2 * (m - 1);
        let sys = &self.node_sys[n];
        let pg = &inp.grids[ends[0].vessel];
        let pk = Self::end_index(pg, ends[0].outlet_end);
        let (pa, pq) = (self.da[pk], self.dq[pk]);
        let mut x = [0.0; 2 * MAX_JUNCTION_VESSELS];
        for r in (0..nc).rev() {
            let mut s = sys[r * cols + rhs] - sys[r * cols + nc] * pa - sys[r * cols + nc + 1] * pq;
            for c in r + 1..nc {
                s -= sys[r * cols + c] * x[c];
            }
            x[r] = s / sys[r * cols + r];
        }
        for j in 1..m {
            let e = ends[j];
            let k = Self::end_index(&inp.grids[e.vessel], e.outlet_end);
            self.da[k] = x[2 * (j - 1)];
            self.dq[k] = x[2 * (j - 1) + 1];
        }
    }
}
