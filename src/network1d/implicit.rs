//! The implicit box scheme (Preissmann) for the whole network: a time step set by accuracy, not
//! by the Courant number of the shortest vessel.
//!
//! At 100 points per segment the 5 mm left main of `arterial61` allows explicit steps of 4.45 µs
//! (the explicit schemes need 2.0e8 point updates per simulated second even with local time
//! stepping). The box scheme has no such limit: at its default Δt = 2 ms it makes 500 steps per
//! cycle, a Courant number of up to ≈ 200 in the left main.
//!
//! ## The discretisation
//! Each cell [x_i, x_{i+1}] of a vessel carries the conservative equations (see [`super::scheme`])
//! centred in space and θ-weighted in time (Preissmann's box), U = (A, Q):
//! `(U_i + U_{i+1})^{n+1} − (U_i + U_{i+1})^n = −2Δt [θ D^{n+1} + (1 − θ) D^n]`, with
//! `D = (F_{i+1} − F_i)/Δx − (S_i + S_{i+1})/2 − D_rest` (F = (Q, Q²/A + βA^{3/2}/(3ρ)), S the
//! friction and taper source) and `D_rest` the same at the initial state at rest, so a tapered
//! vessel at rest stays exactly at rest. Summing the mass rows over a vessel telescopes: the
//! trapezoidal volume changes by exactly the end flows, and the junction rows conserve mass, so
//! the network conserves mass to round-off. θ = ½ (the default) is second order in Δx and Δt and
//! undamped; θ above ½ damps what the step does not resolve, at first order in Δt.
//!
//! A vessel of n points gives 2(n − 1) cell equations; every vessel end gets one more from its
//! node: the inlet condition, an outlet model (reflection, resistance, three-element Windkessel and
//! the Kim coronary bed, each implicit in the end flow), a junction (mass and total-pressure
//! continuity) or a lumped link (mass and ΔP(Q) + L dQ/dt, Young–Tsai or the external lesion).
//! The coupled heart inlet of [`crate::heart`] needs the outgoing characteristic of an explicit
//! scheme and is refused with this one.
//!
//! ## A step
//! Newton's method on the whole network, from the linear extrapolation of the last two states.
//! Each iteration solves the linearised system exactly, in O(points), by elimination on the tree
//! (networks are trees, the inlet node is the root):
//! 1. leaves first, every vessel's far end (away from the inlet) has one linear relation between
//!    its δA and δQ: an outlet condition, or the node's equations with the relations of the
//!    vessels beyond it eliminated (small dense Gauss elimination with pivoting);
//! 2. sweeping each vessel from its far end to its near end, each cell's two equations eliminate
//!    the far point (the 3×2 system's left null vector is the cross product of its columns), so the
//!    relation moves to the near point; the cell keeps the affine map δU_far = P δU_near + p;
//! 3. at the root, the inlet condition and the inlet vessel's relation give δU at the inlet;
//! 4. root first, the maps and the node eliminations give every other point's δU.
//!
//! Unknowns are scaled per vessel (A by its mean A0, Q by A0·c0) and relations are kept of order
//! one, so the elimination works with numbers of order one. The update is damped only to keep
//! every area above half its value. Iterations stop once the largest scaled update is below
//! 10⁻² (the error left is of the order of its square): from the extrapolated state most steps
//! take one iteration. On `arterial61` at 100 points the result differs from Newton converged to
//! 10⁻⁹ by < 3e-5 (relative L2 of mid-vessel flow), 300× below its difference from LCG.
//! A step that does not converge in 25 iterations, or whose area stays non-positive, is an error
//! naming the vessel, the point and the time.
//!
//! ## Accuracy and cost (measured; `tests/network1d_box.rs`, `cargo bench --bench net1d`)
//! Against LCG at 100 points per segment, relative L2 of mid-vessel pressure / flow over the last
//! cycle: Boileau cases 2–4 ≤ 0.04 % / 0.25 % (Δt = 2 ms); `arterial61` (3 cycles) ≤ 0.46 % /
//! 0.81 % at 2 ms and 0.46 % / 0.48 % at 1 ms, where LCG and MUSCL differ by 0.88 % / 2.7 %.
//! One core (CPU time): `arterial61` at 100 points 0.11 s per 1 s cycle at 2 ms (9.1× real time), 0.21 s at
//! 1 ms (4.8×); ADAN56 0.15 s (6.7×). About 34 ns per point and step, all included.

use super::boundary::{InletValue, Outlet};
use super::lumped::{ExternalLesion, PressureDrop};
use super::network::{Network, NodeKind, MAX_JUNCTION_VESSELS};
use super::scheme::VesselGrid;
use super::solver::{State, StepError, StepStats};
use super::tube;

/// Default time step of the box scheme [s].
pub const DEFAULT_DT: f64 = 2e-3;
/// Default time weight θ of the box scheme.
pub const DEFAULT_THETA: f64 = 0.5;
/// Default Newton tolerance on the largest scaled update.
pub const DEFAULT_TOLERANCE: f64 = 1e-2;
/// Backward-Euler steps at a start (see [`BoxScheme::step`]).
const START_STEPS: u32 = 3;
/// Newton iterations before a step fails.
const MAX_ITERATIONS: u32 = 25;

/// Rows and columns of the largest node system: 2m − 1 rows, 2m unknowns + the right-hand side.
const NODE_ROWS: usize = 2 * MAX_JUNCTION_VESSELS - 1;
const NODE_COLS: usize = 2 * MAX_JUNCTION_VESSELS + 1;

/// One vessel end at a node: the vessel and whether it is its outlet end (x = L).
#[derive(Debug, Clone, Copy, PartialEq)]
struct NodeEnd {
    vessel: usize,
    outlet_end: bool,
}

/// The network as a tree rooted at the inlet node.
#[derive(Debug, Clone)]
struct Tree {
    /// Vessels in breadth-first order from the inlet (parents before children).
    order: Vec<usize>,
    /// Per vessel: whether its near end (towards the inlet) is its inlet end x = 0.
    near_is_start: Vec<bool>,
    /// Per vessel: the node at its far end.
    far_node: Vec<usize>,
    /// Per node: its vessel ends, the parent's (towards the inlet) first.
    ends: Vec<Vec<NodeEnd>>,
}

impl Tree {
    fn new(net: &Network) -> Self {
        let nv = net.vessels.len();
        let nn = net.nodes.len();
        let mut at_node: Vec<Vec<NodeEnd>> = vec![Vec::new(); nn];
        for (v, &(from, to)) in net.ends.iter().enumerate() {
            at_node[from.index()].push(NodeEnd {
                vessel: v,
                outlet_end: false,
            });
            at_node[to.index()].push(NodeEnd {
                vessel: v,
                outlet_end: true,
            });
        }
        let root = net.ends[net.inlet_vessel.index()].0.index();
        let mut order = Vec::with_capacity(nv);
        let mut near_is_start = vec![true; nv];
        let mut far_node = vec![0; nv];
        let mut ends: Vec<Vec<NodeEnd>> = vec![Vec::new(); nn];
        let mut seen = vec![false; nv];
        ends[root] = at_node[root].clone();
        let mut queue = std::collections::VecDeque::from([root]);
        while let Some(n) = queue.pop_front() {
            for e in &at_node[n] {
                if seen[e.vessel] {
                    continue;
                }
                seen[e.vessel] = true;
                let v = e.vessel;
                order.push(v);
                // reached through its end at n: that end is the near one
                near_is_start[v] = !e.outlet_end;
                let (from, to) = net.ends[v];
                let far = if e.outlet_end { from } else { to }.index();
                far_node[v] = far;
                // its end at the far node is its outlet end iff the near one is its inlet
                let parent = NodeEnd {
                    vessel: v,
                    outlet_end: near_is_start[v],
                };
                let mut list = vec![parent];
                list.extend(at_node[far].iter().filter(|x| x.vessel != v).copied());
                ends[far] = list;
                queue.push_back(far);
            }
        }
        Tree {
            order,
            near_is_start,
            far_node,
            ends,
        }
    }
}

/// Per-step constants of an outlet condition: `p(A) = α + R Q` (resistance, Windkessel,
/// coronary: the capacitor pressures at the new time are affine in the end flow), or the
/// reflection condition.
#[derive(Debug, Clone, Copy, PartialEq)]
enum OutletLaw {
    Pressure {
        alpha: f64,
        r: f64,
    },
    Reflection {
        rt: f64,
        c0: f64,
    },
    /// Not a terminal vessel.
    None,
}

/// The box scheme's scratch and settings; owned by [`super::Solver`].
#[derive(Debug, Clone)]
pub struct BoxScheme {
    theta: f64,
    dt: f64,
    tolerance: f64,
    tree: Tree,
    /// Per vessel: area scale [m²] and flow scale [m³/s].
    scale_a: Vec<f64>,
    scale_q: Vec<f64>,
    /// Per cell (index of its left point): the rest-state residual D_rest [m/s, m³/s²].
    rest_a: Vec<f64>,
    rest_q: Vec<f64>,
    /// Per cell: the old-time part of the two (unscaled, ×2Δt) cell equations.
    old_a: Vec<f64>,
    old_q: Vec<f64>,
    /// Per point: F, S and their derivatives at the iterate.
    f: Vec<f64>,
    s: Vec<f64>,
    f_a: Vec<f64>,
    f_q: Vec<f64>,
    s_a: Vec<f64>,
    s_q: Vec<f64>,
    /// Per cell: δU_far = P δU_near + p as [P00, P01, P10, P11, p0, p1] (scaled unknowns).
    map: Vec<[f64; 6]>,
    /// Per vessel: the relation r·δU = γ at its far and near end, as [r_a, r_q, γ] (scaled).
    rel_far: Vec<[f64; 3]>,
    rel_near: Vec<[f64; 3]>,
    /// Per node: the eliminated node system (row-major NODE_ROWS × NODE_COLS).
    node_sys: Vec<[f64; NODE_ROWS * NODE_COLS]>,
    /// Per point: the scaled Newton update (δA/s_A, δQ/s_Q).
    da: Vec<f64>,
    dq: Vec<f64>,
    /// The state at the start of the step and the one before (for the predictor).
    a_n: Vec<f64>,
    q_n: Vec<f64>,
    a_prev: Vec<f64>,
    q_prev: Vec<f64>,
    /// (end time of the previous step, its length) when `a_prev` is the state before `a_n`.
    prev: Option<(f64, f64)>,
    /// Steps since the start or the last outside change of the state.
    since_start: u32,
    /// Per vessel: this step's outlet law.
    outlet: Vec<OutletLaw>,
    /// Per vessel: Windkessel / coronary capacitor pressures at the new time, affine in the end
    /// flow: (α1, γ1, α2, γ2).
    capacitor: Vec<[f64; 4]>,
}

/// Settings of the box scheme, validated by [`super::SolverOptions::validate`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoxSettings {
    /// Time step [s].
    pub dt: f64,
    /// Time weight θ in [½, 1].
    pub theta: f64,
    /// Newton tolerance on the largest scaled update.
    pub tolerance: f64,
}

/// What the box scheme borrows from the solver for one step.
#[derive(Debug)]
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

#[inline(always)]
fn point_terms(a: f64, q: f64, b3: f64, c1: f64, c2: f64, kr: f64) -> [f64; 6] {
    let sa = a.sqrt();
    let inv = 1.0 / a;
    let u = q * inv;
    [
        q * u + b3 * a * sa,
        -kr * u + a * (c1 * sa + c2),
        -u * u + 1.5 * b3 * sa,
        2.0 * u,
        kr * u * inv + 1.5 * c1 * sa + c2,
        -kr * inv,
    ]
}

/// A power of two within a factor 2 of 1/x for a positive normal x, without a division (on
/// the sweep's critical path a division would cost more than the rest of a cell); NaN stays NaN
/// (the scale is then tiny, not zero).
#[inline(always)]
fn pow2_recip(x: f64) -> f64 {
    let e = (x.to_bits() >> 52) & 0x7ff;
    f64::from_bits(2046u64.saturating_sub(e).max(1) << 52)
}

/// Normalises a relation [r_a, r_q, γ] to |r_a| + |r_q| = 1.
#[inline]
fn normalised(r: [f64; 3]) -> [f64; 3] {
    let s = 1.0 / (r[0].abs() + r[1].abs());
    [r[0] * s, r[1] * s, r[2] * s]
}

/// Per-vessel constants of the cell equations (see [`cell`]).
struct CellConstants {
    /// 2Δtθ/Δx.
    k2: f64,
    /// Δtθ.
    m2: f64,
    /// k2 · s_Q/s_A.
    kappa: f64,
    inv_sa: f64,
    inv_sq: f64,
    /// s_A/s_Q.
    ca: f64,
}

/// One vessel's point arrays at the iterate.
struct PointSlices<'a> {
    a: &'a [f64],
    q: &'a [f64],
    f: &'a [f64],
    s: &'a [f64],
    fa: &'a [f64],
    fq: &'a [f64],
    sa: &'a [f64],
    sq: &'a [f64],
    old_a: &'a [f64],
    old_q: &'a [f64],
}

/// Scaled residual of cell `e` (points e, e + 1) and the scaled Jacobian blocks of its left and
/// right point, each as [∂R_A/∂Â, ∂R_A/∂Q̂, ∂R_Q/∂Â, ∂R_Q/∂Q̂].
#[inline(always)]
fn cell(p: &PointSlices<'_>, c: &CellConstants, e: usize) -> ([f64; 2], [f64; 4], [f64; 4]) {
    let (l, r) = (e, e + 1);
    let res_a = ((p.a[l] + p.a[r]) + c.k2 * (p.q[r] - p.q[l]) + p.old_a[e]) * c.inv_sa;
    let res_q = ((p.q[l] + p.q[r]) + c.k2 * (p.f[r] - p.f[l]) - c.m2 * (p.s[l] + p.s[r])
        + p.old_q[e])
        * c.inv_sq;
    let jl = [
        1.0,
        -c.kappa,
        (-c.k2 * p.fa[l] - c.m2 * p.sa[l]) * c.ca,
        1.0 - c.k2 * p.fq[l] - c.m2 * p.sq[l],
    ];
    let jr = [
        1.0,
        c.kappa,
        (c.k2 * p.fa[r] - c.m2 * p.sa[r]) * c.ca,
        1.0 + c.k2 * p.fq[r] - c.m2 * p.sq[r],
    ];
    ([res_a, res_q], jl, jr)
}

/// Eliminates a cell's far point: from the cell's Jacobian blocks at its near point `jn` and far
/// point `jf`, its residual and the far point's relation `rel` [r_a, r_q, γ], returns the near
/// point's relation (rescaled to order one if `rescale`) and writes the map δU_far = P δU_near + p into `map`.
///
/// G = [jf; rel] (3×2) acts on δU_far, H = [jn; 0] on δU_near, b = [−res; γ]. The cross product
/// w of G's columns is its left null vector, so wᵀH δU_near = wᵀb is the near relation. The map
/// uses the far relation and the cell row with the larger minor: the relation carries what
/// comes from beyond the far end (the cell rows alone would shoot from the near end, amplifying
/// errors from cell to cell).
#[inline(always)]
fn eliminate(
    jn: [f64; 4],
    jf: [f64; 4],
    res: [f64; 2],
    rel: [f64; 3],
    map: &mut [f64; 6],
    rescale: bool,
) -> [f64; 3] {
    let g0 = [jf[0], jf[2], rel[0]];
    let g1 = [jf[1], jf[3], rel[1]];
    let b = [-res[0], -res[1], rel[2]];
    let w0 = g0[1] * g1[2] - g0[2] * g1[1];
    let w1 = g0[2] * g1[0] - g0[0] * g1[2];
    let w2 = g0[0] * g1[1] - g0[1] * g1[0];
    let near = [
        w0 * jn[0] + w1 * jn[2],
        w0 * jn[1] + w1 * jn[3],
        w0 * b[0] + w1 * b[1] + w2 * b[2],
    ];
    // rows (cell row k, relation): G' = [g0[k] g1[k]; rel0 rel1], H' = [jn row k; 0]
    let (ga0, ga1, ha0, ha1, ba) = if w0.abs() >= w1.abs() {
        (g0[1], g1[1], jn[2], jn[3], b[1])
    } else {
        (g0[0], g1[0], jn[0], jn[1], b[0])
    };
    let (gb0, gb1, bb) = (rel[0], rel[1], rel[2]);
    let inv = 1.0 / (ga0 * gb1 - ga1 * gb0);
    // G'^{-1} = [gb1, −ga1; −gb0, ga0] / det; P = −G'^{-1} H' (H' second row 0), p = G'^{-1} b'
    let (i00, i01, i10, i11) = (gb1 * inv, -ga1 * inv, -gb0 * inv, ga0 * inv);
    *map = [
        -i00 * ha0,
        -i00 * ha1,
        -i10 * ha0,
        -i10 * ha1,
        i00 * ba + i01 * bb,
        i10 * ba + i11 * bb,
    ];
    if !rescale {
        return near;
    }
    let sn = pow2_recip(near[0].abs() + near[1].abs());
    [near[0] * sn, near[1] * sn, near[2] * sn]
}

impl BoxScheme {
    /// Scratch for `net` discretised on `grids`, with the rest state `rest` (the initial state).
    pub fn new(net: &Network, grids: &[VesselGrid], rest: &State, settings: BoxSettings) -> Self {
        let np = rest.a.len();
        let nv = grids.len();
        let mut scale_a = vec![0.0; nv];
        let mut scale_q = vec![0.0; nv];
        let mut rest_a = vec![0.0; np];
        let mut rest_q = vec![0.0; np];
        for (v, g) in grids.iter().enumerate() {
            let a0 = g.profile.a0[..g.n].iter().sum::<f64>() / g.n as f64;
            let c0 = g.c_ref.iter().sum::<f64>() / g.n as f64;
            scale_a[v] = a0;
            scale_q[v] = a0 * c0;
            let t: Vec<[f64; 6]> = (0..g.n)
                .map(|i| {
                    let k = g.offset + i;
                    point_terms(
                        rest.a[k],
                        rest.q[k],
                        g.coef.b3[i],
                        g.coef.c1[i],
                        g.coef.c2[i],
                        g.kr,
                    )
                })
                .collect();
            for i in 0..g.n - 1 {
                let k = g.offset + i;
                rest_a[k] = (rest.q[k + 1] - rest.q[k]) / g.profile.dx;
                rest_q[k] = (t[i + 1][0] - t[i][0]) / g.profile.dx - 0.5 * (t[i][1] + t[i + 1][1]);
            }
        }
        BoxScheme {
            theta: settings.theta,
            dt: settings.dt,
            tolerance: settings.tolerance,
            tree: Tree::new(net),
            scale_a,
            scale_q,
            rest_a,
            rest_q,
            old_a: vec![0.0; np],
            old_q: vec![0.0; np],
            f: vec![0.0; np],
            s: vec![0.0; np],
            f_a: vec![0.0; np],
            f_q: vec![0.0; np],
            s_a: vec![0.0; np],
            s_q: vec![0.0; np],
            map: vec![[0.0; 6]; np],
            rel_far: vec![[0.0; 3]; nv],
            rel_near: vec![[0.0; 3]; nv],
            node_sys: vec![[0.0; NODE_ROWS * NODE_COLS]; net.nodes.len()],
            da: vec![0.0; np],
            dq: vec![0.0; np],
            a_n: vec![0.0; np],
            q_n: vec![0.0; np],
            a_prev: vec![0.0; np],
            q_prev: vec![0.0; np],
            prev: None,
            since_start: 0,
            outlet: vec![OutletLaw::None; nv],
            capacitor: vec![[0.0; 4]; nv],
        }
    }

    /// The configured time step [s].
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Forgets the previous state (the predictor then starts from the current state): after the
    /// state was changed from outside.
    pub fn reset(&mut self) {
        self.prev = None;
    }

    /// F, S and derivatives at every point of vessel `g` in state `(a, q)` into the point arrays.
    fn eval_points(&mut self, g: &VesselGrid, a: &[f64], q: &[f64]) {
        let r = g.offset..g.offset + g.n;
        let (a, q) = (&a[r.clone()], &q[r.clone()]);
        let (b3, c1, c2) = (&g.coef.b3[..g.n], &g.coef.c1[..g.n], &g.coef.c2[..g.n]);
        let f = &mut self.f[r.clone()];
        let s = &mut self.s[r.clone()];
        let fa = &mut self.f_a[r.clone()];
        let fq = &mut self.f_q[r.clone()];
        let sa = &mut self.s_a[r.clone()];
        let sq = &mut self.s_q[r];
        for i in 0..a.len() {
            let t = point_terms(a[i], q[i], b3[i], c1[i], c2[i], g.kr);
            f[i] = t[0];
            s[i] = t[1];
            fa[i] = t[2];
            fq[i] = t[3];
            sa[i] = t[4];
            sq[i] = t[5];
        }
    }

    /// Advances `st` by `dt` [s].
    pub fn step(
        &mut self,
        net: &Network,
        inp: &StepInputs<'_>,
        st: &mut State,
        dt: f64,
    ) -> Result<StepStats, StepError> {
        let t0 = st.t;
        let t1 = t0 + dt;
        // The first step (and the first after the state was changed from outside) is backward
        // Euler (θ = 1): a start that does not satisfy the equations (e.g. an inflow jump at
        // t = 0) would otherwise excite the undamped mode of θ = ½ for the whole run; one step
        // of first order keeps the scheme second order overall (Rannacher's start-up).
        if !matches!(self.prev, Some((t_end, _)) if t_end == st.t) {
            self.since_start = 0;
        }
        let theta = if self.since_start < START_STEPS {
            1.0
        } else {
            self.theta
        };
        self.since_start = self.since_start.saturating_add(1);
        self.a_n.copy_from_slice(&st.a);
        self.q_n.copy_from_slice(&st.q);
        // old-time parts of the cell equations (×2Δt)
        for g in inp.grids {
            self.eval_points(g, &st.a, &st.q);
            let w = 2.0 * dt * (1.0 - theta) / g.profile.dx;
            let ws = dt * (1.0 - theta);
            let w2 = 2.0 * dt;
            let r = g.offset..g.offset + g.n;
            let (a, q) = (&st.a[r.clone()], &st.q[r.clone()]);
            let (f, s) = (&self.f[r.clone()], &self.s[r.clone()]);
            let (ra, rq) = (&self.rest_a[r.clone()], &self.rest_q[r.clone()]);
            let (oa, oq) = (&mut self.old_a[r.clone()], &mut self.old_q[r]);
            for i in 0..g.n - 1 {
                oa[i] = -(a[i] + a[i + 1]) + w * (q[i + 1] - q[i]) - w2 * ra[i];
                oq[i] = -(q[i] + q[i + 1]) + w * (f[i + 1] - f[i])
                    - ws * (s[i] + s[i + 1])
                    - w2 * rq[i];
            }
        }
        self.set_outlets(net, inp, st, dt, t1);
        let inlet = inp.inlet_override.unwrap_or_else(|| net.inlet.value(t1));
        // predictor: linear extrapolation of the last two states (where it keeps the area
        // above half its value)
        if let Some((t_end, dt_prev)) = self.prev {
            if t_end == t0 && dt_prev > 0.0 {
                let r = dt / dt_prev;
                let (an, qn) = (&self.a_n[..], &self.q_n[..]);
                let (ap, qp) = (&self.a_prev[..an.len()], &self.q_prev[..an.len()]);
                let (a, q) = (&mut st.a[..an.len()], &mut st.q[..an.len()]);
                for k in 0..an.len() {
                    let pa = an[k] + r * (an[k] - ap[k]);
                    let keep = pa > 0.5 * an[k];
                    a[k] = if keep { pa } else { an[k] };
                    q[k] = if keep {
                        qn[k] + r * (qn[k] - qp[k])
                    } else {
                        qn[k]
                    };
                }
            }
        }
        let mut stats = StepStats {
            dt,
            ..Default::default()
        };
        let mut converged = false;
        let mut last = f64::INFINITY;
        for it in 1..=MAX_ITERATIONS {
            stats.max_junction_iterations = it;
            let (big, sum, bad) = self.newton_iteration(net, inp, st, dt, theta, inlet, t1)?;
            last = if sum.is_finite() { big } else { f64::NAN };
            if !sum.is_finite() {
                break;
            }
            if bad {
                // damping: take back part of the update so that every area keeps at least half
                // of its value
                let mut lambda: f64 = 1.0;
                for (v, g) in inp.grids.iter().enumerate() {
                    let sa = self.scale_a[v];
                    for k in g.offset..g.offset + g.n {
                        let d = self.da[k] * sa;
                        let a_before = st.a[k] - d;
                        if d < -0.5 * a_before {
                            lambda = lambda.min(-0.5 * a_before / d);
                        }
                    }
                }
                for (v, g) in inp.grids.iter().enumerate() {
                    let (sa, sq) = (self.scale_a[v], self.scale_q[v]);
                    for k in g.offset..g.offset + g.n {
                        st.a[k] -= (1.0 - lambda) * self.da[k] * sa;
                        st.q[k] -= (1.0 - lambda) * self.dq[k] * sq;
                    }
                }
                continue;
            }
            if big <= self.tolerance {
                converged = true;
                break;
            }
        }
        stats.max_junction_residual = last;
        if !converged {
            // the point with the largest (or a non-finite) update
            let mut worst = (0usize, 0usize);
            let mut m_worst = -1.0;
            for (v, g) in inp.grids.iter().enumerate() {
                for i in 0..g.n {
                    let k = g.offset + i;
                    let m = self.da[k].abs().max(self.dq[k].abs());
                    if m.is_nan() || m > m_worst || st.a[k].is_nan() {
                        m_worst = if m.is_nan() { f64::INFINITY } else { m };
                        worst = (v, i);
                    }
                }
            }
            let (v, i) = worst;
            let g = &inp.grids[v];
            let a = st.a[g.offset + i];
            st.a.copy_from_slice(&self.a_n);
            st.q.copy_from_slice(&self.q_n);
            if a.is_nan() || a <= 0.0 {
                return Err(StepError::NegativeArea {
                    vessel: net.vessels[v].name.clone(),
                    point: i,
                    t: t1,
                    value: a,
                });
            }
            return Err(StepError::NoConvergence {
                vessel: net.vessels[v].name.clone(),
                point: i,
                t: t1,
                update: last,
                iterations: stats.max_junction_iterations,
            });
        }
        self.finish(net, inp, st, dt, t1, &mut stats);
        Ok(stats)
    }

    /// The outlet laws of this step (capacitor pressures affine in the new end flow).
    fn set_outlets(&mut self, net: &Network, inp: &StepInputs<'_>, st: &State, dt: f64, t1: f64) {
        for (v, spec) in net.vessels.iter().enumerate() {
            let g = &inp.grids[v];
            let q_old = st.q[g.offset + g.n - 1];
            self.outlet[v] = match &spec.outlet {
                None => OutletLaw::None,
                Some(Outlet::Reflection { rt }) => OutletLaw::Reflection {
                    rt: *rt,
                    c0: tube::wave_speed(
                        inp.a_ref_out[v],
                        g.profile.beta[g.n - 1],
                        net.blood.density,
                    ),
                },
                Some(Outlet::Resistance { r, p_out }) => OutletLaw::Pressure {
                    alpha: *p_out,
                    r: *r,
                },
                Some(Outlet::Windkessel3 { r1, r2, c, p_v }) => {
                    let k = dt / (2.0 * c * r2);
                    let alpha =
                        (st.pc[v] * (1.0 - k) + dt / (2.0 * c) * q_old + 2.0 * k * p_v) / (1.0 + k);
                    let gamma = dt / (2.0 * c) / (1.0 + k);
                    self.capacitor[v] = [alpha, gamma, 0.0, 0.0];
                    OutletLaw::Pressure {
                        alpha,
                        r: r1 + gamma,
                    }
                }
                Some(Outlet::Coronary(k)) => {
                    let p_im = inp.p_im_override[v].unwrap_or_else(|| k.p_im(t1));
                    let (alpha, gamma) =
                        k.step_affine_dpim([st.pc[v], st.pc2[v]], q_old, dt, p_im - st.p_im[v]);
                    self.capacitor[v] = [alpha[0], gamma[0], alpha[1], gamma[1]];
                    OutletLaw::Pressure {
                        alpha: alpha[0],
                        r: k.ra + gamma[0],
                    }
                }
            };
        }
    }

    /// One Newton iteration: the linearised system solved on the tree, its scaled update (in
    /// `da`, `dq`) applied to `st`. Returns the largest scaled update, the sum of all (not
    /// finite if one is not) and whether an area fell below half its value.
    #[allow(clippy::too_many_arguments)]
    fn newton_iteration(
        &mut self,
        net: &Network,
        inp: &StepInputs<'_>,
        st: &mut State,
        dt: f64,
        theta: f64,
        inlet: InletValue,
        t1: f64,
    ) -> Result<(f64, f64, bool), StepError> {
        let rho = net.blood.density;
        // leaves first: each vessel's far relation, then the sweep to its near end
        for idx in (0..self.tree.order.len()).rev() {
            let v = self.tree.order[idx];
            let g = &inp.grids[v];
            let far = self.tree.far_node[v];
            self.rel_far[v] = match net.nodes[far].kind {
                NodeKind::Terminal => self.outlet_relation(net, g, v, st),
                _ => self.eliminate_node(net, inp, st, far, dt, rho, t1)?,
            };
            self.eval_points(g, &st.a, &st.q);
            self.sweep(g, v, st, dt, theta);
        }
        // the root: the inlet vessel's relation and the inlet condition
        let v = net.inlet_vessel.index();
        let g = &inp.grids[v];
        let k = g.offset;
        let (sa, sq) = (self.scale_a[v], self.scale_q[v]);
        let bc = match inlet {
            InletValue::Flow(q) => [0.0, 1.0, -(st.q[k] - q) / sq],
            InletValue::Pressure(p) => {
                let (a0, b) = (g.profile.a0[0], g.profile.beta[0]);
                let pa = g.p_ext + tube::transmural_pressure(st.a[k], a0, b);
                let dp = b / (2.0 * st.a[k].sqrt());
                let ps = b * a0.sqrt();
                [dp * sa / ps, 0.0, -(pa - p) / ps]
            }
        };
        let r = self.rel_near[v];
        let det = r[0] * bc[1] - r[1] * bc[0];
        if det.is_nan() || det.abs() <= 1e-300 {
            return Err(StepError::Boundary {
                vessel: net.vessels[v].name.clone(),
                what: "inlet",
                t: t1,
            });
        }
        self.da[k] = (r[2] * bc[1] - r[1] * bc[2]) / det;
        self.dq[k] = (r[0] * bc[2] - r[2] * bc[0]) / det;
        // root first: along each vessel, then into the vessels beyond its far node
        let (mut big, mut sum, mut bad) = (0.0f64, 0.0, false);
        for idx in 0..self.tree.order.len() {
            let v = self.tree.order[idx];
            let g = &inp.grids[v];
            let (b, s, d) = self.back_substitute(g, v, &mut st.a, &mut st.q);
            big = big.max(b);
            sum += s;
            bad |= d;
            let far = self.tree.far_node[v];
            if net.nodes[far].kind != NodeKind::Terminal {
                self.node_back_substitute(inp, far);
            }
        }
        Ok((big, sum, bad))
    }

    /// The outlet condition at the outlet end of terminal vessel `v`, linearised, as a scaled
    /// relation.
    fn outlet_relation(&self, net: &Network, g: &VesselGrid, v: usize, st: &State) -> [f64; 3] {
        let i = g.n - 1;
        let k = g.offset + i;
        let (a, q) = (st.a[k], st.q[k]);
        let (a0, b) = (g.profile.a0[i], g.profile.beta[i]);
        let (sa, sq) = (self.scale_a[v], self.scale_q[v]);
        let r = match self.outlet[v] {
            OutletLaw::Pressure { alpha, r } => {
                let ps = b * a0.sqrt();
                let p = g.p_ext + tube::transmural_pressure(a, a0, b);
                let dp = b / (2.0 * a.sqrt());
                [dp * sa / ps, -r * sq / ps, -(p - alpha - r * q) / ps]
            }
            OutletLaw::Reflection { rt, c0 } => {
                // (W2 − W2,0) + R_t (W1 − W1,0) = 0 with W1,2 = u ± 4c, W1,0 = −W2,0 = 4c0
                let rho = net.blood.density;
                let c = tube::wave_speed(a, b, rho);
                let u = q / a;
                let gv = u - 4.0 * c + 4.0 * c0 + rt * (u + 4.0 * c - 4.0 * c0);
                let du_da = -u / a;
                let dc_da = c / (4.0 * a);
                let ga = du_da - 4.0 * dc_da + rt * (du_da + 4.0 * dc_da);
                let gq = (1.0 + rt) / a;
                [ga * sa / c0, gq * sq / c0, -gv / c0]
            }
            OutletLaw::None => unreachable!("validated: terminal vessels have an outlet"),
        };
        normalised(r)
    }

    /// Cell equations of vessel `v` at the iterate and the sweep from its far to its near end.
    fn sweep(&mut self, g: &VesselGrid, v: usize, st: &State, dt: f64, theta: f64) {
        let (sa, sq) = (self.scale_a[v], self.scale_q[v]);
        let dx = g.profile.dx;
        let c = CellConstants {
            k2: 2.0 * dt * theta / dx,
            m2: dt * theta,
            kappa: 2.0 * dt * theta / dx * sq / sa,
            inv_sa: 1.0 / sa,
            inv_sq: 1.0 / sq,
            ca: sa / sq,
        };
        let r = g.offset..g.offset + g.n;
        let p = PointSlices {
            a: &st.a[r.clone()],
            q: &st.q[r.clone()],
            f: &self.f[r.clone()],
            s: &self.s[r.clone()],
            fa: &self.f_a[r.clone()],
            fq: &self.f_q[r.clone()],
            sa: &self.s_a[r.clone()],
            sq: &self.s_q[r.clone()],
            old_a: &self.old_a[r.clone()],
            old_q: &self.old_q[r.clone()],
        };
        let map = &mut self.map[r];
        let cells = g.n - 1;
        let mut rel = self.rel_far[v];
        // (relations are rescaled every fourth cell: a cell changes their size by at most
        // about (1 + κ)², far from overflow in four cells)
        if self.tree.near_is_start[v] {
            for e in (0..cells).rev() {
                let (res, jl, jr) = cell(&p, &c, e);
                rel = eliminate(jl, jr, res, rel, &mut map[e], e % 4 == 0);
            }
        } else {
            for (e, m) in map.iter_mut().enumerate().take(cells) {
                let (res, jl, jr) = cell(&p, &c, e);
                rel = eliminate(jr, jl, res, rel, m, e % 4 == 3);
            }
        }
        self.rel_near[v] = normalised(rel);
    }

    /// Along vessel `v` from its near end (δU known) to its far end: every point's update
    /// (into `da`, `dq`), applied to the state. Returns the largest scaled update, the sum of
    /// all updates (not finite if one is not) and whether an area fell below half its value.
    fn back_substitute(
        &mut self,
        g: &VesselGrid,
        v: usize,
        a: &mut [f64],
        q: &mut [f64],
    ) -> (f64, f64, bool) {
        let (sa, sq) = (self.scale_a[v], self.scale_q[v]);
        let r = g.offset..g.offset + g.n;
        let (a, q) = (&mut a[r.clone()], &mut q[r.clone()]);
        let (da, dq) = (&mut self.da[r.clone()], &mut self.dq[r.clone()]);
        let map = &self.map[r];
        let cells = g.n - 1;
        let mut big: f64 = 0.0;
        let mut sum = 0.0;
        let mut bad = false;
        let mut apply = |i: usize, x: f64, y: f64| {
            let an = a[i] + x * sa;
            bad |= an < 0.5 * a[i];
            a[i] = an;
            q[i] += y * sq;
            big = big.max(x.abs()).max(y.abs());
            sum += x + y;
        };
        if self.tree.near_is_start[v] {
            let (mut x, mut y) = (da[0], dq[0]);
            apply(0, x, y);
            for e in 0..cells {
                let m = &map[e];
                let (nx, ny) = (m[0] * x + m[1] * y + m[4], m[2] * x + m[3] * y + m[5]);
                (da[e + 1], dq[e + 1]) = (nx, ny);
                apply(e + 1, nx, ny);
                (x, y) = (nx, ny);
            }
        } else {
            let (mut x, mut y) = (da[cells], dq[cells]);
            apply(cells, x, y);
            for e in (0..cells).rev() {
                let m = &map[e];
                let (nx, ny) = (m[0] * x + m[1] * y + m[4], m[2] * x + m[3] * y + m[5]);
                (da[e], dq[e]) = (nx, ny);
                apply(e, nx, ny);
                (x, y) = (nx, ny);
            }
        }
        (big, sum, bad)
    }

    fn end_index(g: &VesselGrid, outlet_end: bool) -> usize {
        g.offset + if outlet_end { g.n - 1 } else { 0 }
    }

    /// Node `n` (junction or link): its linearised equations with the relations of its child
    /// ends eliminated; returns the relation of its parent end. Stores the eliminated system for
    /// [`BoxScheme::node_back_substitute`].
    #[allow(clippy::too_many_arguments)]
    fn eliminate_node(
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
                return Err(StepError::Junction(
                    super::junction::JunctionError::NoConvergence {
                        node: super::network::NodeId(n as u32),
                        t: t1,
                        residual: f64::NAN,
                        iterations: 0,
                    },
                ));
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
    fn node_back_substitute(&mut self, inp: &StepInputs<'_>, n: usize) {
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

    /// After convergence: the outlet and link states, junction mass statistics, the predictor's
    /// history and the time.
    fn finish(
        &mut self,
        net: &Network,
        inp: &StepInputs<'_>,
        st: &mut State,
        dt: f64,
        t1: f64,
        stats: &mut StepStats,
    ) {
        let rho = net.blood.density;
        for (v, spec) in net.vessels.iter().enumerate() {
            let g = &inp.grids[v];
            let q = st.q[g.offset + g.n - 1];
            match &spec.outlet {
                Some(Outlet::Windkessel3 { .. }) => {
                    let c = self.capacitor[v];
                    st.pc[v] = c[0] + c[1] * q;
                }
                Some(Outlet::Coronary(k)) => {
                    let c = self.capacitor[v];
                    st.pc[v] = c[0] + c[1] * q;
                    st.pc2[v] = c[2] + c[3] * q;
                    st.p_im[v] = inp.p_im_override[v].unwrap_or_else(|| k.p_im(t1));
                }
                _ => {}
            }
        }
        for (n, node) in net.nodes.iter().enumerate() {
            match node.kind {
                NodeKind::Link(li) => {
                    let g = &inp.grids[node.incoming[0].index()];
                    st.link_q[li] = st.q[g.offset + g.n - 1];
                }
                NodeKind::Junction => {
                    let mut qmax: f64 = 0.0;
                    let mut sum = 0.0;
                    for e in &self.tree.ends[n] {
                        let g = &inp.grids[e.vessel];
                        let i = if e.outlet_end { g.n - 1 } else { 0 };
                        let (a0, b) = (g.profile.a0[i], g.profile.beta[i]);
                        qmax += 1e-3 * a0 * tube::wave_speed(a0, b, rho);
                        let q = st.q[Self::end_index(g, e.outlet_end)];
                        sum += if e.outlet_end { q } else { -q };
                    }
                    for e in &self.tree.ends[n] {
                        let g = &inp.grids[e.vessel];
                        qmax = qmax.max(st.q[Self::end_index(g, e.outlet_end)].abs());
                    }
                    stats.max_junction_mass_error =
                        stats.max_junction_mass_error.max(sum.abs() / qmax);
                }
                _ => {}
            }
        }
        std::mem::swap(&mut self.a_prev, &mut self.a_n);
        std::mem::swap(&mut self.q_prev, &mut self.q_n);
        self.prev = Some((t1, dt));
        st.t = t1;
    }
}
