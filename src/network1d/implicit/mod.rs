//! The implicit box scheme (Preissmann) for the whole network: a time step set by accuracy, not
//! by the Courant number of the shortest vessel, so a short vessel at fine resolution does not
//! bound the step of the whole network as it does with the explicit schemes.
//!
//! ## The discretisation
//! Each cell [x_i, x_{i+1}] of a vessel carries the conservative equations (see
//! [`super::grid`]) centred in space and θ-weighted in time (Preissmann's box), U = (A, Q):
//! `(U_i + U_{i+1})^{n+1} − (U_i + U_{i+1})^n = −2Δt [θ D^{n+1} + (1 − θ) D^n]`, with
//! `D = (F_{i+1} − F_i)/Δx − (S_i + S_{i+1})/2 − D_rest` (F = (Q, Q²/A + βA^{3/2}/(3ρ)), S the
//! friction and taper source) and `D_rest` the same at the initial state at rest, so a tapered
//! vessel at rest stays exactly at rest. Summing the mass rows over a vessel telescopes: the
//! trapezoidal volume changes by exactly the end flows, and the junction rows conserve mass, so
//! the network conserves mass to round-off. θ = ½ (the default) is second order in Δx and Δt and
//! undamped; θ above ½ damps what the step does not resolve, at first order in Δt.
//!
//! A vessel of n points gives 2(n − 1) cell equations (`cell`); every vessel end gets one more
//! from its node (`node`): the inlet condition, an outlet model (reflection, resistance,
//! three-element Windkessel and the Kim coronary bed, each implicit in the end flow; their
//! linearisations live with the models in [`super::boundary`]), a junction (mass and
//! total-pressure continuity) or a lumped link (mass and ΔP(Q) + L dQ/dt, Young–Tsai or the
//! external lesion). A heart at the inlet ([`crate::heart`]) has no outgoing characteristic to
//! linearise on here; it uses the root relation of the elimination instead
//! ([`BoxScheme::inlet_area_slope`]) and re-steps from the same start with the scheme's history
//! restored ([`BoxScheme::set_history`]).
//!
//! ## A step
//! Newton's method on the whole network, from the linear extrapolation of the last two states.
//! Each iteration solves the linearised system exactly, in O(points), by elimination on the tree
//! (`tree`: networks without merging vessels are trees, the inlet node is the root):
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
//! take one iteration. A step that does not converge in 25 iterations, or whose area stays
//! non-positive, is an error naming the vessel, the point and the time.

mod cell;
mod node;
mod tree;

use cell::point_terms;
use tree::Tree;

use super::boundary::{BoxOutlet, InletValue, OutletMemory, OutletStep};
use super::grid::VesselGrid;
use super::network::{Network, NodeKind, MAX_JUNCTION_VESSELS};
use super::options::OptionsError;
use super::state::{State, StepError, StepInputs, StepStats};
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
    /// Per vessel: this step's outlet (its law and capacitor pressures; `None`: not terminal).
    outlet: Vec<Option<BoxOutlet>>,
    /// The inlet vessel's near relation of the last Newton iteration (scaled, [r_a, r_q, γ]).
    inlet_rel: [f64; 3],
}

/// What the box scheme remembers between steps (the predictor's previous state and the
/// steps since its start), for a checkpoint of a run that may step again from an earlier
/// state ([`BoxScheme::history`], [`BoxScheme::set_history`]).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BoxHistory {
    a_prev: Vec<f64>,
    q_prev: Vec<f64>,
    prev: Option<(f64, f64)>,
    since_start: u32,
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

impl BoxScheme {
    /// Scratch for `net` discretised on `grids`, with the rest state `rest` (the initial state);
    /// an error if `net` is not a tree (has merging vessels).
    pub fn new(
        net: &Network,
        grids: &[VesselGrid],
        rest: &State,
        settings: BoxSettings,
    ) -> Result<Self, OptionsError> {
        let tree = Tree::new(net)?;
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
        Ok(BoxScheme {
            theta: settings.theta,
            dt: settings.dt,
            tolerance: settings.tolerance,
            tree,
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
            outlet: vec![None; nv],
            inlet_rel: [0.0; 3],
        })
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

    /// Copies the scheme's history into `h` (no allocation once `h` has this network's size).
    pub fn history(&self, h: &mut BoxHistory) {
        h.a_prev.clone_from(&self.a_prev);
        h.q_prev.clone_from(&self.q_prev);
        h.prev = self.prev;
        h.since_start = self.since_start;
    }

    /// Restores a history from [`BoxScheme::history`]: the next step from the state of that
    /// time continues the run as it went on from there.
    pub fn set_history(&mut self, h: &BoxHistory) {
        self.a_prev.clone_from(&h.a_prev);
        self.q_prev.clone_from(&h.q_prev);
        self.prev = h.prev;
        self.since_start = h.since_start;
    }

    /// dA/dQ [m²/(m³/s)] at the inlet along the rest of the network's linearised equations
    /// (the root relation of the tree elimination) at the last Newton iteration: what the
    /// network answers to a change of the inlet flow over the step, e.g. for a heart at the
    /// inlet. NaN before any step.
    pub fn inlet_area_slope(&self, net: &Network) -> f64 {
        let v = net.inlet_vessel.index();
        let r = self.inlet_rel;
        if self.prev.is_none() || r[0] == 0.0 {
            return f64::NAN;
        }
        -r[1] / r[0] * self.scale_a[v] / self.scale_q[v]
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
            self.old_time_terms(g, st, dt, theta);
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
        let rho = net.blood.density;
        for (v, spec) in net.vessels.iter().enumerate() {
            let g = &inp.grids[v];
            self.outlet[v] = spec.outlet.as_ref().map(|outlet| {
                let step = OutletStep {
                    dt,
                    t1,
                    q_old: st.q[g.offset + g.n - 1],
                    p_im_override: inp.p_im_override[v],
                    a_ref: inp.a_ref_out[v],
                };
                let mem = OutletMemory {
                    pc: st.pc[v],
                    pc2: st.pc2[v],
                    p_im: st.p_im[v],
                };
                outlet.box_step(&step, &mem, g.profile.beta[g.n - 1], rho)
            });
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
                NodeKind::Terminal => self.outlet_relation(g, v, st, rho),
                _ => self.eliminate_node(net, inp, st, far, dt, rho, t1)?,
            };
            self.eval_points(g, &st.a, &st.q);
            self.sweep(g, v, st, dt, theta);
        }
        // the root: the inlet vessel's relation and the inlet condition
        let v = net.inlet_vessel.index();
        let g = &inp.grids[v];
        let k = g.offset;
        let bc = self.inlet_relation(g, v, st, inlet);
        let r = self.rel_near[v];
        self.inlet_rel = r;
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
            if let (Some(outlet), Some(out)) = (&spec.outlet, &self.outlet[v]) {
                let mut mem = OutletMemory {
                    pc: st.pc[v],
                    pc2: st.pc2[v],
                    p_im: st.p_im[v],
                };
                outlet.box_finish(out, q, &mut mem);
                (st.pc[v], st.pc2[v], st.p_im[v]) = (mem.pc, mem.pc2, mem.p_im);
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
