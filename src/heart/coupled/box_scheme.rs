//! The heart at the inlet of the implicit box scheme, which has no outgoing characteristic to
//! linearise on (see the parent module's documentation, "The box scheme").

use super::{inlet_step, AorticHeart, CoupledError, InletCoupling, InletStep};
use crate::heart::solver::LinearLoad;
use crate::network1d::{Network, Solver, State, StepStats};

impl InletCoupling {
    /// [`InletCoupling::step`] with the box scheme: the network is stepped with a trial inlet
    /// flow and answers with its inlet pressure and, from the tree elimination's root relation,
    /// dp/dQ ([`Solver::inlet_area_slope`]). The heart steps against that linear load; the
    /// network steps again, from the same start and with the scheme's history of that start
    /// ([`Solver::set_history`]), with the heart's flow, until the heart's and the network's
    /// inlet pressures agree within `tolerance_pa` or `max_iterations` heart solves are done.
    /// The first network step is at the committed aortic flow. So a step costs one network
    /// step more than its heart solves; on an error neither the heart nor the network has
    /// changed.
    pub(super) fn step_box<H: AorticHeart>(
        &mut self,
        heart: &mut H,
        net: &Network,
        solver: &mut Solver,
        st: &mut State,
        dt: f64,
    ) -> Result<InletStep, H::Error> {
        let mut start = self.start.take().unwrap_or_else(|| st.clone());
        start.clone_from(st);
        let mut history = std::mem::take(&mut self.history);
        solver.history(&mut history);
        let result = self.box_iterations(heart, net, solver, st, (&start, &history), dt);
        if result.is_err() {
            solver.set_history(&history);
            st.clone_from(&start);
        }
        self.start = Some(start);
        self.history = history;
        result
    }

    /// The iterations of [`InletCoupling::step_box`] from `start` (the state and the box
    /// scheme's history at the step's start).
    fn box_iterations<H: AorticHeart>(
        &mut self,
        heart: &mut H,
        net: &Network,
        solver: &mut Solver,
        st: &mut State,
        start: (&State, &crate::network1d::implicit::BoxHistory),
        dt: f64,
    ) -> Result<InletStep, H::Error> {
        let t1 = start.0.t + dt;
        let mut q = heart.committed_flow();
        let lv = self.last_lv;
        let (mut p, mut z, _) = self.box_network_step(net, solver, st, dt, q, lv)?;
        let mut stats;
        let mut iterations = 0;
        let out = loop {
            let load = LinearLoad { p0: p - z * q, z };
            let out = heart.trial(t1, dt, load, iterations)?;
            iterations += 1;
            q = out.aortic_flow;
            solver.set_history(start.1);
            st.clone_from(start.0);
            (p, z, stats) = self.box_network_step(net, solver, st, dt, q, Some(out.lv_pressure))?;
            if (out.aortic_pressure - p).abs() <= self.params.tolerance_pa
                || iterations >= self.params.max_iterations
            {
                break out;
            }
        };
        heart.commit();
        self.last_lv = Some(out.lv_pressure);
        Ok(inlet_step(net, solver, st, out, iterations, stats))
    }

    /// One box step with inlet flow `q` (and, with
    /// [`Intramyocardial::LeftVentricle`](super::Intramyocardial::LeftVentricle), the coronary
    /// beds' P_im from the LV pressure `lv`); returns the inlet pressure, dp/dQ there and the
    /// step's statistics.
    fn box_network_step(
        &mut self,
        net: &Network,
        solver: &mut Solver,
        st: &mut State,
        dt: f64,
        q: f64,
        lv: Option<f64>,
    ) -> Result<(f64, f64, StepStats), CoupledError> {
        let stats = self.network_step(net, solver, st, dt, q, lv)?;
        let v = net.inlet_vessel;
        let g = solver.grid(v);
        let a = st.a[g.offset];
        let dp_da = g.profile.beta[0] / (2.0 * a.sqrt());
        let slope = solver.inlet_area_slope(net).unwrap_or(f64::NAN);
        Ok((solver.pressure_at(st, v, 0), dp_da * slope, stats))
    }
}
