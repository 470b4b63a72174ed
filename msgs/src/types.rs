//! The message types. Field order is chosen so that `#[repr(C)]` needs no hidden padding.

use crate::{Message, RunId, Topic};
use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Bit flags carried in the `flags` fields.
pub mod flags {
    /// [`InterfaceState`](crate::InterfaceState): this is the last iteration of the window
    /// (the sender accepts the step); [`LesionResponse`](crate::LesionResponse): the 2D solver
    /// converged for this state.
    pub const CONVERGED: u32 = 1 << 0;
    /// The sender stops after this message (normal end of run).
    pub const FINAL: u32 = 1 << 1;
    /// The sender restored its checkpoint before this message (implicit coupling, new iteration).
    pub const RESTORED: u32 = 1 << 2;
    /// One-way coupling: the 1D side does not use the response.
    pub const ONE_WAY: u32 = 1 << 3;
    /// [`HeartLoad`](crate::HeartLoad): before stepping, keep the answer to the previous load
    /// as the heart's state (the 1D side accepted it).
    pub const COMMIT: u32 = 1 << 4;
    /// [`HeartLoad`](crate::HeartLoad): after any commit and before stepping, save the heart's
    /// state as the checkpoint that a later [`RESTORED`] returns to.
    pub const CHECKPOINT: u32 = 1 << 5;
}

/// 1D → 2D: the state of the 1D network at the lesion interface, one per coupling step and
/// implicit iteration.
#[repr(C)]
#[derive(
    Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema, ZeroCopySend,
)]
#[type_name("hemocosim::InterfaceState")]
#[serde(deny_unknown_fields)]
pub struct InterfaceState {
    /// Coupling step index, from 0.
    pub step: u64,
    /// Time at the end of the coupling window [s].
    pub time_s: f64,
    /// Coupling window length [s].
    pub dt_s: f64,
    /// Volume flow into the lesion at the proximal interface [m³/s].
    pub q_in_m3_s: f64,
    /// Pressure at the proximal interface, the 1D side's estimate [Pa].
    pub p_proximal_pa: f64,
    /// Pressure at the distal interface (the 2D model's outlet pressure) [Pa].
    pub p_distal_pa: f64,
    /// Implicit-iteration index within the window, from 0 (always 0 for explicit coupling).
    pub iteration: u32,
    /// Bit set of [`flags`].
    pub flags: u32,
}

/// 2D → 1D: the lesion's answer to one [`InterfaceState`].
#[repr(C)]
#[derive(
    Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema, ZeroCopySend,
)]
#[type_name("hemocosim::LesionResponse")]
#[serde(deny_unknown_fields)]
pub struct LesionResponse {
    /// Coupling step index this answers.
    pub step: u64,
    /// Time at the end of the coupling window [s].
    pub time_s: f64,
    /// Implicit-iteration index this answers.
    pub iteration: u32,
    /// Bit set of [`flags`]; [`flags::CONVERGED`] when the 2D solve converged.
    pub flags: u32,
    /// Area-averaged pressure at the proximal interface (2D inlet) [Pa].
    pub p_proximal_pa: f64,
    /// Pressure drop across the lesion, proximal minus distal, area-averaged [Pa].
    pub dp_pa: f64,
    /// Derivative of the pressure drop with respect to the flow, ∂ΔP/∂Q [Pa·s/m³].
    pub ddp_dq_pa_s_m3: f64,
    /// Pressure at the distal probe past the recirculation zone [Pa].
    pub p_probe_pa: f64,
    /// Largest wall shear stress magnitude along the lesion wall [Pa].
    pub wss_max_pa: f64,
    /// Final nonlinear residual of the 2D solve (relative, dimensionless).
    pub residual: f64,
}

/// 1D → heart: the aortic root that the 1D inlet presents for one 1D time step, as the linear
/// relation P_ao = p0 + z·Q_av at the new time level; one per step and interface iteration.
///
/// The heart answers every load with one [`HeartOutput`]: it steps from its committed state
/// (never from an uncommitted answer) by `dt_s` against the load, and keeps the result only
/// when a later load carries [`flags::COMMIT`]. Flags, applied in this order before stepping:
/// [`flags::RESTORED`] (return to the checkpoint, drop any uncommitted answer) or
/// [`flags::COMMIT`] (keep the answer to the previous load); then [`flags::CHECKPOINT`] (save
/// the state); [`flags::FINAL`] (answer with the committed state without stepping, then stop).
#[repr(C)]
#[derive(
    Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema, ZeroCopySend,
)]
#[type_name("hemocosim::HeartLoad")]
#[serde(deny_unknown_fields)]
pub struct HeartLoad {
    /// 1D time-step index, from 0 (warm-up steps included); the same for every iteration of
    /// one step.
    pub step: u64,
    /// 1D time at the end of the step (the new level) [s].
    pub time_s: f64,
    /// Length of the step [s], > 0.
    pub dt_s: f64,
    /// Aortic-root pressure at zero flow of the linearised load, p0 [Pa].
    pub p0_pa: f64,
    /// Load impedance z = ∂P_ao/∂Q_av [Pa·s/m³], ≥ 0 (ρc²/(A(u + c)) of the 1D inlet).
    pub z_pa_s_m3: f64,
    /// Interface iteration within the step, from 0.
    pub iteration: u32,
    /// Bit set of [`flags`]: [`flags::COMMIT`], [`flags::CHECKPOINT`], [`flags::RESTORED`],
    /// [`flags::FINAL`].
    pub flags: u32,
}

/// Heart → 1D: the heart's answer to one [`HeartLoad`], at the new time level.
#[repr(C)]
#[derive(
    Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema, ZeroCopySend,
)]
#[type_name("hemocosim::HeartOutput")]
#[serde(deny_unknown_fields)]
pub struct HeartOutput {
    /// The load's step index.
    pub step: u64,
    /// The heart's time at the new level [s].
    pub time_s: f64,
    /// Aortic-valve flow into the aortic root Q_av [m³/s] (the 1D inlet flow).
    pub q_av_m3_s: f64,
    /// Aortic-root pressure P_ao = p0 + z·Q_av [Pa].
    pub p_ao_pa: f64,
    /// Left-ventricular pressure P_lv [Pa] (drives the coronary intramyocardial pressure).
    pub p_lv_pa: f64,
    /// Mitral-valve flow Q_mv [m³/s].
    pub q_mv_m3_s: f64,
    /// Left-ventricular volume V_lv [m³].
    pub v_lv_m3: f64,
    /// The load's iteration index.
    pub iteration: u32,
    /// Bit set of [`flags`]: [`flags::FINAL`] on the answer to the final load.
    pub flags: u32,
}

/// Which program a message comes from.
#[repr(C)]
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Hash,
    Default,
    Serialize,
    Deserialize,
    JsonSchema,
    ZeroCopySend,
)]
#[type_name("hemocosim::Participant")]
#[serde(rename_all = "kebab-case")]
pub enum Participant {
    /// The 1D arterial network.
    #[default]
    Net1d,
    /// The 2D axisymmetric lesion model.
    Local2d,
    /// A lumped heart model.
    Heart,
    /// The supervisor (`hemocosim run`).
    Supervisor,
    /// The MCAP recorder.
    Recorder,
    /// MCAP replay.
    Replay,
}

impl Participant {
    /// The participant's name as it appears on the command line and in messages.
    pub const fn name(self) -> &'static str {
        match self {
            Participant::Net1d => "net1d",
            Participant::Local2d => "local2d",
            Participant::Heart => "heart",
            Participant::Supervisor => "supervisor",
            Participant::Recorder => "recorder",
            Participant::Replay => "replay",
        }
    }
}

impl std::fmt::Display for Participant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Run header (beat 0) and heartbeat (beat ≥ 1) of a participant.
#[repr(C)]
#[derive(
    Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema, ZeroCopySend,
)]
#[type_name("hemocosim::RunHeader")]
#[serde(deny_unknown_fields)]
pub struct RunHeader {
    /// Wall clock at sending, nanoseconds since the Unix epoch.
    pub wall_clock_unix_ns: u64,
    /// Heartbeat counter: 0 for the run header, then 1, 2, …
    pub beat: u64,
    /// [`SCHEMA_VERSION`](crate::SCHEMA_VERSION) of the sender.
    pub schema_version: u32,
    /// Operating-system process id of the sender.
    pub pid: u32,
    /// Who sends.
    pub participant: Participant,
    /// The run this belongs to.
    pub run_id: RunId,
}

/// One implicit-coupling iteration: residuals and the relaxation used.
#[repr(C)]
#[derive(
    Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema, ZeroCopySend,
)]
#[type_name("hemocosim::CouplingIteration")]
#[serde(deny_unknown_fields)]
pub struct CouplingIteration {
    /// Coupling step index.
    pub step: u64,
    /// Time at the end of the coupling window [s].
    pub time_s: f64,
    /// Relative residual of the interface flow (dimensionless).
    pub residual_q: f64,
    /// Relative residual of the interface pressure (dimensionless).
    pub residual_p: f64,
    /// Relaxation factor applied in this iteration (dimensionless).
    pub omega: f64,
    /// Iteration index within the window, from 0.
    pub iteration: u32,
    /// Bit set of [`flags`]; [`flags::CONVERGED`] on the accepted iteration.
    pub flags: u32,
}

/// Wall-clock cost of one coupling step in one participant.
#[repr(C)]
#[derive(
    Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema, ZeroCopySend,
)]
#[type_name("hemocosim::StepTiming")]
#[serde(deny_unknown_fields)]
pub struct StepTiming {
    /// Coupling step index.
    pub step: u64,
    /// Time spent in the participant's own solver [ns].
    pub solve_ns: u64,
    /// Time spent waiting for and exchanging messages [ns].
    pub exchange_ns: u64,
    /// Implicit iterations used in the window (1 for explicit coupling).
    pub iterations: u32,
    /// Who measured.
    pub participant: Participant,
}

macro_rules! message {
    ($t:ty, $name:literal, $topic:expr) => {
        impl Message for $t {
            const TYPE_NAME: &'static str = $name;
            const TOPIC: Topic = $topic;
        }
    };
}

message!(
    InterfaceState,
    "hemocosim::InterfaceState",
    Topic::Interface
);
message!(LesionResponse, "hemocosim::LesionResponse", Topic::Response);
message!(RunHeader, "hemocosim::RunHeader", Topic::Header);
message!(
    CouplingIteration,
    "hemocosim::CouplingIteration",
    Topic::Iteration
);
message!(StepTiming, "hemocosim::StepTiming", Topic::Timing);
message!(HeartLoad, "hemocosim::HeartLoad", Topic::HeartLoad);
message!(HeartOutput, "hemocosim::HeartOutput", Topic::HeartOutput);

impl RunHeader {
    /// A header for `participant` in `run_id`, stamped now.
    pub fn now(run_id: RunId, participant: Participant, beat: u64) -> Self {
        let wall = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos() as u64)
            .unwrap_or(0);
        Self {
            wall_clock_unix_ns: wall,
            beat,
            schema_version: crate::SCHEMA_VERSION,
            pid: std::process::id(),
            participant,
            run_id,
        }
    }
}
