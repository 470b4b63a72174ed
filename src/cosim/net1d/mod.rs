//! The 1D side of a coupled run: it drives the coupling and records the run.
//!
//! The [`Coupler`] runs here with two participants: the local 1D network ([`Net1dSide`]) and a
//! proxy for the remote 2D model ([`Local2dProxy`]), whose `advance` is one exchange on the bus.
//! The coupling vectors `x` (2D → 1D) and `y` (1D → 2D) are laid out and scaled by
//! [`super::interface`], the one codec between the messages and the coupler.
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

mod proxy;
mod side;

pub use proxy::Local2dProxy;
pub use side::{HeartDrive, HeartKind, Net1dSide};

use super::heart::RemoteHeart;
use super::interface::{self, InterfaceSample};
use super::pacing::Heartbeat;
use super::scenario::{InletKind, Scenario, SchemeName};
use super::setup;
use super::summary::{self, BeatRecord, Summary};
use super::waveform::Waveform;
use super::CosimError;
use crate::coupling::{Coupler, IterationReport};
use crate::heart::{HeartInlet, InletCoupling};
use crate::msgs::{flags, CouplingIteration, Participant, StepTiming};
use crate::network1d::Simulation;
use crate::network1d::StepStats;
use crate::record::{finish_shared, Recorder, RecorderOptions, RecordingLink};
use crate::transport::Link;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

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
        let (mut summary, waveform) = result.map_err(|e| {
            if stopped(&opts.stop) {
                CosimError::Interrupted
            } else {
                e
            }
        })?;
        closed?;
        summary.wall_time_s = wall.elapsed().as_secs_f64();
        summary.write(&opts.out_dir.join("summary.json"))?;
        waveform.write_csv(&opts.out_dir.join("waveform.csv"))?;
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
    let (mut summary, waveform) = result.map_err(|e| {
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
    waveform.write_csv(&opts.out_dir.join("waveform.csv"))?;
    Ok(summary)
}

/// The coupling windows of a run: the cardiac period, the window length, windows per cycle and
/// in all.
#[derive(Debug, Clone, Copy)]
struct Windows {
    period: f64,
    window: f64,
    per_cycle: usize,
    total: usize,
}

impl Windows {
    /// The windows of scenario `s` over cardiac period `period` [s]: a whole number (≥ 2) of
    /// windows per cycle.
    fn new(s: &Scenario, period: f64) -> Result<Self, CosimError> {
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
        Ok(Self {
            period,
            window,
            per_cycle,
            total: per_cycle * s.run.cycles as usize,
        })
    }
}

/// The network of scenario `s` with the coupled link, its heart if the scenario has one, the
/// clinical sensors and the windows of the run.
fn build_side<H: Link>(
    s: &Scenario,
    heart_link: Option<H>,
) -> Result<(Net1dSide<H>, Site, Windows), CosimError> {
    let (net, lesion) = setup::coupled_network(s)?;
    let sensors = setup::ClinicalSensors::new(s, &net)?;
    let sim = Simulation::new(net, &setup::solver_options(s)).map_err(|e| CosimError::Setup {
        field: "network",
        detail: e.to_string(),
    })?;
    let inlet_error = |e| CosimError::Scenario(super::ScenarioError::Inlet(e));
    let heart = match (s.inlet.kind, heart_link) {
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
    // The 1D side counts the heart's beats.
    let windows = Windows::new(s, setup::cardiac_period(s, &sim.network))?;
    let mut side = Net1dSide::new(
        sim,
        lesion.link,
        s.coupling.one_way,
        s.coupling.scheme == SchemeName::Explicit,
    );
    side.heart = heart;
    Ok((side, Site { lesion, sensors }, windows))
}

/// Where the run is measured: the replaced lesion and the clinical sensors.
struct Site {
    lesion: setup::LesionSite,
    sensors: setup::ClinicalSensors,
}

/// The remote heart of `side`, if the heart is a participant of its own.
fn remote_heart<H: Link>(side: &mut Net1dSide<H>) -> Option<&mut RemoteHeart<H>> {
    match &mut side.heart {
        Some(HeartDrive {
            inlet: HeartKind::Remote { heart, .. },
            ..
        }) => Some(heart),
        _ => None,
    }
}

/// The 1D side's periodic work between exchanges: a heartbeat when one is due, and then the
/// recorder's flush check (`tick`).
struct Pulse<F> {
    heartbeat: Heartbeat,
    tick: F,
}

impl<F> Pulse<F> {
    fn beat<K: Link>(&mut self, link: &mut K) -> Result<(), CosimError>
    where
        F: Fn(&mut K) -> Result<(), crate::record::RecordError>,
    {
        if self.heartbeat.tick(link)? {
            (self.tick)(link)?;
        }
        Ok(())
    }
}

/// What the warm-up measured.
#[derive(Debug, Clone, Copy)]
struct Warmup {
    /// Largest change of the interface pressures over the last warm-up cycle [Pa].
    change_pa: Option<f64>,
    /// Its wall time [s].
    wall_s: f64,
}

/// Warm-up: the uncoupled network (Young–Tsai link) to a periodic state, in slices so that
/// heartbeats keep flowing while the 2D side waits for its first state.
fn warm_up<K: Link, H: Link>(
    side: &mut Net1dSide<H>,
    link: &mut K,
    s: &Scenario,
    opts: &Net1dOptions,
    period: f64,
    pulse: &mut Pulse<impl Fn(&mut K) -> Result<(), crate::record::RecordError>>,
) -> Result<Warmup, CosimError> {
    let warm = Instant::now();
    let mut acc = StepStats::default();
    let slices = WARMUP_SLICES * s.run.warmup_cycles as usize;
    let mut change_pa = None;
    let mut prev_cycle: Option<InterfaceSample> = None;
    for k in 1..=slices {
        if stopped(&opts.stop) {
            return Err(CosimError::Interrupted);
        }
        let t_end = period * k as f64 / WARMUP_SLICES as f64;
        side.advance_network(t_end, &mut acc)?;
        if k % WARMUP_SLICES == 0 {
            let now = side.interface();
            if let Some(p) = prev_cycle {
                change_pa = Some(
                    (now.p_proximal - p.p_proximal)
                        .abs()
                        .max((now.p_distal - p.p_distal).abs()),
                );
            }
            prev_cycle = Some(now);
        }
        pulse.beat(link)?;
    }
    Ok(Warmup {
        change_pa,
        wall_s: warm.elapsed().as_secs_f64(),
    })
}

/// The record of the coupled windows.
#[derive(Debug)]
struct Coupled {
    /// Window ends [s], with the coupling's start first.
    t: Vec<f64>,
    /// Proximal pressure at each of `t` [Pa].
    p_a: Vec<f64>,
    /// Distal pressure at each of `t` [Pa].
    p_d: Vec<f64>,
    /// P_a and P_d at the clinical sensors at each of `t` [Pa].
    sensor_p_a: Vec<f64>,
    /// See `sensor_p_a`.
    sensor_p_d: Vec<f64>,
    /// Lesion flow at each of `t` [m³/s].
    q: Vec<f64>,
    /// The 2D model's pressure drop of each window [Pa].
    dp_2d: Vec<f64>,
    /// Coupling iterations in all, and the most in one window.
    iterations_total: u64,
    iterations_max: u32,
    /// The 2D side's step timings received.
    partner_timings: u64,
    /// Round trip of every exchange [µs].
    rtt_us: Vec<f64>,
    /// Wall time of the coupled windows and the closing exchange [s].
    wall_s: f64,
    /// Coupled windows run (fewer than planned when the periodicity stop ended the run).
    windows: usize,
    /// [`Coupled::cycle_change`] after the last cycle (None: one cycle).
    cycle_change_pa: Option<f64>,
}

impl Coupled {
    fn push_sensors(&mut self, (p_a, p_d): (f64, f64)) {
        self.sensor_p_a.push(p_a);
        self.sensor_p_d.push(p_d);
    }

    /// The largest change of P_a, P_d and the 2D pressure drop at a window end from the
    /// cycle before to the last one [Pa]; needs two cycles of `per_cycle` windows on record.
    fn cycle_change(&self, per_cycle: usize) -> f64 {
        let lag = |v: &[f64]| {
            let n = v.len();
            (n - per_cycle..n)
                .map(|j| (v[j] - v[j - per_cycle]).abs())
                .fold(0.0, f64::max)
        };
        lag(&self.p_a).max(lag(&self.p_d)).max(lag(&self.dp_2d))
    }
}

/// The coupled windows from the warmed-up state: per window one coupling step (its
/// iterations sent as [`CouplingIteration`]s and its [`StepTiming`]), then the closing exchange
/// flagged [`flags::FINAL`] and the end of a remote heart.
fn couple<K: Link, H: Link>(
    side: &mut Net1dSide<H>,
    link: &mut K,
    s: &Scenario,
    opts: &Net1dOptions,
    site: &Site,
    w: Windows,
    pulse: &mut Pulse<impl Fn(&mut K) -> Result<(), crate::record::RecordError>>,
) -> Result<Coupled, CosimError> {
    let t0 = side.sim.state.t;
    let y0 = side.interface();
    let x0 = interface::young_tsai_x(&site.lesion.young_tsai, y0.q, &side.sim.network.blood);
    let mut coupler = Coupler::new(
        s.coupling.to_scheme(),
        ["net1d", "local2d"],
        x0.to_vec(),
        y0.to_y().to_vec(),
        &interface::X_GROUPS,
    );
    let mut rec = Coupled {
        t: Vec::with_capacity(w.total + 1),
        p_a: Vec::with_capacity(w.total + 1),
        p_d: Vec::with_capacity(w.total + 1),
        sensor_p_a: Vec::with_capacity(w.total + 1),
        sensor_p_d: Vec::with_capacity(w.total + 1),
        q: Vec::with_capacity(w.total + 1),
        dp_2d: Vec::with_capacity(w.total),
        iterations_total: 0,
        iterations_max: 0,
        partner_timings: 0,
        rtt_us: Vec::new(),
        wall_s: 0.0,
        windows: w.total,
        cycle_change_pa: None,
    };
    let periodic_tol_pa = crate::units::mmhg_to_pa(s.run.periodic_tol_mmhg);
    rec.t.push(t0);
    rec.p_a.push(y0.p_proximal);
    rec.p_d.push(y0.p_distal);
    rec.q.push(y0.q);
    rec.push_sensors(site.sensors.sample(&side.sim));
    let mut iterations: Vec<CouplingIteration> = Vec::with_capacity(64);
    let coupled_wall = Instant::now();
    let mut proxy = Local2dProxy::new(link, s, w.total + 1);
    for k in 0..w.total {
        if stopped(&opts.stop) {
            return Err(CosimError::Interrupted);
        }
        let t = t0 + k as f64 * w.window;
        if k % w.per_cycle == 0 {
            side.begin_beat();
        }
        proxy.begin_step(k as u64);
        side.solve_ns = 0;
        iterations.clear();
        let t1 = t + w.window;
        let stats = coupler
            .step_observed(
                &mut *side,
                &mut proxy,
                t,
                w.window,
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
            rec.partner_timings += 1;
        }
        rec.iterations_total += u64::from(stats.iterations);
        rec.iterations_max = rec.iterations_max.max(stats.iterations);
        let y = InterfaceSample::from_y(coupler.y());
        rec.t.push(t1);
        rec.p_a.push(y.p_proximal);
        rec.p_d.push(y.p_distal);
        rec.q.push(y.q);
        rec.push_sensors(site.sensors.sample(&side.sim));
        rec.dp_2d.push(proxy.last.dp_pa);
        pulse.beat(proxy.link)?;
        let done = k + 1;
        if done % w.per_cycle == 0 && done >= 2 * w.per_cycle {
            let change = rec.cycle_change(w.per_cycle);
            rec.cycle_change_pa = Some(change);
            if periodic_tol_pa > 0.0 && change <= periodic_tol_pa && done < w.total {
                rec.windows = done;
                break;
            }
        }
    }
    let windows = rec.windows;
    // Closing exchange: the accepted end state, flagged FINAL; the 2D side answers and stops.
    proxy.begin_step(windows as u64);
    let fin = InterfaceSample::from_y(coupler.y()).to_state(
        t0 + windows as f64 * w.window,
        w.window,
        flags::FINAL | flags::CONVERGED,
    );
    proxy.exchange(fin)?;
    if let Some(heart) = remote_heart(side) {
        heart.finish(fin.time_s)?;
    }
    rec.wall_s = coupled_wall.elapsed().as_secs_f64();
    // The 2D side's last timing was published before its final answer.
    let deadline = Instant::now() + Duration::from_millis(200);
    while rec.partner_timings < windows as u64 && Instant::now() < deadline {
        match proxy.link.try_recv::<StepTiming>()? {
            Some(_) => rec.partner_timings += 1,
            None => std::thread::sleep(Duration::from_millis(1)),
        }
    }
    rec.rtt_us = std::mem::take(&mut proxy.rtt_us);
    Ok(rec)
}

/// The 1D side's run: set-up, handshakes, warm-up, coupled windows, summary.
fn drive<K: Link, H: Link>(
    link: &mut K,
    heart_link: Option<H>,
    s: &Scenario,
    opts: &Net1dOptions,
    wall: Instant,
    tick: impl Fn(&mut K) -> Result<(), crate::record::RecordError>,
) -> Result<(Summary, Waveform), CosimError> {
    let (mut side, site, w) = build_side(s, heart_link)?;
    link.handshake(s.transport.handshake_timeout())?;
    if let Some(heart) = remote_heart(&mut side) {
        heart.link.handshake(s.transport.handshake_timeout())?;
    }
    let mut pulse = Pulse {
        heartbeat: Heartbeat::new(),
        tick,
    };
    let warm = warm_up(&mut side, link, s, opts, w.period, &mut pulse)?;
    let rec = couple(&mut side, link, s, opts, &site, w, &mut pulse)?;
    side.begin_beat();
    let last = rec.t.len() - 1 - w.per_cycle;
    let input = summary::Inputs {
        scenario: s,
        transport: link.backend(),
        network: &side.sim.network.name,
        period: w.period,
        t: &rec.t[last..],
        p_a: &rec.p_a[last..],
        p_d: &rec.p_d[last..],
        sensors: summary::SensorSeries {
            p_a: &rec.sensor_p_a[last..],
            p_d: &rec.sensor_p_d[last..],
            p_a_site: format!("{} (ostium)", site.sensors.p_a.label(&side.sim.network)),
            p_d_site: format!(
                "{} ({} mm past the lesion)",
                site.sensors.p_d.label(&side.sim.network),
                s.sensors.p_d_distance_mm
            ),
        },
        q: &rec.q[last..],
        dp_2d: &rec.dp_2d[rec.dp_2d.len() - w.per_cycle..],
        rtt_us: rec.rtt_us,
        windows: rec.windows as u64,
        iterations_total: rec.iterations_total,
        iterations_max: rec.iterations_max,
        partner_timings: rec.partner_timings,
        steps_1d: side.steps,
        warmup_change_pa: warm.change_pa,
        cycle_change_pa: rec.cycle_change_pa,
        cycles: (rec.windows / w.per_cycle) as u32,
        warmup_wall_s: warm.wall_s,
        coupled_wall_s: rec.wall_s,
        wall_s: wall.elapsed().as_secs_f64(),
        site: &site.lesion,
        heart: side.heart.as_ref().and_then(|h| h.last),
    };
    let summary = Summary::from_inputs(input);
    let waveform = Waveform::new(
        &rec.t[last..],
        &rec.p_a[last..],
        &rec.p_d[last..],
        &rec.q[last..],
    );
    if let Some(HeartDrive {
        inlet: HeartKind::Remote { heart, .. },
        ..
    }) = side.heart
    {
        heart.link.close()?;
    }
    Ok((summary, waveform))
}
