//! The solver: one type ([`Solver`]) over two implementations — the explicit schemes with local
//! or global time stepping ([`super::explicit`]) and the implicit box scheme
//! ([`super::implicit`]). It holds the grids, the scratch of its implementation and the values
//! coupled partners set (an external lesion, the inlet, the intramyocardial pressure); the
//! network and the state are borrowed on every call.
//!
//! A step ([`Solver::step`]): with an explicit scheme, plan the sub-steps of each vessel
//! ([`super::explicit::local`]), then run the ticks (interiors, then node conditions); with the
//! box scheme, one Newton solve of the whole network. [`Solver::stable_dt`] is the step each
//! implementation prefers: with local time stepping the one that minimises the point updates per
//! simulated second, in (½, 1] × the largest vessel's stable step; with global time stepping
//! the smallest vessel's stable step; with the box scheme its configured Δt.

use super::boundary::{InletValue, Outlet};
use super::explicit::characteristic::outgoing_characteristic;
use super::explicit::local::{best_local_step, vessel_stable_dt};
use super::explicit::Explicit;
use super::grid::{self, VesselGrid};
use super::implicit::{self, BoxScheme, BoxSettings};
use super::lumped::ExternalLesion;
use super::network::{Network, NodeKind, VesselId};
use super::options::{OptionsError, SchemeKind, SolverOptions, TimeStepping};
use super::probe::Probe;
use super::state::{State, StepError, StepInputs, StepStats};
use super::tube;

/// The implementation behind a [`Solver`].
#[derive(Debug)]
enum Method {
    /// LCG or MUSCL, with local or global time stepping.
    Explicit(Box<Explicit>),
    /// The implicit box scheme.
    Implicit(Box<BoxScheme>),
}

/// Grids and scratch; borrows the network and the state on every call.
#[derive(Debug)]
pub struct Solver {
    grids: Vec<VesselGrid>,
    method: Method,
    kind: SchemeKind,
    cfl: f64,
    /// Global or local time stepping (explicit schemes).
    stepping: TimeStepping,
    /// External lesion models replacing links (index = link), for the coupled interface.
    external: Vec<Option<ExternalLesion>>,
    /// Inlet value set by a coupled partner (heart model), replacing the network's inlet.
    inlet_override: Option<InletValue>,
    /// Intramyocardial pressure set by a coupled partner, per vessel (coronary outlets only).
    p_im_override: Vec<Option<f64>>,
    /// Reference area at each vessel's outlet for the reflection condition: the initial state [m²].
    a_ref_out: Vec<f64>,
}

impl Solver {
    /// Discretises `net` with `opts`.
    pub fn new(net: &Network, opts: &SolverOptions) -> Result<Self, OptionsError> {
        opts.validate()?;
        let grids = grid::build(net, opts);
        let a_ref_out = grid::outlet_reference_areas(net, &grids);
        let p_im_override = vec![None; net.vessels.len()];
        let method = match Explicit::new(opts.scheme, net, &grids) {
            Some(explicit) => Method::Explicit(Box::new(explicit)),
            None => {
                let rest = rest_state(net, &grids, &p_im_override);
                let settings = BoxSettings {
                    dt: opts.dt.unwrap_or(implicit::DEFAULT_DT),
                    theta: opts.theta.unwrap_or(implicit::DEFAULT_THETA),
                    tolerance: implicit::DEFAULT_TOLERANCE,
                };
                Method::Implicit(Box::new(BoxScheme::new(net, &grids, &rest, settings)?))
            }
        };
        Ok(Solver {
            method,
            kind: opts.scheme,
            cfl: opts.cfl,
            external: vec![None; net.links.len()],
            inlet_override: None,
            stepping: TimeStepping::default(),
            p_im_override,
            a_ref_out,
            grids,
        })
    }

    /// The scheme in use.
    pub fn scheme(&self) -> SchemeKind {
        self.kind
    }

    /// The grid of one vessel.
    pub fn grid(&self, v: VesselId) -> &VesselGrid {
        &self.grids[v.index()]
    }

    /// Total number of grid points.
    pub fn total_points(&self) -> usize {
        grid::total_points(&self.grids)
    }

    /// The initial state: at rest (Q = 0) at the network's initial pressure (or each vessel's
    /// external pressure); Windkessel capacitors charged to the same pressure.
    pub fn initial_state(&self, net: &Network) -> State {
        rest_state(net, &self.grids, &self.p_im_override)
    }

    /// Stable step of vessel `v` alone at the configured CFL [s]: CFL · Δx / max(|u| + c).
    pub fn vessel_stable_dt(&self, net: &Network, st: &State, v: VesselId) -> f64 {
        vessel_stable_dt(&self.grids[v.index()], st, net.blood.density, self.cfl)
    }

    /// The step for [`Solver::step`] at the configured CFL [s]. [`TimeStepping::Global`]: the
    /// smallest vessel's stable step (the largest stable global step).
    /// [`TimeStepping::Local`]: the largest vessel's stable step, so that the coarsest vessel
    /// takes one step per call and the others 2^k sub-steps. The box scheme: its configured Δt
    /// (`SolverOptions::dt`), which any step may exceed.
    pub fn stable_dt(&self, net: &Network, st: &State) -> f64 {
        if let Method::Implicit(b) = &self.method {
            return b.dt();
        }
        let per_vessel =
            || (0..self.grids.len()).map(|v| self.vessel_stable_dt(net, st, VesselId(v as u32)));
        match self.stepping {
            TimeStepping::Global => per_vessel().fold(f64::INFINITY, f64::min),
            TimeStepping::Local => best_local_step(&self.grids, per_vessel),
        }
    }

    /// Selects global or local time stepping for the following steps (default: local); no effect
    /// with the box scheme, which steps the whole network at its own Δt.
    pub fn set_time_stepping(&mut self, stepping: TimeStepping) {
        self.stepping = stepping;
    }

    /// The time stepping in use.
    pub fn time_stepping(&self) -> TimeStepping {
        self.stepping
    }

    /// Sub-steps each vessel takes in a step of `dt` [s] from state `st` (1 for every vessel with
    /// [`TimeStepping::Global`]); index = vessel.
    pub fn substeps(&mut self, net: &Network, st: &State, dt: f64) -> Vec<usize> {
        match &mut self.method {
            Method::Implicit(_) => vec![1; self.grids.len()],
            Method::Explicit(ex) => {
                let ticks = ex.plan(net, &self.grids, st, dt, self.stepping, self.cfl);
                ex.strides().iter().map(|s| ticks / s).collect()
            }
        }
    }

    /// Replaces the Young–Tsai model of link `link` by an external lesion (the coupled
    /// interface of issue #6); `None` restores the network's own model.
    pub fn set_external_lesion(&mut self, link: usize, model: Option<ExternalLesion>) {
        self.external[link] = model;
    }

    /// The outgoing characteristic at one end of vessel `v` at `st.t + dt` [m/s], traced back
    /// from `st` exactly as the boundary stage of [`Solver::step`] does (foot interpolation,
    /// friction and taper source terms): W₂ = u − 4c at the inlet end (`outlet_end = false`),
    /// W₁ = u + 4c at the outlet end. What a model coupled at that end (a heart at the inlet)
    /// needs to know the 1D side's pressure–flow relation before the step. `dt` must be the
    /// step the vessel itself takes (at most its [`Solver::vessel_stable_dt`]). Explicit schemes
    /// only: the box scheme has no outgoing characteristic (a heart at its inlet uses
    /// [`Solver::inlet_area_slope`]).
    pub fn end_characteristic(
        &self,
        net: &Network,
        st: &State,
        v: VesselId,
        outlet_end: bool,
        dt: f64,
    ) -> f64 {
        outgoing_characteristic(
            &self.grids[v.index()],
            &st.a,
            &st.q,
            outlet_end,
            dt,
            net.blood.density,
        )
    }

    /// The coupled inlet (for a heart model, issue #8): from the next step on the inlet prescribes
    /// `value` (held until changed) instead of the network's inlet waveform; `None` restores it.
    pub fn set_inlet_override(&mut self, value: Option<InletValue>) {
        self.inlet_override = value;
    }

    /// The coupled intramyocardial pressure (for a heart model): from the next step on, every
    /// coronary outlet ([`Outlet::Coronary`]) of the network uses P_im = `p_im` [Pa] (held until
    /// changed) instead of its own P_im(t) table; `None` restores the tables. Call it before each
    /// step with the left-ventricular pressure at the end of that step (Kim et al. 2010 take P_im
    /// = LV pressure for the left coronary arteries). P_im enters through its change over the
    /// step, so a jump in the value set acts as a step change of the intramyocardial pressure. For
    /// different pressures per outlet (e.g. the right ventricle's for the RCA) use
    /// [`Solver::set_intramyocardial_pressure_of`].
    pub fn set_intramyocardial_pressure(&mut self, p_im: Option<f64>) {
        self.p_im_override.fill(p_im);
    }

    /// [`Solver::set_intramyocardial_pressure`] for the coronary outlet of vessel `v` only (no
    /// effect on other outlet kinds).
    pub fn set_intramyocardial_pressure_of(&mut self, v: VesselId, p_im: Option<f64>) {
        self.p_im_override[v.index()] = p_im;
    }

    /// The implementation and what it borrows for a step.
    fn parts(&mut self) -> (&mut Method, StepInputs<'_>) {
        (
            &mut self.method,
            StepInputs {
                grids: &self.grids,
                inlet_override: self.inlet_override,
                external: &self.external,
                p_im_override: &self.p_im_override,
                a_ref_out: &self.a_ref_out,
            },
        )
    }

    /// Advances `st` by `dt` [s].
    ///
    /// With [`TimeStepping::Local`] (the default) every vessel takes 2^k equal sub-steps of at
    /// most its own stable step (see [`super::explicit`]); with [`TimeStepping::Global`] every
    /// vessel takes the one step `dt`, which must then be at most [`Solver::stable_dt`]. Either
    /// way the whole network ends at `st.t + dt`. The box scheme takes the one step `dt`.
    pub fn step(&mut self, net: &Network, st: &mut State, dt: f64) -> Result<StepStats, StepError> {
        let (stepping, cfl) = (self.stepping, self.cfl);
        match self.parts() {
            (Method::Implicit(b), inp) => b.step(net, &inp, st, dt),
            (Method::Explicit(ex), inp) => {
                let ticks = ex.plan(net, inp.grids, st, dt, stepping, cfl);
                ex.run_ticks(net, &inp, st, dt, ticks)
            }
        }
    }

    /// One step of [`Solver::stable_dt`], or of `max_dt` [s] if smaller; returns the statistics
    /// (the step taken in `dt`). The same as `step(net, st, stable_dt(net, st).min(max_dt))`
    /// with the vessels' stable steps computed once instead of twice.
    pub fn step_stable(
        &mut self,
        net: &Network,
        st: &mut State,
        max_dt: f64,
    ) -> Result<StepStats, StepError> {
        if self.stepping == TimeStepping::Global {
            if let Method::Explicit(_) = self.method {
                let dt = self.stable_dt(net, st).min(max_dt);
                return self.step(net, st, dt);
            }
        }
        let cfl = self.cfl;
        match self.parts() {
            (Method::Implicit(b), inp) => {
                // equal steps of at most Δt up to `max_dt`
                let n = (max_dt / b.dt() - 1e-9).ceil().max(1.0);
                let dt = if n.is_finite() { max_dt / n } else { b.dt() };
                b.step(net, &inp, st, dt)
            }
            (Method::Explicit(ex), inp) => {
                let dt = ex.local_step(inp.grids, st, net.blood.density, cfl, max_dt);
                let ticks = ex.plan_from_vessel_dt(net, dt);
                ex.run_ticks(net, &inp, st, dt, ticks)
            }
        }
    }

    /// Box scheme: copies what it remembers between steps into `h` ([`BoxScheme::history`]);
    /// false (and `h` untouched) with the explicit schemes, which remember nothing.
    pub fn history(&self, h: &mut implicit::BoxHistory) -> bool {
        match &self.method {
            Method::Implicit(b) => {
                b.history(h);
                true
            }
            Method::Explicit(_) => false,
        }
    }

    /// Box scheme: restores a history saved by [`Solver::history`] with the state of its time,
    /// so that stepping on from that state repeats the run exactly.
    pub fn set_history(&mut self, h: &implicit::BoxHistory) {
        if let Method::Implicit(b) = &mut self.method {
            b.set_history(h);
        }
    }

    /// Box scheme: dA/dQ at the inlet as the network answered the last step
    /// ([`BoxScheme::inlet_area_slope`]); `None` with the explicit schemes (they have the
    /// outgoing characteristic instead, [`Solver::end_characteristic`]).
    pub fn inlet_area_slope(&self, net: &Network) -> Option<f64> {
        match &self.method {
            Method::Implicit(b) => Some(b.inlet_area_slope(net)),
            Method::Explicit(_) => None,
        }
    }

    /// Value of a probe in state `st`.
    pub fn probe(&self, net: &Network, st: &State, p: &Probe) -> f64 {
        let _ = net;
        p.value(&self.grids[p.vessel.index()], st)
    }

    /// Pressure [Pa] at point `i` of vessel `v`.
    pub fn pressure_at(&self, st: &State, v: VesselId, i: usize) -> f64 {
        self.grids[v.index()].pressure(&st.a, i)
    }

    /// The coupled-interface state at link `link` (issue #6): flow into the lesion and the
    /// static pressures on both sides.
    pub fn interface_state(
        &self,
        net: &Network,
        st: &State,
        link: usize,
    ) -> crate::msgs::InterfaceState {
        let node = net
            .nodes
            .iter()
            .find(|n| n.kind == NodeKind::Link(link))
            .expect("link index from this network");
        let up = node.incoming[0];
        let down = node.outgoing[0];
        let gu = &self.grids[up.index()];
        crate::msgs::InterfaceState {
            time_s: st.t,
            q_in_m3_s: st.q[gu.offset + gu.n - 1],
            p_proximal_pa: self.pressure_at(st, up, gu.n - 1),
            p_distal_pa: self.pressure_at(st, down, 0),
            ..Default::default()
        }
    }
}

/// The initial state of `net` on `grids` (see [`Solver::initial_state`]).
fn rest_state(net: &Network, grids: &[VesselGrid], p_im_override: &[Option<f64>]) -> State {
    let mut a = vec![0.0; grid::total_points(grids)];
    let mut pc = vec![0.0; net.vessels.len()];
    for (k, g) in grids.iter().enumerate() {
        let p0 = net.initial_pressure.unwrap_or(g.p_ext);
        for i in 0..g.n {
            a[g.offset + i] =
                tube::area_at_pressure(p0 - g.p_ext, g.profile.a0[i], g.profile.beta[i])
                    .unwrap_or(g.profile.a0[i]);
        }
        pc[k] = p0;
    }
    let p_im = net
        .vessels
        .iter()
        .enumerate()
        .map(|(k, v)| match (&v.outlet, p_im_override[k]) {
            (Some(Outlet::Coronary(_)), Some(p)) => p,
            (Some(Outlet::Coronary(c)), None) => c.p_im(0.0),
            _ => 0.0,
        })
        .collect();
    State {
        p_im,
        t: 0.0,
        q: vec![0.0; a.len()],
        a,
        pc2: pc.clone(),
        pc,
        link_q: vec![0.0; net.links.len()],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::network1d::builtin;

    /// The preferred steps against their definitions: global stepping takes the smallest
    /// vessel's stable step, local stepping one in (½, 1] × the largest, whose sub-steps
    /// (powers of two) keep every vessel within its own stable step; the box scheme its Δt.
    #[test]
    fn stable_steps_follow_their_definitions() {
        let net = builtin::by_name("arterial61").unwrap();
        let opts = SolverOptions {
            points: Some(11),
            ..Default::default()
        };
        let mut solver = Solver::new(&net, &opts).unwrap();
        let st = solver.initial_state(&net);
        let per_vessel: Vec<f64> = (0..net.vessels.len())
            .map(|v| solver.vessel_stable_dt(&net, &st, VesselId(v as u32)))
            .collect();
        let (lo, hi) = per_vessel
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(lo, hi), &x| {
                (lo.min(x), hi.max(x))
            });
        let local = solver.stable_dt(&net, &st);
        assert!(local > 0.5 * hi && local <= hi, "{local} vs {hi}");
        let m = solver.substeps(&net, &st, local);
        for (v, &k) in m.iter().enumerate() {
            assert!(
                k.is_power_of_two() && local / k as f64 <= per_vessel[v],
                "vessel {v}"
            );
        }
        solver.set_time_stepping(TimeStepping::Global);
        assert_eq!(solver.stable_dt(&net, &st), lo);
        assert!(solver.substeps(&net, &st, lo).iter().all(|&k| k == 1));
        let boxed = SolverOptions {
            scheme: SchemeKind::Box,
            dt: Some(1e-3),
            ..opts
        };
        let solver = Solver::new(&net, &boxed).unwrap();
        assert_eq!(solver.stable_dt(&net, &st), 1e-3);
    }
}
