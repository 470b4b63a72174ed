//! Local time stepping: how one step Δt is cut into ticks, each vessel v taking m_v = 2^k equal
//! sub-steps (the smallest power of two with Δt/m_v within its stable step), and which step
//! minimises the point updates per simulated second ([`best_local_step`]).

use super::Explicit;
use crate::network1d::grid::VesselGrid;
use crate::network1d::network::{Network, NodeKind};
use crate::network1d::options::TimeStepping;
use crate::network1d::state::State;

/// Stable step of vessel grid `g` alone in state `st` at Courant number `cfl` [s]:
/// CFL · Δx / max(|u| + c).
pub fn vessel_stable_dt(g: &VesselGrid, st: &State, rho: f64, cfl: f64) -> f64 {
    let inv_2rho = 0.5 / rho;
    let a = &st.a[g.offset..g.offset + g.n];
    let q = &st.q[g.offset..g.offset + g.n];
    let beta = &g.profile.beta[..g.n];
    let mut smax: f64 = 0.0;
    for ((&a, &q), &b) in a.iter().zip(q).zip(beta) {
        let s = (q / a).abs() + (b * a.sqrt() * inv_2rho).sqrt();
        // not f64::max: NaN (a broken state) propagates as a zero step, caught by the step
        smax = if s > smax || s.is_nan() { s } else { smax };
    }
    cfl * g.profile.dx / smax
}

/// The step for local time stepping from the vessels' stable steps (`per_vessel` yields them in
/// vessel order, and can be called twice). The cost of a step dt is Σ n_v m_v(dt) / dt point
/// updates per simulated second, m_v the power-of-two sub-steps of vessel v; it is smallest for
/// some dt in (dt_max/2, dt_max] (halving dt never lowers it). The cheapest of `CANDIDATES`
/// steps geometrically spaced there is within 2^(1/CANDIDATES) of the optimum.
pub fn best_local_step<I: Iterator<Item = f64>>(
    grids: &[VesselGrid],
    per_vessel: impl Fn() -> I,
) -> f64 {
    const CANDIDATES: usize = 16;
    let dt_max = per_vessel().fold(0.0, f64::max);
    let mut cand = [0.0; CANDIDATES];
    for (j, c) in cand.iter_mut().enumerate() {
        *c = dt_max * (-(j as f64) / CANDIDATES as f64).exp2();
    }
    let mut cost = [0.0; CANDIDATES];
    for (g, dtv) in grids.iter().zip(per_vessel()) {
        for (c, &dt) in cost.iter_mut().zip(&cand) {
            *c += (g.n * substeps_for(dt, dtv)) as f64;
        }
    }
    let best = (0..CANDIDATES)
        .min_by(|&i, &j| (cost[i] / cand[i]).total_cmp(&(cost[j] / cand[j])))
        .unwrap_or(0);
    cand[best]
}

/// The smallest power of two m with `dt / m ≤ dt_stable`.
#[inline]
pub fn substeps_for(dt: f64, dt_stable: f64) -> usize {
    let ratio = dt / dt_stable;
    if ratio <= 1.0 {
        1
    } else {
        (ratio.ceil() as usize).next_power_of_two()
    }
}

impl Explicit {
    /// Sub-steps of the coming step of `dt` [s]: fills each vessel's stride (its step in ticks)
    /// and each node's (the smallest stride of its vessels); returns the number of ticks.
    pub fn plan(
        &mut self,
        net: &Network,
        grids: &[VesselGrid],
        st: &State,
        dt: f64,
        stepping: TimeStepping,
        cfl: f64,
    ) -> usize {
        if stepping == TimeStepping::Global {
            self.stride.fill(1);
            self.node_stride.fill(1);
            return 1;
        }
        let rho = net.blood.density;
        for (v, g) in grids.iter().enumerate() {
            self.vessel_dt[v] = vessel_stable_dt(g, st, rho, cfl);
        }
        self.plan_from_vessel_dt(net, dt)
    }

    /// Local stepping: every vessel's stable step at `cfl` into `vessel_dt`, and the step for
    /// them ([`best_local_step`]), at most `max_dt` [s].
    pub fn local_step(
        &mut self,
        grids: &[VesselGrid],
        st: &State,
        rho: f64,
        cfl: f64,
        max_dt: f64,
    ) -> f64 {
        for (v, g) in grids.iter().enumerate() {
            self.vessel_dt[v] = vessel_stable_dt(g, st, rho, cfl);
        }
        best_local_step(grids, || self.vessel_dt.iter().copied()).min(max_dt)
    }

    /// [`Explicit::plan`] from the stable steps already in `vessel_dt` (local stepping).
    pub fn plan_from_vessel_dt(&mut self, net: &Network, dt: f64) -> usize {
        // sub-steps per vessel: the smallest power of two with dt / m ≤ its stable step
        for v in 0..self.stride.len() {
            self.stride[v] = substeps_for(dt, self.vessel_dt[v]);
        }
        let ticks = self.stride.iter().copied().max().unwrap_or(1);
        for s in self.stride.iter_mut() {
            *s = ticks / *s;
        }
        // the two vessels of a lumped link step together (its inertance integrates over one
        // common step); repeat for chains of links
        loop {
            let mut changed = false;
            for node in &net.nodes {
                if let NodeKind::Link(_) = node.kind {
                    let (u, d) = (node.incoming[0].index(), node.outgoing[0].index());
                    let s = self.stride[u].min(self.stride[d]);
                    changed |= self.stride[u] != s || self.stride[d] != s;
                    self.stride[u] = s;
                    self.stride[d] = s;
                }
            }
            if !changed {
                break;
            }
        }
        for (n, node) in net.nodes.iter().enumerate() {
            self.node_stride[n] = node
                .incoming
                .iter()
                .chain(&node.outgoing)
                .map(|v| self.stride[v.index()])
                .min()
                .unwrap_or(1);
        }
        ticks
    }

    /// Per vessel: the length of its sub-step in ticks of the planned step.
    pub fn strides(&self) -> &[usize] {
        &self.stride
    }

    /// Time [s] from the start of vessel `v`'s current step to tick `k1` (≥ 1) of ticks `h` [s]:
    /// how far its outgoing characteristics are traced back at a node solved at tick `k1`.
    pub(super) fn trace_dt(&self, v: usize, k1: usize, h: f64) -> f64 {
        ((k1 - 1) % self.stride[v] + 1) as f64 * h
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Sub-steps against their definition (the smallest power of two m with dt/m ≤ dt_stable),
    /// checked by brute force over m.
    #[test]
    fn substeps_are_the_smallest_stable_power_of_two() {
        for &(dt, stable) in &[
            (1.0, 2.0),
            (1.0, 1.0),
            (1.0, 0.3),
            (5e-3, 4.45e-6),
            (1.0, 0.5),
        ] {
            let m = substeps_for(dt, stable);
            assert!(m.is_power_of_two() && dt / m as f64 <= stable);
            let brute = (0..40)
                .map(|k| 1usize << k)
                .find(|&m| dt / m as f64 <= stable);
            assert_eq!(Some(m), brute, "{dt} {stable}");
        }
    }
}
