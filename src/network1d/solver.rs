//! The time stepper: plain state ([`State`]), a solver holding only grids and scratch
//! ([`Solver`]), and the simple path for callers ([`Simulation`]) that runs cardiac cycles to
//! periodic convergence and samples probes.
//!
//! Local time stepping ([`TimeStepping::Local`], the default): one call of [`Solver::step`] over
//! Δt gives every vessel v its own m_v = 2^k equal sub-steps, the smallest power of two with
//! Δt/m_v within its stable (CFL) step, so the 5 mm left main of `arterial61` sub-steps 64 times
//! while the long segments take one step. The step is cut into ticks of the finest sub-step.
//! Stages of one tick:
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
//! [`Solver::stable_dt`] then returns the step that minimises the point updates per simulated
//! second (within 4.4 %), in (½, 1] × the largest vessel's stable step. [`TimeStepping::Global`]
//! is the plain scheme: every vessel takes the one step Δt ≤ the smallest vessel's stable step.

use super::boundary::{area_for_flow, outlet_resistance, Inlet, InletValue, Outlet};
use super::implicit::{self, BoxScheme, BoxSettings, StepInputs};
use super::junction::{solve_junction, solve_link, End, JunctionError, JunctionStats};
use super::lumped::{ExternalLesion, PressureDrop};
use super::network::{Network, NodeId, NodeKind, VesselId, MAX_JUNCTION_VESSELS};
use super::scheme::{self, FluxCoefficients, Scheme, SchemeKind, VesselGrid};
use super::tube;
use super::vessel::VesselProfile;

/// Default grid points per segment (the seed's 100).
pub const DEFAULT_POINTS: usize = 100;

/// Solver parameters.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SolverOptions {
    /// Interior scheme.
    pub scheme: SchemeKind,
    /// Courant number for the time step, in (0, 1] (default 0.9).
    pub cfl: f64,
    /// Points per segment for every vessel (overrides each vessel's `points`); when `None`, a
    /// vessel's own `points` or [`DEFAULT_POINTS`].
    pub points: Option<usize>,
    /// Target grid spacing Δx [m] for every vessel (points = ⌈L/Δx⌉ + 1, at least 3); used when
    /// `points` is `None`, before each vessel's own `points`.
    pub dx: Option<f64>,
    /// Time step Δt [s] of the implicit box scheme ([`SchemeKind::Box`]), > 0 (default
    /// [`implicit::DEFAULT_DT`], 2 ms); the explicit schemes ignore it (their step follows `cfl`).
    pub dt: Option<f64>,
    /// Time weight θ of the box scheme, in [0.5, 1] (default [`implicit::DEFAULT_THETA`], 0.5):
    /// ½ is second order and undamped, larger values damp the modes the step does not resolve.
    pub theta: Option<f64>,
}

impl Default for SolverOptions {
    fn default() -> Self {
        SolverOptions {
            scheme: SchemeKind::Lcg,
            cfl: 0.9,
            points: None,
            dx: None,
            dt: None,
            theta: None,
        }
    }
}

/// Why solver options were rejected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OptionsError {
    /// CFL outside (0, 1].
    #[error("field `cfl` must be in (0, 1], is {0}")]
    Cfl(f64),
    /// Too few points.
    #[error("field `points` must be at least 3, is {0}")]
    Points(usize),
    /// Non-positive target spacing.
    #[error("field `dx` must be > 0, is {0}")]
    Dx(f64),
    /// Non-positive box-scheme step.
    #[error("field `dt` must be > 0 s, is {0}")]
    Dt(f64),
    /// Box-scheme time weight outside [0.5, 1].
    #[error("field `theta` must be in [0.5, 1], is {0}")]
    Theta(f64),
}

impl SolverOptions {
    /// Checks the ranges.
    pub fn validate(&self) -> Result<(), OptionsError> {
        if !(self.cfl > 0.0 && self.cfl <= 1.0) {
            return Err(OptionsError::Cfl(self.cfl));
        }
        if let Some(n) = self.points {
            if n < 3 {
                return Err(OptionsError::Points(n));
            }
        }
        if let Some(dx) = self.dx {
            if !(dx.is_finite() && dx > 0.0) {
                return Err(OptionsError::Dx(dx));
            }
        }
        if let Some(dt) = self.dt {
            if !(dt.is_finite() && dt > 0.0) {
                return Err(OptionsError::Dt(dt));
            }
        }
        if let Some(th) = self.theta {
            if !(0.5..=1.0).contains(&th) {
                return Err(OptionsError::Theta(th));
            }
        }
        Ok(())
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

/// Where on a vessel a probe sits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Site {
    /// x = 0.
    Inlet,
    /// The middle point (point (n−1)/2; exact for odd n).
    Mid,
    /// x = L.
    Outlet,
}

/// What a probe measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// Pressure p [Pa].
    P,
    /// Flow Q [m³/s].
    Q,
    /// Area A [m²].
    A,
    /// Velocity u [m/s].
    U,
}

/// One sampled quantity.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Probe {
    /// The vessel.
    pub vessel: VesselId,
    /// Where on it.
    pub site: Site,
    /// What.
    pub quantity: Quantity,
}

impl Probe {
    /// Column name `<vessel>.<inlet|mid|outlet>.<p|q|a|u>`.
    pub fn name(&self, net: &Network) -> String {
        let s = match self.site {
            Site::Inlet => "inlet",
            Site::Mid => "mid",
            Site::Outlet => "outlet",
        };
        let q = match self.quantity {
            Quantity::P => "p",
            Quantity::Q => "q",
            Quantity::A => "a",
            Quantity::U => "u",
        };
        format!("{}.{s}.{q}", net.vessels[self.vessel.index()].name)
    }

    /// Parses `<vessel>.<site>.<quantity>` against a network.
    pub fn parse(s: &str, net: &Network) -> Result<Self, String> {
        let mut parts = s.rsplitn(3, '.');
        let (Some(q), Some(site), Some(v)) = (parts.next(), parts.next(), parts.next()) else {
            return Err(format!(
                "probe `{s}` is not `<vessel>.<inlet|mid|outlet>.<p|q|a|u>`"
            ));
        };
        let vessel = net
            .vessel_id(v)
            .ok_or_else(|| format!("probe `{s}`: no vessel named `{v}`"))?;
        let site = match site {
            "inlet" => Site::Inlet,
            "mid" => Site::Mid,
            "outlet" => Site::Outlet,
            _ => return Err(format!("probe `{s}`: site must be inlet, mid or outlet")),
        };
        let quantity = match q {
            "p" => Quantity::P,
            "q" => Quantity::Q,
            "a" => Quantity::A,
            "u" => Quantity::U,
            _ => return Err(format!("probe `{s}`: quantity must be p, q, a or u")),
        };
        Ok(Probe {
            vessel,
            site,
            quantity,
        })
    }
}

/// How [`Solver::step`] advances the vessels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TimeStepping {
    /// Every vessel at its own stable step: 2^k sub-steps of the step, per vessel, with the
    /// junctions between vessels of different steps solved at the finer side's times.
    #[default]
    Local,
    /// One step for the whole network (the smallest vessel's stable step bounds it).
    Global,
}

/// Grids and scratch; borrows the network and the state on every call.
#[derive(Debug)]
pub struct Solver {
    grids: Vec<VesselGrid>,
    /// The explicit interior scheme (`None` for the box scheme).
    scheme: Option<Box<dyn Scheme>>,
    /// The implicit box scheme's solver (`Some` for [`SchemeKind::Box`] only).
    implicit: Option<Box<BoxScheme>>,
    kind: SchemeKind,
    cfl: f64,
    a_old: Vec<f64>,
    q_old: Vec<f64>,
    /// External lesion models replacing links (index = link), for the coupled interface.
    external: Vec<Option<ExternalLesion>>,
    /// Inlet value set by a coupled partner (heart model), replacing the network's inlet.
    inlet_override: Option<InletValue>,
    junction_out: [(f64, f64); MAX_JUNCTION_VESSELS],
    /// Global or local time stepping.
    stepping: TimeStepping,
    /// Intramyocardial pressure set by a coupled partner, per vessel (coronary outlets only).
    p_im_override: Vec<Option<f64>>,
    /// Per vessel: the length of its sub-step in ticks of the current step (see `plan`).
    stride: Vec<usize>,
    /// Per vessel: its stable step at the start of the current step [s].
    vessel_dt: Vec<f64>,
    /// Per node: the smallest stride of its vessels (the node is solved every that many ticks).
    node_stride: Vec<usize>,
    /// Reference area at each vessel's outlet for the reflection condition: the initial state [m²].
    a_ref_out: Vec<f64>,
}

/// Characteristic traced back to its foot at an end of vessel grid `g` in state (a, q).
///
/// Along dx/dt = λ the outgoing W = u ± 4c obeys dW/dt = S_W with (from the non-conservative
/// equations, β and A0 varying in x)
/// `S_W = −K_R u/A − (1/ρ)[β′(√A − √A0) − β(√A0)′] ± 2cλ β′/β`:
/// W at the end at t + Δt is W at the foot at t (linear interpolation) plus Δt·S_W at the end
/// point at t. A tapered vessel at rest stays exactly at rest: the interpolation error of the
/// rest state's W (O(Δx²)) is subtracted. Second order in Δx and Δt with tapering; the taper
/// term of S_W was missing before, which made outlets of tapered vessels first order.
fn outgoing_characteristic(
    g: &VesselGrid,
    a: &[f64],
    q: &[f64],
    outlet_end: bool,
    dt: f64,
    rho: f64,
) -> f64 {
    let p = &g.profile;
    let n = g.n;
    let (i0, i1) = if outlet_end { (n - 1, n - 2) } else { (0, 1) };
    let sign = if outlet_end { 1.0 } else { -1.0 };
    let w = |i: usize| {
        let ai = a[g.offset + i];
        let u = q[g.offset + i] / ai;
        u + sign * 4.0 * tube::wave_speed(ai, p.beta[i], rho)
    };
    let a_end = a[g.offset + i0];
    let u_end = q[g.offset + i0] / a_end;
    let c_end = tube::wave_speed(a_end, p.beta[i0], rho);
    // speed of the outgoing characteristic towards the end
    let lambda = c_end + sign * u_end;
    let theta = (lambda * dt / p.dx).clamp(0.0, 1.0);
    let wf = (1.0 - theta) * w(i0) + theta * w(i1);
    let (b, db, sa0, dsa0) = (p.beta[i0], p.dbeta[i0], p.sqrt_a0[i0], p.dsqrt_a0[i0]);
    // taper part of S_W at a state (√A, c, signed speed u ± c)
    let taper = |sa: f64, c: f64, speed: f64| {
        -(db * (sa - sa0) - b * dsa0) / rho + sign * 2.0 * c * speed * db / b
    };
    let s_w = taper(a_end.sqrt(), c_end, u_end + sign * c_end) - g.kr * u_end / a_end;
    // the same at the rest state (u = 0, c = c_ref, √A = 2ρc_ref²/β) and its interpolation error
    let (cr0, cr1) = (g.c_ref[i0], g.c_ref[i1]);
    let theta_rest = (cr0 * dt / p.dx).clamp(0.0, 1.0);
    let s_rest = taper(2.0 * rho * cr0 * cr0 / b, cr0, sign * cr0);
    let rest_error = sign * 4.0 * theta_rest * (cr0 - cr1) - dt * s_rest;
    wf + dt * s_w + rest_error
}

impl Solver {
    /// Discretises `net` with `opts`.
    pub fn new(net: &Network, opts: &SolverOptions) -> Result<Self, OptionsError> {
        opts.validate()?;
        let rho = net.blood.density;
        let mut grids = Vec::with_capacity(net.vessels.len());
        let mut offset = 0;
        for v in &net.vessels {
            let from_dx = opts
                .dx
                .map(|dx| ((v.length / dx).ceil() as usize + 1).max(3));
            let n = opts
                .points
                .or(from_dx)
                .or(v.points)
                .unwrap_or(DEFAULT_POINTS);
            let profile = VesselProfile::sample(v, n);
            let kr = 2.0 * std::f64::consts::PI * (v.profile + 2.0) * net.blood.viscosity / rho;
            let p0 = net.initial_pressure.unwrap_or(v.external_pressure) - v.external_pressure;
            let c_ref = (0..n)
                .map(|i| {
                    let (a0, b) = (profile.a0[i], profile.beta[i]);
                    tube::wave_speed(tube::area_at_pressure(p0, a0, b).unwrap_or(a0), b, rho)
                })
                .collect();
            let coef = FluxCoefficients::new(
                &profile.beta,
                &profile.dbeta,
                &profile.sqrt_a0,
                &profile.dsqrt_a0,
                rho,
            );
            let coef_mid = FluxCoefficients::new(
                &profile.beta_mid,
                &profile.dbeta_mid,
                &profile.sqrt_a0_mid,
                &profile.dsqrt_a0_mid,
                rho,
            );
            grids.push(VesselGrid {
                c_ref,
                coef,
                coef_mid,
                offset,
                n,
                profile,
                kr,
                p_ext: v.external_pressure,
            });
            offset += n;
        }
        let max_n = grids.iter().map(|g| g.n).max().unwrap_or(3);
        let a_ref_out = grids
            .iter()
            .map(|g| {
                let (a0, b) = (g.profile.a0[g.n - 1], g.profile.beta[g.n - 1]);
                tube::area_at_pressure(net.initial_pressure.unwrap_or(g.p_ext) - g.p_ext, a0, b)
                    .unwrap_or(a0)
            })
            .collect();
        let mut solver = Solver {
            scheme: scheme::build(opts.scheme, max_n),
            implicit: None,
            kind: opts.scheme,
            cfl: opts.cfl,
            a_old: vec![0.0; offset],
            q_old: vec![0.0; offset],
            external: vec![None; net.links.len()],
            inlet_override: None,
            junction_out: [(0.0, 0.0); MAX_JUNCTION_VESSELS],
            stepping: TimeStepping::default(),
            p_im_override: vec![None; net.vessels.len()],
            stride: vec![1; net.vessels.len()],
            vessel_dt: vec![0.0; net.vessels.len()],
            node_stride: vec![1; net.nodes.len()],
            a_ref_out,
            grids,
        };
        if opts.scheme == SchemeKind::Box {
            let rest = solver.initial_state(net);
            let settings = BoxSettings {
                dt: opts.dt.unwrap_or(implicit::DEFAULT_DT),
                theta: opts.theta.unwrap_or(implicit::DEFAULT_THETA),
                tolerance: implicit::DEFAULT_TOLERANCE,
            };
            solver.implicit = Some(Box::new(BoxScheme::new(
                net,
                &solver.grids,
                &rest,
                settings,
            )));
        }
        Ok(solver)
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
        self.a_old.len()
    }

    /// The initial state: at rest (Q = 0) at the network's initial pressure (or each vessel's
    /// external pressure); Windkessel capacitors charged to the same pressure.
    pub fn initial_state(&self, net: &Network) -> State {
        let mut a = vec![0.0; self.a_old.len()];
        let mut pc = vec![0.0; net.vessels.len()];
        for (k, g) in self.grids.iter().enumerate() {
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
            .map(|(k, v)| match (&v.outlet, self.p_im_override[k]) {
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

    /// Stable step of vessel `v` alone at the configured CFL [s]: CFL · Δx / max(|u| + c).
    pub fn vessel_stable_dt(&self, net: &Network, st: &State, v: VesselId) -> f64 {
        let g = &self.grids[v.index()];
        let inv_2rho = 0.5 / net.blood.density;
        let a = &st.a[g.offset..g.offset + g.n];
        let q = &st.q[g.offset..g.offset + g.n];
        let beta = &g.profile.beta[..g.n];
        let mut smax: f64 = 0.0;
        for ((&a, &q), &b) in a.iter().zip(q).zip(beta) {
            let s = (q / a).abs() + (b * a.sqrt() * inv_2rho).sqrt();
            // not f64::max: NaN (a broken state) propagates as a zero step, caught by the step
            smax = if s > smax || s.is_nan() { s } else { smax };
        }
        self.cfl * g.profile.dx / smax
    }

    /// The step for [`Solver::step`] at the configured CFL [s]. [`TimeStepping::Global`]: the
    /// smallest vessel's stable step (the largest stable global step).
    /// [`TimeStepping::Local`]: the largest vessel's stable step, so that the coarsest vessel
    /// takes one step per call and the others 2^k sub-steps. The box scheme: its configured Δt
    /// (`SolverOptions::dt`), which any step may exceed.
    pub fn stable_dt(&self, net: &Network, st: &State) -> f64 {
        if let Some(b) = &self.implicit {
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
        if self.implicit.is_some() {
            return vec![1; self.grids.len()];
        }
        let ticks = self.plan(net, st, dt);
        self.stride.iter().map(|s| ticks / s).collect()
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
    /// only: the box scheme has no outgoing characteristic (its coupled heart inlet is refused).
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

    fn end_of(&self, net: &Network, st: &State, v: VesselId, outlet_end: bool, dt: f64) -> End {
        let g = &self.grids[v.index()];
        let i = if outlet_end { g.n - 1 } else { 0 };
        End {
            w: outgoing_characteristic(
                g,
                &self.a_old,
                &self.q_old,
                outlet_end,
                dt,
                net.blood.density,
            ),
            sign: if outlet_end { 1.0 } else { -1.0 },
            a0: g.profile.a0[i],
            beta: g.profile.beta[i],
            p_ext: g.p_ext,
            a_guess: st.a[g.offset + i],
        }
    }

    fn set_end(&self, st: &mut State, v: VesselId, outlet_end: bool, a: f64, u: f64) {
        let g = &self.grids[v.index()];
        let k = g.offset + if outlet_end { g.n - 1 } else { 0 };
        st.a[k] = a;
        st.q[k] = a * u;
    }

    /// Advances `st` by `dt` [s].
    ///
    /// With [`TimeStepping::Local`] (the default) every vessel takes 2^k equal sub-steps of at
    /// most its own stable step (see the module header); with [`TimeStepping::Global`] every
    /// vessel takes the one step `dt`, which must then be at most [`Solver::stable_dt`]. Either
    /// way the whole network ends at `st.t + dt`.
    pub fn step(&mut self, net: &Network, st: &mut State, dt: f64) -> Result<StepStats, StepError> {
        if self.implicit.is_some() {
            return self.step_implicit(net, st, dt);
        }
        let ticks = self.plan(net, st, dt);
        self.run_ticks(net, st, dt, ticks)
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
        if let Some(b) = &self.implicit {
            // equal steps of at most Δt up to `max_dt`
            let n = (max_dt / b.dt() - 1e-9).ceil().max(1.0);
            let dt = if n.is_finite() { max_dt / n } else { b.dt() };
            return self.step_implicit(net, st, dt);
        }
        if self.stepping == TimeStepping::Global {
            let dt = self.stable_dt(net, st).min(max_dt);
            return self.step(net, st, dt);
        }
        for v in 0..self.grids.len() {
            self.vessel_dt[v] = self.vessel_stable_dt(net, st, VesselId(v as u32));
        }
        let dt = best_local_step(&self.grids, || self.vessel_dt.iter().copied()).min(max_dt);
        let ticks = self.plan_from_vessel_dt(net, dt);
        self.run_ticks(net, st, dt, ticks)
    }

    /// One step of the box scheme.
    fn step_implicit(
        &mut self,
        net: &Network,
        st: &mut State,
        dt: f64,
    ) -> Result<StepStats, StepError> {
        let inputs = StepInputs {
            grids: &self.grids,
            inlet_override: self.inlet_override,
            external: &self.external,
            p_im_override: &self.p_im_override,
            a_ref_out: &self.a_ref_out,
        };
        let b = self.implicit.as_mut().expect("box scheme");
        b.step(net, &inputs, st, dt)
    }

    /// Runs the `ticks` ticks of a planned step of `dt` [s].
    fn run_ticks(
        &mut self,
        net: &Network,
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
            for (v, g) in self.grids.iter().enumerate() {
                let stride = self.stride[v];
                if k % stride != 0 {
                    continue;
                }
                let r = g.offset..g.offset + g.n;
                self.a_old[r.clone()].copy_from_slice(&st.a[r.clone()]);
                self.q_old[r.clone()].copy_from_slice(&st.q[r.clone()]);
                let dtv = stride as f64 * h;
                let scheme = self.scheme.as_mut().expect("explicit scheme");
                scheme.advance_interior(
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
                    self.solve_node(net, st, n, k1, h, t1, &mut stats)?;
                }
            }
        }
        st.t = t0 + dt;
        Ok(stats)
    }

    /// Sub-steps of the coming step of `dt` [s]: fills each vessel's stride (its step in ticks)
    /// and each node's (the smallest stride of its vessels); returns the number of ticks.
    fn plan(&mut self, net: &Network, st: &State, dt: f64) -> usize {
        if self.stepping == TimeStepping::Global {
            self.stride.fill(1);
            self.node_stride.fill(1);
            return 1;
        }
        for v in 0..self.grids.len() {
            self.vessel_dt[v] = self.vessel_stable_dt(net, st, VesselId(v as u32));
        }
        self.plan_from_vessel_dt(net, dt)
    }

    /// [`Solver::plan`] from the stable steps already in `vessel_dt` (local stepping).
    fn plan_from_vessel_dt(&mut self, net: &Network, dt: f64) -> usize {
        // sub-steps per vessel: the smallest power of two with dt / m ≤ its stable step
        for v in 0..self.grids.len() {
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

    /// Time [s] from the start of vessel `v`'s current step to tick `k1` (≥ 1) of ticks `h` [s]:
    /// how far its outgoing characteristics are traced back at a node solved at tick `k1`.
    fn trace_dt(&self, v: VesselId, k1: usize, h: f64) -> f64 {
        ((k1 - 1) % self.stride[v.index()] + 1) as f64 * h
    }

    /// Solves node `n` at tick `k1` (time `t1`): inlet, outlet, junction or link. A vessel whose
    /// step ends later contributes its characteristic traced from the start of its step; the
    /// end values written for it are overwritten by the solve at the end of its step.
    #[allow(clippy::too_many_arguments)]
    fn solve_node(
        &self,
        net: &Network,
        st: &mut State,
        n: usize,
        k1: usize,
        h: f64,
        t1: f64,
        stats: &mut StepStats,
    ) -> Result<(), StepError> {
        let rho = net.blood.density;
        let node = &net.nodes[n];
        match node.kind {
            NodeKind::Inlet => {
                let v = net.inlet_vessel;
                self.apply_inlet(net, st, self.trace_dt(v, k1, h), t1)?
            }
            NodeKind::Terminal => {
                let v = node.incoming[0];
                self.apply_outlet(net, st, v, self.trace_dt(v, k1, h), t1)?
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
                    ends[m] = self.end_of(net, st, v, true, self.trace_dt(v, k1, h));
                    m += 1;
                }
                for &v in &node.outgoing {
                    ends[m] = self.end_of(net, st, v, false, self.trace_dt(v, k1, h));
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
                    self.set_end(st, v, outlet_end, out[k].0, out[k].1);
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
                let dt = self.trace_dt(node.incoming[0], k1, h);
                let up = self.end_of(net, st, node.incoming[0], true, dt);
                let down = self.end_of(net, st, node.outgoing[0], false, dt);
                let model: &dyn PressureDrop = match &self.external[li] {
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
                self.set_end(st, node.incoming[0], true, out[0].0, out[0].1);
                self.set_end(st, node.outgoing[0], false, out[1].0, out[1].1);
                st.link_q[li] = out[0].0 * out[0].1;
                merge(stats, &js);
            }
        }
        Ok(())
    }

    fn apply_inlet(
        &self,
        net: &Network,
        st: &mut State,
        dt: f64,
        t1: f64,
    ) -> Result<(), StepError> {
        let rho = net.blood.density;
        let v = net.inlet_vessel;
        let e = self.end_of(net, st, v, false, dt);
        let fail = || StepError::Boundary {
            vessel: net.vessels[v.index()].name.clone(),
            what: "inlet",
            t: t1,
        };
        let value = self.inlet_override.unwrap_or_else(|| net.inlet.value(t1));
        let (a, u) = match value {
            InletValue::Flow(qin) => {
                let a = area_for_flow(qin, e.w, 1.0, e.beta, rho, e.a_guess).ok_or_else(fail)?;
                (a, qin / a)
            }
            InletValue::Pressure(p) => {
                let a = tube::area_at_pressure(p - e.p_ext, e.a0, e.beta).ok_or_else(fail)?;
                (a, e.w + 4.0 * tube::wave_speed(a, e.beta, rho))
            }
        };
        self.set_end(st, v, false, a, u);
        Ok(())
    }

    fn apply_outlet(
        &self,
        net: &Network,
        st: &mut State,
        v: VesselId,
        dt: f64,
        t1: f64,
    ) -> Result<(), StepError> {
        let rho = net.blood.density;
        let e = self.end_of(net, st, v, true, dt);
        let name = || net.vessels[v.index()].name.clone();
        let outlet = net.vessels[v.index()]
            .outlet
            .as_ref()
            .expect("validated: terminal vessels have an outlet");
        let (a, u) = match *outlet {
            Outlet::Coronary(ref k) => {
                // Crank–Nicolson for the two capacitors, affine in the new inflow Q:
                // P1(n+1) = α + γ Q, so p − (R_a + γ) Q = α
                let g = &self.grids[v.index()];
                let q_old = self.q_old[g.offset + g.n - 1];
                let x = [st.pc[v.index()], st.pc2[v.index()]];
                let p_im = self.p_im_override[v.index()].unwrap_or_else(|| k.p_im(t1));
                let (alpha, gamma) = k.step_affine_dpim(x, q_old, dt, p_im - st.p_im[v.index()]);
                st.p_im[v.index()] = p_im;
                let (a, u) = outlet_resistance(
                    e.w,
                    e.a0,
                    e.beta,
                    rho,
                    e.p_ext,
                    alpha[0],
                    k.ra + gamma[0],
                    e.a_guess,
                )
                .ok_or_else(|| StepError::Boundary {
                    vessel: name(),
                    what: "coronary",
                    t: t1,
                })?;
                let q = a * u;
                st.pc[v.index()] = alpha[0] + gamma[0] * q;
                st.pc2[v.index()] = alpha[1] + gamma[1] * q;
                (a, u)
            }
            Outlet::Reflection { rt } => {
                // reference: the initial state at rest (u = 0)
                let c0 = tube::wave_speed(self.a_ref_out[v.index()], e.beta, rho);
                let w2 = -4.0 * c0 - rt * (e.w - 4.0 * c0);
                tube::from_characteristics(e.w, w2, e.beta, rho).ok_or_else(|| {
                    StepError::Boundary {
                        vessel: name(),
                        what: "reflection",
                        t: t1,
                    }
                })?
            }
            Outlet::Resistance { r, p_out } => outlet_resistance(
                e.w, e.a0, e.beta, rho, e.p_ext, p_out, r, e.a_guess,
            )
            .ok_or_else(|| StepError::Boundary {
                vessel: name(),
                what: "resistance",
                t: t1,
            })?,
            Outlet::Windkessel3 { r1, r2, c, p_v } => {
                // Crank–Nicolson for C dPc/dt = Q − (Pc − Pv)/R2, solved together with the
                // characteristic: Pc(n+1) = α + γ Q(n+1), so p − (R1 + γ) Q = α.
                let pc = st.pc[v.index()];
                let g = &self.grids[v.index()];
                let q_old = self.q_old[g.offset + g.n - 1];
                let k = dt / (2.0 * c * r2);
                let alpha = (pc * (1.0 - k) + dt / (2.0 * c) * q_old + 2.0 * k * p_v) / (1.0 + k);
                let gamma = dt / (2.0 * c) / (1.0 + k);
                let (a, u) = outlet_resistance(
                    e.w,
                    e.a0,
                    e.beta,
                    rho,
                    e.p_ext,
                    alpha,
                    r1 + gamma,
                    e.a_guess,
                )
                .ok_or_else(|| StepError::Boundary {
                    vessel: name(),
                    what: "windkessel",
                    t: t1,
                })?;
                st.pc[v.index()] = alpha + gamma * a * u;
                (a, u)
            }
        };
        self.set_end(st, v, true, a, u);
        Ok(())
    }

    /// Value of a probe in state `st`.
    pub fn probe(&self, net: &Network, st: &State, p: &Probe) -> f64 {
        let g = &self.grids[p.vessel.index()];
        let i = match p.site {
            Site::Inlet => 0,
            Site::Mid => (g.n - 1) / 2,
            Site::Outlet => g.n - 1,
        };
        let a = st.a[g.offset + i];
        let q = st.q[g.offset + i];
        match p.quantity {
            Quantity::A => a,
            Quantity::Q => q,
            Quantity::U => q / a,
            Quantity::P => {
                let _ = net;
                g.p_ext + tube::transmural_pressure(a, g.profile.a0[i], g.profile.beta[i])
            }
        }
    }

    /// Pressure [Pa] at point `i` of vessel `v`.
    pub fn pressure_at(&self, st: &State, v: VesselId, i: usize) -> f64 {
        let g = &self.grids[v.index()];
        g.p_ext + tube::transmural_pressure(st.a[g.offset + i], g.profile.a0[i], g.profile.beta[i])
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

/// The step for local time stepping from the vessels' stable steps (`per_vessel` yields them in
/// vessel order, and can be called twice). The cost of a step dt is Σ n_v m_v(dt) / dt point
/// updates per simulated second, m_v the power-of-two sub-steps of vessel v; it is smallest for
/// some dt in (dt_max/2, dt_max] (halving dt never lowers it). The cheapest of `CANDIDATES`
/// steps geometrically spaced there is within 2^(1/CANDIDATES) of the optimum.
fn best_local_step<I: Iterator<Item = f64>>(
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
fn substeps_for(dt: f64, dt_stable: f64) -> usize {
    let ratio = dt / dt_stable;
    if ratio <= 1.0 {
        1
    } else {
        (ratio.ceil() as usize).next_power_of_two()
    }
}

fn merge(stats: &mut StepStats, js: &JunctionStats) {
    stats.max_junction_iterations = stats.max_junction_iterations.max(js.iterations);
    stats.max_junction_residual = stats.max_junction_residual.max(js.residual);
}

/// How to run cycles.
#[derive(Debug, Clone, PartialEq)]
pub struct RunConfig {
    /// At most this many cardiac cycles.
    pub max_cycles: usize,
    /// Stop once the largest change of mid-vessel pressure between consecutive cycles, over all
    /// vessels and sample times, is below this [Pa]; `None`: run all `max_cycles`.
    pub tolerance: Option<f64>,
    /// Samples per cycle for probes and the convergence check (≥ 2).
    pub samples_per_cycle: usize,
    /// Probes recorded over the last cycle.
    pub probes: Vec<Probe>,
}

/// Result of [`Simulation::run`].
#[derive(Debug, Clone, PartialEq)]
pub struct RunReport {
    /// Cycles run.
    pub cycles_run: usize,
    /// Whether the tolerance was met.
    pub converged: bool,
    /// Largest mid-vessel pressure change versus the previous cycle [Pa], per cycle from the second.
    pub cycle_change: Vec<f64>,
    /// Sample times of the last cycle [s].
    pub times: Vec<f64>,
    /// Probe samples of the last cycle, one vector per probe (same order as the config).
    pub samples: Vec<Vec<f64>>,
    /// Time steps taken.
    pub steps: u64,
    /// Largest junction Newton iteration count seen.
    pub max_junction_iterations: u32,
    /// Largest relative junction mass imbalance seen.
    pub max_junction_mass_error: f64,
}

/// Network, solver and state together: the simple path.
#[derive(Debug)]
pub struct Simulation {
    /// The network.
    pub network: Network,
    /// The solver.
    pub solver: Solver,
    /// The current state.
    pub state: State,
}

impl Simulation {
    /// Discretises `network` and sets the initial state.
    pub fn new(network: Network, opts: &SolverOptions) -> Result<Self, OptionsError> {
        let solver = Solver::new(&network, opts)?;
        let state = solver.initial_state(&network);
        Ok(Simulation {
            network,
            solver,
            state,
        })
    }

    /// Cardiac period [s] (from the inlet).
    pub fn period(&self) -> f64 {
        match &self.network.inlet {
            Inlet::FlowFile { .. } => unreachable!("validated networks have resolved inlets"),
            i => i.period(),
        }
    }

    /// Advances to time `t_end` [s] with CFL-limited steps, landing on it exactly.
    pub fn advance_to(&mut self, t_end: f64, acc: &mut StepStats) -> Result<u64, StepError> {
        let mut steps = 0;
        while self.state.t < t_end - 1e-12 {
            let max_dt = t_end - self.state.t;
            let s = self
                .solver
                .step_stable(&self.network, &mut self.state, max_dt)?;
            acc.fold(&s);
            steps += 1;
        }
        Ok(steps)
    }

    /// Runs cycles; `on_cycle(cycle, change)` is called after each.
    pub fn run(
        &mut self,
        cfg: &RunConfig,
        mut on_cycle: impl FnMut(usize, Option<f64>),
    ) -> Result<RunReport, StepError> {
        let period = self.period();
        let s = cfg.samples_per_cycle.max(2);
        let nv = self.network.vessels.len();
        let mids: Vec<Probe> = (0..nv)
            .map(|k| Probe {
                vessel: VesselId(k as u32),
                site: Site::Mid,
                quantity: Quantity::P,
            })
            .collect();
        let mut prev = vec![f64::NAN; s * nv];
        let mut cur = vec![0.0; s * nv];
        let mut samples = vec![vec![0.0; s]; cfg.probes.len()];
        let mut times = vec![0.0; s];
        let mut report = RunReport {
            cycles_run: 0,
            converged: false,
            cycle_change: Vec::new(),
            times: Vec::new(),
            samples: Vec::new(),
            steps: 0,
            max_junction_iterations: 0,
            max_junction_mass_error: 0.0,
        };
        let mut acc = StepStats::default();
        for cycle in 0..cfg.max_cycles {
            let t0 = self.state.t;
            for k in 0..s {
                let tk = t0 + period * (k + 1) as f64 / s as f64;
                report.steps += self.advance_to(tk, &mut acc)?;
                times[k] = self.state.t;
                for (j, p) in mids.iter().enumerate() {
                    cur[k * nv + j] = self.solver.probe(&self.network, &self.state, p);
                }
                for (j, p) in cfg.probes.iter().enumerate() {
                    samples[j][k] = self.solver.probe(&self.network, &self.state, p);
                }
            }
            report.cycles_run = cycle + 1;
            let change = (cycle > 0).then(|| {
                cur.iter()
                    .zip(&prev)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max)
            });
            if let Some(c) = change {
                report.cycle_change.push(c);
            }
            on_cycle(cycle + 1, change);
            std::mem::swap(&mut prev, &mut cur);
            if let (Some(tol), Some(c)) = (cfg.tolerance, change) {
                if c < tol {
                    report.converged = true;
                    break;
                }
            }
        }
        report.times = times;
        report.samples = samples;
        report.max_junction_iterations = acc.max_junction_iterations;
        report.max_junction_mass_error = acc.max_junction_mass_error;
        Ok(report)
    }
}
