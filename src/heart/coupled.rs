//! The heart as the 1D arterial network's inlet: each 1D time step, the ventricle and aortic
//! valve are stepped against the aortic root that the 1D inlet presents, and the aortic-valve
//! flow is imposed on the network (`hemocosim net1d --inlet heart`).
//!
//! # The aortic load seen from the 1D inlet
//! At the inlet (x = 0) the 1D solver knows one characteristic at the new time level: the
//! outgoing W₂ = u − 4c, traced back to its foot from the state at tⁿ (the solver's stage 3:
//! linear interpolation between points 0 and 1 of W relative to the reference wave speed, plus
//! the friction term −Δt·K_R·u/A). [`Solver::end_characteristic`] repeats that trace from the same
//! state, so the relation between inlet flow and inlet pressure that the 1D step will realise
//! is known before the step: for a flow Q the area A solves A·(W₂ + 4c(A)) = Q (the solver's
//! `area_for_flow`), and p(Q) = p_ext + β(√A − √A₀) (the tube law). Along W₂ = const,
//! dQ/A − (Q/A²)dA − 4c′(A)dA = 0 with c′ = c/(4A), so dA/dQ = 1/(u + c) and
//!
//! z = dp/dQ = β/(2√A)/(u + c) = ρc²/(A(u + c))   (→ ρc/A, the characteristic impedance, at u = 0),
//!
//! and the load linearised about a flow Q* is P_ao = p0 + z·Q with p0 = p(Q*) − z·Q*
//! ([`LinearLoad`]).
//!
//! # One coupled step (t → t + Δt)
//! 1. W₂ at t + Δt from the 1D state at t ([`Solver::end_characteristic`]);
//! 2. linearise p(Q) about Q* = the current aortic flow; the heart steps against that load
//!    (from a copy of its state) and returns Q_av and P_ao = p0 + z·Q_av;
//! 3. evaluate the exact p(Q_av); the interface gap is P_ao − p(Q_av). Above
//!    `tolerance_pa`, linearise again about Q_av and repeat 2 from the saved heart state: this
//!    is Newton's method on the interface equation P_heart(Q) = p_1D(Q) (the heart's own step
//!    is exact for a linear load), so it converges quadratically; at most `max_iterations`
//!    passes (1 = the explicit splitting);
//! 4. commit the heart state, impose Q_av on the 1D inlet ([`Solver::set_inlet_override`]) and
//!    step the network; the pressure the 1D solver then has at its inlet is compared with the
//!    heart's P_ao ([`InletStep::gap_pa`]).
//!
//! The iterations re-solve only the heart and one scalar equation, never the network, so an
//! iterated step costs one network step. No allocation per step.
//!
//! # The box scheme
//! The implicit box scheme has no outgoing characteristic. The network is stepped with a trial
//! inlet flow instead, and the network answers with its inlet pressure and, from the root
//! relation of its tree elimination, dA/dQ and so z = dp/dQ ([`Solver::inlet_area_slope`]).
//! The heart steps against that linear load; the network is stepped again from the same start
//! ([`Solver::set_history`] restores the scheme's predictor and time weight) with the heart's flow,
//! until the heart's and the network's inlet pressures agree within `tolerance_pa`. A step
//! then costs one network step more than its heart solves (measured: 2 solves).
//!
//! # Beats
//! [`run_heart_driven`] runs beats of the heart's period on a [`Simulation`] with CFL-limited
//! steps (equal steps inside each sampling interval, so the heart's variable-step BDF2 sees
//! smooth step ratios), samples probes over the last beat, and collects per beat the heart's
//! indices (the same [`BeatIndices`] as the standalone heart, with the aortic pressure taken
//! from the 1D inlet) and the 1D inlet volume ∫Q dt, until systolic and diastolic aortic
//! pressure change by less than a tolerance between beats.

mod box_scheme;

use super::params::{HeartParams, ParamError};
use super::run::{BeatIndices, HeartSummary, RunFacts};
use super::solver::{HeartSolver, HeartState, HeartStep, LinearLoad, StepError};
use crate::network1d::boundary::{area_for_flow, InletValue, Outlet};
use crate::network1d::implicit::BoxHistory;
use crate::network1d::{tube, Network, Simulation, Solver, State, VesselId};
use crate::network1d::{Probe, SchemeKind, StepError as NetStepError, StepStats};
use crate::units::ML_M3;
use serde::{Deserialize, Serialize};

/// Settings of the heart–1D inlet coupling (TOML: the `[inlet]` table of a heart file).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CouplingParams {
    /// Largest number of heart solves per 1D step, ≥ 1; 1 is the explicit splitting (one
    /// linearisation about the previous flow). Default 6.
    pub max_iterations: u32,
    /// Interface tolerance on |P_heart − p_1D| at the inlet [Pa], > 0. Default 1e-6 Pa.
    pub tolerance_pa: f64,
    /// Initial left-ventricular volume [m³], > 0. Default 120 mL (the standalone heart's).
    pub initial_volume: f64,
    /// What drives the intramyocardial pressure P_im of the network's coronary (Kim 2010)
    /// outlets. Default `left-ventricle`.
    pub intramyocardial: Intramyocardial,
}

/// The source of the coronary beds' intramyocardial pressure in a heart-driven run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Intramyocardial {
    /// The outlets' own P_im(t) tables (timed by the network's inlet, not by the heart).
    Tables,
    /// The heart's LV pressure, each step (Kim et al. 2010: P_im = P_LV for the left coronary
    /// beds): every coronary outlet gets P_im = k·P_LV(t) with k = the peak of its own P_im table
    /// over the largest such peak in the network — 1 for the left beds, and for a right
    /// coronary whose table follows the right ventricle (25 against 120 mmHg in
    /// `arterial61-coronary-kim`) the same ratio of the LV pressure. A network without coronary
    /// outlets is unaffected.
    #[default]
    LeftVentricle,
}

impl Default for CouplingParams {
    fn default() -> Self {
        CouplingParams {
            max_iterations: 6,
            tolerance_pa: 1e-6,
            initial_volume: 120.0 * ML_M3,
            intramyocardial: Intramyocardial::LeftVentricle,
        }
    }
}

impl CouplingParams {
    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), ParamError> {
        let bad = |field: &str, value: f64, constraint| ParamError {
            field: field.into(),
            value,
            constraint,
        };
        if self.max_iterations < 1 {
            return Err(bad(
                "inlet.max_iterations",
                self.max_iterations as f64,
                ">= 1",
            ));
        }
        if !(self.tolerance_pa.is_finite() && self.tolerance_pa > 0.0) {
            return Err(bad(
                "inlet.tolerance_pa",
                self.tolerance_pa,
                "finite and > 0",
            ));
        }
        if !(self.initial_volume.is_finite() && self.initial_volume > 0.0) {
            return Err(bad(
                "inlet.initial_volume",
                self.initial_volume,
                "finite and > 0",
            ));
        }
        Ok(())
    }
}

/// A heart file for `hemocosim net1d --inlet heart --heart FILE`: `[heart]` (as in the
/// `hemocosim heart` scenario) and `[inlet]`; every table and key is optional.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HeartInletFile {
    /// The heart.
    pub heart: HeartParams,
    /// The coupling.
    pub inlet: CouplingParams,
}

impl HeartInletFile {
    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), ParamError> {
        self.heart.validate()?;
        self.inlet.validate()
    }

    /// Reads and validates the heart file at `path`.
    pub fn load(path: &std::path::Path) -> Result<Self, HeartFileError> {
        let text = std::fs::read_to_string(path).map_err(|source| HeartFileError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let file: HeartInletFile = toml::from_str(&text).map_err(|e| HeartFileError::Toml {
            path: path.to_path_buf(),
            detail: e.message().to_string(),
        })?;
        file.validate().map_err(|source| HeartFileError::Param {
            path: path.to_path_buf(),
            source,
        })?;
        Ok(file)
    }
}

/// Why a heart file could not be used.
#[derive(Debug, thiserror::Error)]
pub enum HeartFileError {
    /// The file could not be read.
    #[error("cannot read the heart file {}: {source}", path.display())]
    Io {
        /// The file.
        path: std::path::PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// TOML syntax, an unknown key or a value of the wrong type.
    #[error("{}: {detail}", path.display())]
    Toml {
        /// The file.
        path: std::path::PathBuf,
        /// The parser's message.
        detail: String,
    },
    /// A parameter is out of range.
    #[error("heart file {}: {source}", path.display())]
    Param {
        /// The file.
        path: std::path::PathBuf,
        /// The parameter at fault.
        source: ParamError,
    },
}

/// Why a coupled step failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CoupledError {
    /// Invalid parameters.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// The heart's step failed.
    #[error(transparent)]
    Heart(#[from] StepError),
    /// The network's step failed.
    #[error(transparent)]
    Network(#[from] NetStepError),
    /// The inlet characteristic admits no area for the heart's flow.
    #[error("heart inlet at t = {t} s: no inlet area carries the aortic flow {q_ml_s} mL/s on the outgoing characteristic")]
    NoInletArea {
        /// Time [s] of the new level.
        t: f64,
        /// The flow [mL/s].
        q_ml_s: f64,
    },
}

/// The 1D inlet's pressure–flow relation at the new level for a known W₂.
#[derive(Debug, Clone, Copy)]
struct InletRelation {
    w2: f64,
    a0: f64,
    beta: f64,
    p_ext: f64,
    rho: f64,
    a_guess: f64,
}

impl InletRelation {
    /// (p(Q) [Pa], z = dp/dQ [Pa·s/m³]) for the flow `q`.
    fn eval(&self, q: f64) -> Option<(f64, f64)> {
        let a = area_for_flow(q, self.w2, 1.0, self.beta, self.rho, self.a_guess)?;
        let c = tube::wave_speed(a, self.beta, self.rho);
        let u = q / a;
        let p = self.p_ext + tube::transmural_pressure(a, self.a0, self.beta);
        Some((p, self.rho * c * c / (a * (u + c))))
    }
}

/// What one coupled step did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InletStep {
    /// The heart's step (aortic flow and pressure, LV pressure, ...).
    pub heart: HeartStep,
    /// The 1D inlet pressure after the network step [Pa].
    pub p_inlet: f64,
    /// The 1D inlet flow after the network step [m³/s].
    pub q_inlet: f64,
    /// Interface gap P_ao(heart) − p_inlet(1D) after the step [Pa].
    pub gap_pa: f64,
    /// Heart solves done (1 … `max_iterations`).
    pub iterations: u32,
    /// The network step's statistics.
    pub stats: StepStats,
}

/// The heart as the 1D inlet steps it: trial steps from its committed state against a linear
/// aortic load (one per interface iteration), then a commit of the last trial once the network
/// has taken the step. [`HeartInlet`] holds a local heart; a heart on the bus
/// (`cosim::heart`) answers the same calls with messages, so both give the same bits.
pub trait AorticHeart {
    /// Why a trial step failed.
    type Error: From<CoupledError>;

    /// Steps the heart by `dt` [s] to the 1D time `t1` [s] against `load`, from the committed
    /// state (never from an earlier trial); `iteration` counts the trials of this step from 0.
    fn trial(
        &mut self,
        t1: f64,
        dt: f64,
        load: LinearLoad,
        iteration: u32,
    ) -> Result<HeartStep, Self::Error>;

    /// Keeps the last trial as the committed state.
    fn commit(&mut self);

    /// Aortic-valve flow of the committed state [m³/s]: the first linearisation point of a
    /// step.
    fn committed_flow(&self) -> f64;
}

/// The heart–inlet coupling without the heart: settings and the coronary outlets driven by
/// the LV pressure. [`InletCoupling::step`] is one coupled step of any [`AorticHeart`].
#[derive(Debug, Clone)]
pub struct InletCoupling {
    params: CouplingParams,
    /// (coronary outlet vessel, k) of [`Intramyocardial::LeftVentricle`], found at the first
    /// step.
    p_im_scale: Option<Vec<(VesselId, f64)>>,
    /// Box scheme: the network's state and the scheme's history at the start of the step
    /// (scratch, kept between steps) and the LV pressure of the last committed step.
    start: Option<State>,
    history: BoxHistory,
    last_lv: Option<f64>,
}

/// The local heart of a [`HeartInlet`] during one step: its stepper, its committed state and
/// the last trial.
struct LocalHeart<'a> {
    solver: &'a HeartSolver,
    state: &'a mut HeartState,
    trial: HeartState,
}

impl AorticHeart for LocalHeart<'_> {
    type Error = CoupledError;

    fn trial(
        &mut self,
        _t1: f64,
        dt: f64,
        load: LinearLoad,
        _iteration: u32,
    ) -> Result<HeartStep, CoupledError> {
        let mut trial = *self.state;
        let out = self.solver.step(&mut trial, dt, load)?;
        self.trial = trial;
        Ok(out)
    }

    fn commit(&mut self) {
        *self.state = self.trial;
    }

    fn committed_flow(&self) -> f64 {
        self.state.aortic_flow
    }
}

/// The heart coupled to a 1D network's inlet: its stepper, its state and the coupling settings.
#[derive(Debug, Clone)]
pub struct HeartInlet {
    solver: HeartSolver,
    /// The heart's state (plain data).
    pub state: HeartState,
    coupling: InletCoupling,
}

/// The coronary outlets of `net` and their P_im scale k (see [`Intramyocardial::LeftVentricle`]).
pub fn intramyocardial_scales(net: &Network) -> Vec<(VesselId, f64)> {
    let peaks: Vec<(VesselId, f64)> = net
        .vessels
        .iter()
        .enumerate()
        .filter_map(|(i, v)| match &v.outlet {
            Some(Outlet::Coronary(c)) => {
                let peak = c
                    .p_im
                    .as_ref()
                    .map_or(0.0, |w| w.v.iter().fold(0.0f64, |m, x| m.max(*x)));
                Some((VesselId(i as u32), peak))
            }
            _ => None,
        })
        .collect();
    let top = peaks.iter().fold(0.0f64, |m, p| m.max(p.1));
    peaks
        .into_iter()
        .map(|(v, p)| (v, if top > 0.0 { p / top } else { 1.0 }))
        .collect()
}

impl HeartInlet {
    /// Validates the parameters; the heart starts at rest with `coupling.initial_volume`.
    pub fn new(heart: HeartParams, coupling: CouplingParams) -> Result<Self, ParamError> {
        let inlet = InletCoupling::new(coupling)?;
        let solver = HeartSolver::new(heart)?;
        Ok(HeartInlet {
            solver,
            state: HeartState::at_rest(coupling.initial_volume),
            coupling: inlet,
        })
    }

    /// The heart's stepper.
    pub fn heart(&self) -> &HeartSolver {
        &self.solver
    }

    /// The coupling settings.
    pub fn params(&self) -> &CouplingParams {
        &self.coupling.params
    }

    /// One coupled step of heart and network by `dt` [s] (stages in the module docs). On a
    /// heart error neither the heart nor `st` has changed.
    pub fn step(
        &mut self,
        net: &Network,
        solver: &mut Solver,
        st: &mut State,
        dt: f64,
    ) -> Result<InletStep, CoupledError> {
        let mut heart = LocalHeart {
            solver: &self.solver,
            trial: self.state,
            state: &mut self.state,
        };
        self.coupling.step(&mut heart, net, solver, st, dt)
    }
}

impl InletCoupling {
    /// Validates the settings.
    pub fn new(params: CouplingParams) -> Result<Self, ParamError> {
        params.validate()?;
        Ok(InletCoupling {
            params,
            p_im_scale: None,
            start: None,
            history: BoxHistory::default(),
            last_lv: None,
        })
    }

    /// The settings.
    pub fn params(&self) -> &CouplingParams {
        &self.params
    }

    /// One coupled step of `heart` and the network by `dt` [s] (stages in the module docs):
    /// trial steps of the heart until the interface closes, the network step with the heart's
    /// flow, then the heart's commit. On an error before the network step neither has changed.
    pub fn step<H: AorticHeart>(
        &mut self,
        heart: &mut H,
        net: &Network,
        solver: &mut Solver,
        st: &mut State,
        dt: f64,
    ) -> Result<InletStep, H::Error> {
        if solver.scheme() == SchemeKind::Box {
            return self.step_box(heart, net, solver, st, dt);
        }
        let v = net.inlet_vessel;
        let g = solver.grid(v);
        let rho = net.blood.density;
        let rel = InletRelation {
            w2: solver.end_characteristic(net, st, v, false, dt),
            a0: g.profile.a0[0],
            beta: g.profile.beta[0],
            p_ext: g.p_ext,
            rho,
            a_guess: st.a[g.offset],
        };
        let t1 = st.t + dt;
        let no_area = |q: f64| CoupledError::NoInletArea {
            t: t1,
            q_ml_s: q / ML_M3,
        };
        let mut q_lin = heart.committed_flow();
        let (mut p_lin, mut z) = rel.eval(q_lin).ok_or_else(|| no_area(q_lin))?;
        let mut iterations = 0;
        let out = loop {
            let load = LinearLoad {
                p0: p_lin - z * q_lin,
                z,
            };
            let out = heart.trial(t1, dt, load, iterations)?;
            iterations += 1;
            let q = out.aortic_flow;
            let (p, zq) = rel.eval(q).ok_or_else(|| no_area(q))?;
            if (out.aortic_pressure - p).abs() <= self.params.tolerance_pa
                || iterations >= self.params.max_iterations
            {
                break out;
            }
            (q_lin, p_lin, z) = (q, p, zq);
        };
        let stats = self.network_step(net, solver, st, dt, out.aortic_flow, Some(out.lv_pressure));
        let stats = stats.map_err(CoupledError::from)?;
        heart.commit();
        Ok(inlet_step(net, solver, st, out, iterations, stats))
    }

    /// The network's step with inlet flow `q`, and with [`Intramyocardial::LeftVentricle`] the
    /// coronary beds' P_im from the LV pressure `lv` (their own tables when `None`); both
    /// overrides are cleared after the step.
    fn network_step(
        &mut self,
        net: &Network,
        solver: &mut Solver,
        st: &mut State,
        dt: f64,
        q: f64,
        lv: Option<f64>,
    ) -> Result<StepStats, NetStepError> {
        solver.set_inlet_override(Some(InletValue::Flow(q)));
        let scales: &[(VesselId, f64)] =
            if self.params.intramyocardial == Intramyocardial::LeftVentricle {
                self.p_im_scale
                    .get_or_insert_with(|| intramyocardial_scales(net))
            } else {
                &[]
            };
        for &(v, k) in scales {
            solver.set_intramyocardial_pressure_of(v, lv.map(|p| k * p));
        }
        let stats = solver.step(net, st, dt);
        solver.set_inlet_override(None);
        for &(v, _) in scales {
            solver.set_intramyocardial_pressure_of(v, None);
        }
        stats
    }
}

/// What a coupled step did, read from the network's state after it.
fn inlet_step(
    net: &Network,
    solver: &Solver,
    st: &State,
    heart: HeartStep,
    iterations: u32,
    stats: StepStats,
) -> InletStep {
    let v = net.inlet_vessel;
    let p_inlet = solver.pressure_at(st, v, 0);
    InletStep {
        heart,
        p_inlet,
        q_inlet: st.q[solver.grid(v).offset],
        gap_pa: heart.aortic_pressure - p_inlet,
        iterations,
        stats,
    }
}

/// How to run a heart-driven network.
#[derive(Debug, Clone, PartialEq)]
pub struct HeartDrivenConfig {
    /// At most this many beats (≥ 1).
    pub max_beats: usize,
    /// Stop once systolic and diastolic aortic (1D inlet) pressure both change by less than
    /// this between consecutive beats [Pa]; `None`: run all `max_beats`.
    pub tolerance: Option<f64>,
    /// Probe samples per beat (≥ 2), equally spaced.
    pub samples_per_beat: usize,
    /// Probes recorded over the last beat.
    pub probes: Vec<Probe>,
}

/// Per-beat record of a heart-driven run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeartBeat {
    /// The heart's indices; pressures are those of the 1D inlet.
    pub indices: BeatIndices,
    /// 1D inlet volume ∫Q dt over the beat [m³] (rectangle rule on new-level values, the
    /// same rule as `indices.aortic_volume`).
    pub inlet_volume: f64,
    /// LV volume at the beat's start and end [m³].
    pub lv_volume_start_end: (f64, f64),
    /// Largest |P_heart − p_1D| at the inlet over the beat [Pa].
    pub max_gap_pa: f64,
    /// Most heart solves in one step of the beat.
    pub max_iterations: u32,
    /// Steps in the beat.
    pub steps: u64,
}

/// Result of [`run_heart_driven`].
#[derive(Debug, Clone, PartialEq)]
pub struct HeartDrivenReport {
    /// Every beat, in order.
    pub beats: Vec<HeartBeat>,
    /// Whether the tolerance was met.
    pub converged: bool,
    /// The heart summary of the last beat (the keys of `hemocosim heart`'s summary).
    pub summary: HeartSummary,
    /// Sample times of the last beat [s].
    pub times: Vec<f64>,
    /// Probe samples of the last beat, one vector per probe.
    pub samples: Vec<Vec<f64>>,
    /// Time steps taken in all.
    pub steps: u64,
    /// Largest junction Newton iteration count seen.
    pub max_junction_iterations: u32,
    /// Largest relative junction mass imbalance seen.
    pub max_junction_mass_error: f64,
}

/// Runs beats of the heart's period with the heart as the network's inlet (see the module
/// docs); `on_beat(beat, indices)` is called after each.
pub fn run_heart_driven(
    sim: &mut Simulation,
    heart: &mut HeartInlet,
    cfg: &HeartDrivenConfig,
    mut on_beat: impl FnMut(usize, &HeartBeat),
) -> Result<HeartDrivenReport, CoupledError> {
    let period = heart.heart().params().period;
    let s = cfg.samples_per_beat.max(2);
    let mut samples = vec![vec![0.0; s]; cfg.probes.len()];
    let mut times = vec![0.0; s];
    let mut beats: Vec<HeartBeat> = Vec::with_capacity(cfg.max_beats);
    let mut converged = false;
    let mut acc = StepStats::default();
    let mut steps_total = 0;
    let mut max_newton = 0;
    for beat in 0..cfg.max_beats.max(1) {
        let t0 = sim.state.t;
        let mut b = BeatIndices {
            p_sys: f64::MIN,
            p_dia: f64::MAX,
            p_mean: 0.0,
            aortic_volume: 0.0,
            mitral_volume: 0.0,
            p_lv: (f64::MAX, f64::MIN),
            v_lv: (f64::MAX, f64::MIN),
        };
        let mut rec = HeartBeat {
            indices: b,
            inlet_volume: 0.0,
            lv_volume_start_end: (heart.state.volume, heart.state.volume),
            max_gap_pa: 0.0,
            max_iterations: 0,
            steps: 0,
        };
        for k in 0..s {
            let tk = t0 + period * (k + 1) as f64 / s as f64;
            let span = tk - sim.state.t;
            // explicit schemes: the inlet vessel takes one sub-step per heart step, so that the
            // characteristic the heart is linearised on is the one the 1D step uses; the box
            // scheme: its own step
            let dt_net = sim.solver.stable_dt(&sim.network, &sim.state);
            let dt_cfl = if sim.solver.scheme() == SchemeKind::Box {
                dt_net
            } else {
                dt_net.min(sim.solver.vessel_stable_dt(
                    &sim.network,
                    &sim.state,
                    sim.network.inlet_vessel,
                ))
            };
            let n = (span / dt_cfl).ceil().max(1.0);
            let dt = span / n;
            for _ in 0..n as u64 {
                let r = heart.step(&sim.network, &mut sim.solver, &mut sim.state, dt)?;
                let h = &r.heart;
                b.p_sys = b.p_sys.max(r.p_inlet);
                b.p_dia = b.p_dia.min(r.p_inlet);
                b.p_mean += r.p_inlet * dt / period;
                b.aortic_volume += h.aortic_flow * dt;
                b.mitral_volume += h.mitral_flow * dt;
                b.p_lv = (b.p_lv.0.min(h.lv_pressure), b.p_lv.1.max(h.lv_pressure));
                let vol = heart.state.volume;
                b.v_lv = (b.v_lv.0.min(vol), b.v_lv.1.max(vol));
                rec.inlet_volume += r.q_inlet * dt;
                rec.max_gap_pa = rec.max_gap_pa.max(r.gap_pa.abs());
                rec.max_iterations = rec.max_iterations.max(r.iterations);
                rec.steps += 1;
                max_newton = max_newton.max(h.iterations);
                acc.fold(&r.stats);
            }
            // land exactly on the sample time (the sum of the equal steps may miss it by ulps)
            sim.state.t = tk;
            heart.state.t = tk;
            times[k] = tk;
            for (j, p) in cfg.probes.iter().enumerate() {
                samples[j][k] = sim.solver.probe(&sim.network, &sim.state, p);
            }
        }
        rec.indices = b;
        rec.lv_volume_start_end.1 = heart.state.volume;
        steps_total += rec.steps;
        let change = beats.last().map(|p| {
            (b.p_sys - p.indices.p_sys)
                .abs()
                .max((b.p_dia - p.indices.p_dia).abs())
        });
        beats.push(rec);
        on_beat(beat + 1, &rec);
        if let (Some(tol), Some(c)) = (cfg.tolerance, change) {
            if c < tol {
                converged = true;
                break;
            }
        }
    }
    let last = beats.last().expect("at least one beat");
    let b = last.indices;
    let periodicity_change = match beats.len() {
        n if n >= 2 => b.change(&beats[n - 2].indices),
        _ => f64::INFINITY,
    };
    let summary = HeartSummary::new(
        &b,
        RunFacts {
            period,
            dt: period / last.steps as f64,
            beats: beats.len() as u32,
            converged,
            periodicity_change,
            max_newton_iterations: max_newton,
        },
    );
    Ok(HeartDrivenReport {
        beats,
        converged,
        summary,
        times,
        samples,
        steps: steps_total,
        max_junction_iterations: acc.max_junction_iterations,
        max_junction_mass_error: acc.max_junction_mass_error,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// z = ρc²/(A(u + c)) is the derivative of the inlet's p(Q) along a fixed W₂: checked
    /// against a central finite difference of p(Q) (second method) at rest and with forward
    /// and backward flow, on a coronary-sized and an aortic-sized tube.
    #[test]
    fn load_impedance_is_the_slope_of_the_inlet_relation() {
        let rho = 1060.0;
        for &(a0, beta) in &[(5.0e-4, 3.0e6), (1.0e-5, 4.0e7)] {
            // W₂ of a state at 100 mmHg with velocity u
            let a = tube::area_at_pressure(100.0 * crate::units::MMHG_PA, a0, beta).unwrap();
            for u in [0.0, 0.4, -0.2] {
                let (_, w2) = tube::characteristics(a, u, beta, rho);
                let rel = InletRelation {
                    w2,
                    a0,
                    beta,
                    p_ext: 0.0,
                    rho,
                    a_guess: a,
                };
                let q = a * u;
                let (p, z) = rel.eval(q).unwrap();
                assert!((p - tube::transmural_pressure(a, a0, beta)).abs() < 1e-6 * p);
                let h = 1e-4 * (a * tube::wave_speed(a, beta, rho));
                let fd = (rel.eval(q + h).unwrap().0 - rel.eval(q - h).unwrap().0) / (2.0 * h);
                assert!((z / fd - 1.0).abs() < 1e-6, "z {z} vs fd {fd}");
                if u == 0.0 {
                    let c = tube::wave_speed(a, beta, rho);
                    assert!((z / (rho * c / a) - 1.0).abs() < 1e-12);
                }
            }
        }
    }

    /// Bad coupling settings are refused naming the field.
    #[test]
    fn coupling_params_are_validated() {
        let e = CouplingParams {
            max_iterations: 0,
            ..CouplingParams::default()
        }
        .validate()
        .unwrap_err();
        assert_eq!(e.field, "inlet.max_iterations");
        let e = CouplingParams {
            tolerance_pa: -1.0,
            ..CouplingParams::default()
        }
        .validate()
        .unwrap_err();
        assert_eq!(e.field, "inlet.tolerance_pa");
        let e: Result<HeartInletFile, _> = toml::from_str("[inlet]\nmax_iteration = 3\n");
        assert!(e.unwrap_err().to_string().contains("max_iteration"));
    }
}
