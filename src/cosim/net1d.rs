//! The 1D side of a coupled run: it drives the coupling and records the run.
//!
//! The [`Coupler`] runs here with two participants: the local 1D network ([`Net1dSide`]) and a
//! proxy for the remote 2D model ([`Local2dProxy`]), whose `advance` is one exchange on the bus.
//! The coupling vectors (SI, with flows scaled so that every component is O(1–1000), which keeps
//! the accelerators' least squares well conditioned):
//! - `x` (2D → 1D, the fixed-point unknown): `[ΔP [Pa], Q_lin [mL/s], dΔP/dQ [Pa·s/mL]]`, the
//!   2D answer's linearisation `ΔP(Q) = ΔP + dΔP/dQ·(Q − Q_lin)` (an `ExternalLesion`);
//!   convergence is judged on the pressure group `ΔP` and the flow group `Q_lin`;
//! - `y` (1D → 2D): `[Q [m³/s], P_proximal [Pa], P_distal [Pa]]` at the window end, seen by the
//!   2D side linearly in time over the window (its subcycling).
//!
//! Checkpoint / restore of the remote side map onto the wire: the proxy's checkpoint is the
//! iteration index returning to 0 (the 2D side checkpoints when it sees iteration 0 of a new
//! step); its restore sets [`flags::RESTORED`] on the next state (the 2D side restores its own
//! checkpoint). The 1D side checkpoints its `State` by value.
//!
//! With `[inlet] kind = "heart"` the lumped heart drives the network's inlet: every 1D step
//! of the warm-up and of the coupled windows is a [`HeartInlet::step`] (heart and network
//! stepped together, as `hemocosim net1d --inlet heart` does), the cardiac period is the
//! heart's, the heart's state is checkpointed with the network's, and `summary.json` gains the
//! heart's indices over the last coupled beat.

use super::heart::RemoteHeart;
use super::scenario::{InletKind, Scenario, SchemeName};
use super::setup;
use super::summary::{self, Summary};
use super::CosimError;
use crate::coupling::{Coupler, IterationReport, Participant as CouplingParticipant};
use crate::heart::{HeartInlet, HeartState, InletCoupling};
use crate::msgs::{
    flags, CouplingIteration, InterfaceState, LesionResponse, Participant, StepTiming,
};
use crate::network1d::lumped::ExternalLesion;
use crate::network1d::StepStats;
use crate::network1d::{Simulation, State};
use crate::record::{finish_shared, Recorder, RecorderOptions, RecordingLink};
use crate::transport::{Link, LinkError};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Interval between heartbeats and recorder flush checks of a running participant.
pub const HEARTBEAT: Duration = Duration::from_secs(1);

/// The warm-up advances the 1D network in slices of 1/`WARMUP_SLICES` of a period (the 1D
/// steps land on each slice end), sending heartbeats in between.
pub const WARMUP_SLICES: usize = 20;

/// How the 1D side runs, beyond the scenario.
#[derive(Debug, Clone)]
pub struct Net1dOptions {
    /// Output folder: `run.mcap` and `summary.json` go here.
    pub out_dir: PathBuf,
    /// Set (e.g. by Ctrl-C) to stop at the next window; the recording is finalised.
    pub stop: Arc<AtomicBool>,
    /// Recorder settings.
    pub recorder: RecorderOptions,
    /// Record the run to `run.mcap` (default true; the recording-overhead benchmark turns it
    /// off, and `summary.json` then has empty `mcap_counts`).
    pub record: bool,
}

impl Net1dOptions {
    /// Defaults: write to `out_dir`, never stopped from outside, 1 s flushes.
    pub fn new(out_dir: impl Into<PathBuf>) -> Self {
        Self {
            out_dir: out_dir.into(),
            stop: Arc::new(AtomicBool::new(false)),
            recorder: RecorderOptions::default(),
            record: true,
        }
    }
}

/// The heart's indices gathered over one beat (the 1D inlet's pressure, the valve's flow).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BeatRecord {
    /// Largest 1D inlet (aortic-root) pressure [Pa].
    pub p_sys: f64,
    /// Smallest 1D inlet pressure [Pa].
    pub p_dia: f64,
    /// Aortic-valve volume ∫Q_av dt [m³].
    pub stroke_volume: f64,
}

impl BeatRecord {
    const EMPTY: BeatRecord = BeatRecord {
        p_sys: f64::MIN,
        p_dia: f64::MAX,
        stroke_volume: 0.0,
    };
}

/// Where the heart at the 1D inlet runs.
#[derive(Debug)]
pub enum HeartKind<H: Link> {
    /// In this process.
    Local(HeartInlet),
    /// A participant of its own, over the heart link.
    Remote {
        /// The interface iteration (kept on the 1D side).
        coupling: InletCoupling,
        /// The heart's end of the exchanges.
        heart: RemoteHeart<H>,
    },
}

/// The heart at the 1D inlet, with its indices over the current and the last whole beat.
#[derive(Debug)]
pub struct HeartDrive<H: Link> {
    /// The heart and its coupling to the inlet.
    pub inlet: HeartKind<H>,
    /// The beat in progress.
    pub beat: BeatRecord,
    /// The last whole beat.
    pub last: Option<BeatRecord>,
}

/// The local 1D network as a coupling participant: advances to the window end with the 2D
/// answer's linearised ΔP(Q) on the coupled link and reports the interface state.
#[derive(Debug)]
pub struct Net1dSide<H: Link> {
    /// The network, solver and state.
    pub sim: Simulation,
    /// The heart driving the inlet, if the scenario says so.
    pub heart: Option<HeartDrive<H>>,
    /// The coupled link.
    pub link: usize,
    /// One-way: keep the network's Young–Tsai model, ignore the 2D answers.
    pub one_way: bool,
    acc: StepStats,
    /// Wall time spent in the 1D solver in the current window [ns].
    pub solve_ns: u64,
    /// 1D time steps taken.
    pub steps: u64,
    extrapolate: bool,
    q_lin_prev: Option<f64>,
}

impl<H: Link> Net1dSide<H> {
    /// The 1D participant over `sim`, coupled at `link`; `explicit` selects the extrapolated
    /// linearisation point of explicit coupling.
    pub fn new(sim: Simulation, link: usize, one_way: bool, explicit: bool) -> Self {
        Self {
            sim,
            heart: None,
            link,
            one_way,
            extrapolate: explicit,
            q_lin_prev: None,
            acc: StepStats::default(),
            solve_ns: 0,
            steps: 0,
        }
    }

    /// Advances the network (and the heart, if it drives the inlet) to `t_end` [s] in
    /// CFL-limited steps; returns the steps taken.
    pub fn advance_network(&mut self, t_end: f64, acc: &mut StepStats) -> Result<u64, CosimError> {
        let Some(h) = &mut self.heart else {
            return self
                .sim
                .advance_to(t_end, acc)
                .map_err(|source| CosimError::Step1d { source });
        };
        let sim = &mut self.sim;
        let mut steps = 0;
        while sim.state.t < t_end - 1e-12 {
            let dt = sim
                .solver
                .stable_dt(&sim.network, &sim.state)
                .min(t_end - sim.state.t);
            let (net, solver, st) = (&sim.network, &mut sim.solver, &mut sim.state);
            let r = match &mut h.inlet {
                HeartKind::Local(inlet) => inlet.step(net, solver, st, dt)?,
                HeartKind::Remote { coupling, heart } => {
                    coupling.step(heart, net, solver, st, dt)?
                }
            };
            h.beat.p_sys = h.beat.p_sys.max(r.p_inlet);
            h.beat.p_dia = h.beat.p_dia.min(r.p_inlet);
            h.beat.stroke_volume += r.heart.aortic_flow * dt;
            acc.fold(&r.stats);
            steps += 1;
        }
        Ok(steps)
    }

    /// Closes the heart's beat in progress (at a beat boundary) and starts the next.
    pub fn begin_beat(&mut self) {
        if let Some(h) = &mut self.heart {
            h.last = Some(h.beat);
            h.beat = BeatRecord::EMPTY;
        }
    }

    /// The interface state now, as `[Q, P_proximal, P_distal]`.
    pub fn interface(&self) -> [f64; 3] {
        let s = self
            .sim
            .solver
            .interface_state(&self.sim.network, &self.sim.state, self.link);
        [s.q_in_m3_s, s.p_proximal_pa, s.p_distal_pa]
    }
}

impl<H: Link> CouplingParticipant for Net1dSide<H> {
    type Checkpoint = (State, Option<(Option<HeartState>, BeatRecord)>);
    type Error = CosimError;

    fn advance(
        &mut self,
        input: &crate::coupling::WindowInterpolant,
        output: &mut [f64],
    ) -> Result<(), CosimError> {
        let t = Instant::now();
        let q_lin = input.end[1] * 1e-6;
        // Explicit coupling: the answer linearises the 2D step that has just been taken; its
        // ΔP holds that step's inertial part L·(dQ/dt), which the next step does not repeat at
        // the same flow. Moving the linearisation point to the extrapolated flow
        // 2·Q_n − Q_(n−1) removes it to first order (holding Q_n instead counts it twice, and
        // the windows oscillate with a growing amplitude: ρL/(A·Δt) dominates ∂ΔP/∂Q).
        // Implicit coupling linearises the very step being iterated: no shift.
        let q0 = match (self.extrapolate, self.q_lin_prev) {
            (true, Some(prev)) => 2.0 * q_lin - prev,
            _ => q_lin,
        };
        let model = (!self.one_way).then(|| ExternalLesion {
            dp: input.end[0],
            q0,
            ddp_dq: input.end[2] * 1e6,
        });
        self.sim.solver.set_external_lesion(self.link, model);
        let mut acc = self.acc;
        self.steps += self.advance_network(input.t1, &mut acc)?;
        self.acc = acc;
        output.copy_from_slice(&self.interface());
        self.solve_ns += t.elapsed().as_nanos() as u64;
        if self.extrapolate {
            self.q_lin_prev = Some(q_lin);
        }
        Ok(())
    }

    fn checkpoint(&self) -> Self::Checkpoint {
        let heart = self.heart.as_ref().map(|h| match &h.inlet {
            HeartKind::Local(inlet) => (Some(inlet.state), h.beat),
            HeartKind::Remote { heart, .. } => {
                heart.checkpoint();
                (None, h.beat)
            }
        });
        (self.sim.state.clone(), heart)
    }

    fn restore(&mut self, checkpoint: &Self::Checkpoint) {
        self.sim.state.clone_from(&checkpoint.0);
        if let (Some(h), Some((state, beat))) = (&mut self.heart, checkpoint.1) {
            match (&mut h.inlet, state) {
                (HeartKind::Local(inlet), Some(state)) => inlet.state = state,
                (HeartKind::Remote { heart, .. }, _) => heart.restore(),
                (HeartKind::Local(_), None) => {}
            }
            h.beat = beat;
        }
    }
}

/// The remote 2D model as a coupling participant: `advance` sends the window-end interface
/// state and waits for the [`LesionResponse`].
#[derive(Debug)]
pub struct Local2dProxy<'a, L: Link> {
    /// The link to the 2D side.
    pub link: &'a mut L,
    step: u64,
    iteration: u32,
    restored: bool,
    explicit: bool,
    one_way: bool,
    timeout: Duration,
    /// Round trip of every exchange [µs].
    pub rtt_us: Vec<f64>,
    /// Wall time spent exchanging in the current window [ns].
    pub exchange_ns: u64,
    /// The last answer.
    pub last: LesionResponse,
}

impl<'a, L: Link> Local2dProxy<'a, L> {
    /// A proxy over `link`; `capacity` exchanges are reserved for the round-trip log.
    pub fn new(link: &'a mut L, s: &Scenario, capacity: usize) -> Self {
        Self {
            link,
            step: 0,
            iteration: 0,
            restored: false,
            explicit: s.coupling.scheme == SchemeName::Explicit,
            one_way: s.coupling.one_way,
            timeout: s.transport.exchange_timeout(),
            rtt_us: Vec::with_capacity(capacity),
            exchange_ns: 0,
            last: LesionResponse::default(),
        }
    }

    /// Starts coupling step `step` (iteration 0, nothing restored).
    pub fn begin_step(&mut self, step: u64) {
        self.step = step;
        self.iteration = 0;
        self.restored = false;
        self.exchange_ns = 0;
    }

    /// One exchange of `state` (step and iteration set here); logs the round trip.
    pub fn exchange(&mut self, mut state: InterfaceState) -> Result<LesionResponse, LinkError> {
        state.step = self.step;
        state.iteration = self.iteration;
        let t = Instant::now();
        let r = self.link.exchange(&state, self.timeout)?;
        let dt = t.elapsed();
        self.rtt_us.push(dt.as_secs_f64() * 1e6);
        self.exchange_ns += dt.as_nanos() as u64;
        self.iteration += 1;
        self.restored = false;
        self.last = r;
        Ok(r)
    }
}

impl<L: Link> CouplingParticipant for Local2dProxy<'_, L> {
    type Checkpoint = ();
    type Error = LinkError;

    fn advance(
        &mut self,
        input: &crate::coupling::WindowInterpolant,
        output: &mut [f64],
    ) -> Result<(), LinkError> {
        let mut f = 0;
        if self.restored {
            f |= flags::RESTORED;
        }
        if self.one_way {
            f |= flags::ONE_WAY;
        }
        if self.explicit {
            // Explicit coupling: every exchange is the window's only one, accepted as sent.
            f |= flags::CONVERGED;
        }
        let state = InterfaceState {
            time_s: input.t1,
            dt_s: input.dt(),
            q_in_m3_s: input.end[0],
            p_proximal_pa: input.end[1],
            p_distal_pa: input.end[2],
            flags: f,
            ..Default::default()
        };
        let r = self.exchange(state)?;
        output[0] = r.dp_pa;
        output[1] = state.q_in_m3_s * 1e6;
        output[2] = r.ddp_dq_pa_s_m3 * 1e-6;
        Ok(())
    }

    fn checkpoint(&self) {}

    fn restore(&mut self, _checkpoint: &()) {
        self.restored = true;
    }
}

fn stopped(stop: &AtomicBool) -> bool {
    stop.load(Ordering::Relaxed)
}

/// Runs the 1D side of scenario `s` over `link`: handshake, warm-up, the coupled windows, the
/// closing exchange ([`flags::FINAL`]), then `summary.json`. Every message through the link is
/// recorded to `out_dir/run.mcap`, which is finalised on every exit path (normal end, error,
/// partner loss, stop request). A scenario whose heart is a participant of its own
/// (`[inlet] process = true`) needs [`run_net1d_with_heart`].
pub fn run_net1d<L: Link>(
    link: L,
    s: &Scenario,
    opts: &Net1dOptions,
) -> Result<Summary, CosimError> {
    run_net1d_with_heart(link, None::<L>, s, opts)
}

/// [`run_net1d`] with the link to a heart participant (`Some` exactly when the scenario's
/// `[inlet] process` is true, opened with [`super::heart::heart_link_options`]); its traffic is
/// recorded into the same `run.mcap`, and it is closed with the run.
pub fn run_net1d_with_heart<L: Link, H: Link>(
    link: L,
    heart: Option<H>,
    s: &Scenario,
    opts: &Net1dOptions,
) -> Result<Summary, CosimError> {
    s.validate()?;
    if heart.is_some() != s.inlet.process {
        return Err(CosimError::Setup {
            field: "inlet.process",
            detail: if s.inlet.process {
                "the heart is a participant of its own, but the 1D side has no link to it".into()
            } else {
                "a heart link was given, but the heart is not a participant of its own".into()
            },
        });
    }
    let wall = Instant::now();
    std::fs::create_dir_all(&opts.out_dir).map_err(|source| CosimError::Io {
        path: opts.out_dir.clone(),
        source,
    })?;
    if !opts.record {
        let mut link = link;
        let result = drive(&mut link, heart, s, opts, wall, |_| Ok(()));
        let closed = link.close();
        // A signal interrupts blocking waits too (iceoryx2 reports it as its own error).
        let mut summary = result.map_err(|e| {
            if stopped(&opts.stop) {
                CosimError::Interrupted
            } else {
                e
            }
        })?;
        closed?;
        summary.wall_time_s = wall.elapsed().as_secs_f64();
        summary.write(&opts.out_dir.join("summary.json"))?;
        return Ok(summary);
    }
    let backend = link.backend();
    let config = BTreeMap::from([
        ("scenario".to_string(), s.to_toml()),
        ("transport".to_string(), backend.to_string()),
        (
            "coupling".to_string(),
            s.coupling.scheme.as_str().to_string(),
        ),
        ("one_way".to_string(), s.coupling.one_way.to_string()),
        (
            "recorded_by".to_string(),
            Participant::Net1d.name().to_string(),
        ),
    ]);
    let mcap = opts.out_dir.join("run.mcap");
    let recorder = Recorder::create(&mcap, &link.run_id(), &config, &opts.recorder)?;
    let mut link = RecordingLink::new(link, recorder);
    let heart = heart.map(|h| RecordingLink::sharing(h, link.shared()));
    let result = drive(
        &mut link,
        heart,
        s,
        opts,
        wall,
        |l: &mut RecordingLink<L>| l.recorder().tick(),
    );
    let (inner, recorder) = link.into_parts();
    let finished = finish_shared(recorder);
    let closed = inner.close();
    // A signal interrupts blocking waits too (iceoryx2 reports it as its own error).
    let mut summary = result.map_err(|e| {
        if stopped(&opts.stop) {
            CosimError::Interrupted
        } else {
            e
        }
    })?;
    let rec = finished?;
    closed?;
    summary.mcap_counts = summary::counts_map(&rec.counts);
    summary.wall_time_s = wall.elapsed().as_secs_f64();
    summary.write(&opts.out_dir.join("summary.json"))?;
    Ok(summary)
}

fn drive<K: Link, H: Link>(
    link: &mut K,
    heart_link: Option<H>,
    s: &Scenario,
    opts: &Net1dOptions,
    wall: Instant,
    tick: impl Fn(&mut K) -> Result<(), crate::record::RecordError>,
) -> Result<Summary, CosimError> {
    let (net, site) = setup::coupled_network(s)?;
    let sim = Simulation::new(net, &setup::solver_options(s)).map_err(|e| CosimError::Setup {
        field: "network",
        detail: e.to_string(),
    })?;
    let inlet_error = |e| CosimError::Scenario(super::ScenarioError::Inlet(e));
    let mut heart_link = heart_link;
    let heart = match (s.inlet.kind, heart_link.take()) {
        (InletKind::Network, _) => None,
        (InletKind::Heart, None) => Some(HeartKind::Local(
            HeartInlet::new(s.inlet.heart, s.inlet.coupling).map_err(inlet_error)?,
        )),
        (InletKind::Heart, Some(h)) => Some(HeartKind::Remote {
            coupling: InletCoupling::new(s.inlet.coupling).map_err(inlet_error)?,
            heart: RemoteHeart::new(h, s.transport.exchange_timeout()),
        }),
    }
    .map(|inlet| HeartDrive {
        inlet,
        beat: BeatRecord::EMPTY,
        last: None,
    });
    // The 1D side counts the heart's beats: a heart participant beats with the scenario's
    // `[inlet.heart] period` too.
    let period = match &heart {
        Some(_) => s.inlet.heart.period,
        None => sim.period(),
    };
    let window = s.coupling.window_s;
    let per_cycle = (period / window).round();
    if per_cycle < 2.0 || (per_cycle * window - period).abs() > 1e-9 * period {
        return Err(CosimError::Setup {
            field: "coupling.window_s",
            detail: format!(
                "the cardiac period {period} s must be a whole number (≥ 2) of windows of {window} s"
            ),
        });
    }
    let per_cycle = per_cycle as usize;
    let windows = per_cycle * s.run.cycles as usize;

    link.handshake(s.transport.handshake_timeout())?;
    let mut heart = heart;
    if let Some(HeartDrive {
        inlet: HeartKind::Remote { heart, .. },
        ..
    }) = &mut heart
    {
        heart.link.handshake(s.transport.handshake_timeout())?;
    }
    let mut beat = 1u64;
    let mut last_beat = Instant::now();
    let mut side = Net1dSide::new(
        sim,
        site.link,
        s.coupling.one_way,
        s.coupling.scheme == SchemeName::Explicit,
    );
    side.heart = heart;

    // Warm-up: the uncoupled network (Young–Tsai link) to a periodic state, in slices so that
    // heartbeats keep flowing while the 2D side waits for its first state.
    let warm = Instant::now();
    let mut acc = StepStats::default();
    let slices = WARMUP_SLICES * s.run.warmup_cycles as usize;
    let mut warmup_change = None;
    let mut prev_cycle: Option<[f64; 3]> = None;
    for k in 1..=slices {
        if stopped(&opts.stop) {
            return Err(CosimError::Interrupted);
        }
        let t_end = period * k as f64 / WARMUP_SLICES as f64;
        side.advance_network(t_end, &mut acc)?;
        if k % WARMUP_SLICES == 0 {
            let now = side.interface();
            if let Some(p) = prev_cycle {
                warmup_change = Some((now[1] - p[1]).abs().max((now[2] - p[2]).abs()));
            }
            prev_cycle = Some(now);
        }
        if last_beat.elapsed() >= HEARTBEAT {
            link.heartbeat(beat)?;
            beat += 1;
            last_beat = Instant::now();
            tick(link)?;
        }
    }
    let warmup_wall = warm.elapsed().as_secs_f64();

    let t0 = side.sim.state.t;
    let y0 = side.interface();
    let x0 = setup::young_tsai_x(&site, &side.sim.network, y0[0]);
    let mut coupler = Coupler::new(
        s.coupling.to_scheme(),
        ["net1d", "local2d"],
        x0.to_vec(),
        y0.to_vec(),
        &[0..1, 1..2],
    );
    // The last cycle's interface record, with the state at its start.
    let mut t_rec = Vec::with_capacity(windows + 1);
    let mut pa = Vec::with_capacity(windows + 1);
    let mut pd = Vec::with_capacity(windows + 1);
    let mut dp2d = Vec::with_capacity(windows);
    t_rec.push(t0);
    pa.push(y0[1]);
    pd.push(y0[2]);
    let mut iterations: Vec<CouplingIteration> = Vec::with_capacity(64);
    let mut iter_total = 0u64;
    let mut iter_max = 0u32;
    let mut partner_timings = 0u64;
    let coupled_wall = Instant::now();
    let mut proxy = Local2dProxy::new(link, s, windows + 1);
    for k in 0..windows {
        if stopped(&opts.stop) {
            return Err(CosimError::Interrupted);
        }
        let t = t0 + k as f64 * window;
        if k % per_cycle == 0 {
            side.begin_beat();
        }
        proxy.begin_step(k as u64);
        side.solve_ns = 0;
        iterations.clear();
        let t1 = t + window;
        let stats = coupler
            .step_observed(
                &mut side,
                &mut proxy,
                t,
                window,
                |r: &IterationReport<'_>| {
                    iterations.push(CouplingIteration {
                        step: k as u64,
                        time_s: t1,
                        residual_p: r.residuals[0],
                        residual_q: r.residuals[1],
                        omega: r.omega,
                        iteration: r.iteration - 1,
                        flags: if r.converged { flags::CONVERGED } else { 0 },
                    })
                },
            )
            .map_err(|e| CosimError::from_coupling(e, k as u64))?;
        for it in &iterations {
            proxy.link.send(it)?;
        }
        proxy.link.send(&StepTiming {
            step: k as u64,
            solve_ns: side.solve_ns,
            exchange_ns: proxy.exchange_ns,
            iterations: stats.iterations,
            participant: Participant::Net1d,
        })?;
        while proxy.link.try_recv::<StepTiming>()?.is_some() {
            partner_timings += 1;
        }
        iter_total += u64::from(stats.iterations);
        iter_max = iter_max.max(stats.iterations);
        let y = coupler.y();
        t_rec.push(t1);
        pa.push(y[1]);
        pd.push(y[2]);
        dp2d.push(proxy.last.dp_pa);
        if last_beat.elapsed() >= HEARTBEAT {
            proxy.link.heartbeat(beat)?;
            beat += 1;
            last_beat = Instant::now();
            tick(proxy.link)?;
        }
    }
    // Closing exchange: the accepted end state, flagged FINAL; the 2D side answers and stops.
    proxy.begin_step(windows as u64);
    let y = coupler.y();
    let fin = InterfaceState {
        time_s: t0 + windows as f64 * window,
        dt_s: window,
        q_in_m3_s: y[0],
        p_proximal_pa: y[1],
        p_distal_pa: y[2],
        flags: flags::FINAL | flags::CONVERGED,
        ..Default::default()
    };
    proxy.exchange(fin)?;
    if let Some(HeartDrive {
        inlet: HeartKind::Remote { heart, .. },
        ..
    }) = &mut side.heart
    {
        heart.finish(fin.time_s)?;
    }
    let coupled_wall = coupled_wall.elapsed().as_secs_f64();
    // The 2D side's last timing was published before its final answer.
    let deadline = Instant::now() + Duration::from_millis(200);
    while partner_timings < windows as u64 && Instant::now() < deadline {
        match proxy.link.try_recv::<StepTiming>()? {
            Some(_) => partner_timings += 1,
            None => std::thread::sleep(Duration::from_millis(1)),
        }
    }
    side.begin_beat();
    let rtt = std::mem::take(&mut proxy.rtt_us);
    let last = t_rec.len() - 1 - per_cycle;
    let input = summary::Inputs {
        scenario: s,
        transport: proxy.link.backend(),
        network: &side.sim.network.name,
        period,
        t: &t_rec[last..],
        p_a: &pa[last..],
        p_d: &pd[last..],
        dp_2d: &dp2d[dp2d.len() - per_cycle..],
        rtt_us: rtt,
        windows: windows as u64,
        iterations_total: iter_total,
        iterations_max: iter_max,
        partner_timings,
        steps_1d: side.steps,
        warmup_change_pa: warmup_change,
        warmup_wall_s: warmup_wall,
        coupled_wall_s: coupled_wall,
        wall_s: wall.elapsed().as_secs_f64(),
        site: &site,
        heart: side.heart.as_ref().and_then(|h| h.last),
    };
    let summary = Summary::from_inputs(input);
    if let Some(HeartDrive {
        inlet: HeartKind::Remote { heart, .. },
        ..
    }) = side.heart
    {
        heart.link.close()?;
    }
    Ok(summary)
}
