//! Driving one live participant from a recorded run (`hemocosim replay RUN.mcap --drive`): the
//! regression test of a changed model against an old run.
//!
//! The stages:
//! 1. the recording is opened ([`RecordedRun::open`] refuses another wire schema version); the
//!    scenario comes from its `run_config` metadata, or from the caller (a changed model);
//! 2. a [`RecordedPartner`] link stands in for the other participant: it serves the partner's
//!    recorded messages in file order — for a driven `local2d` the recorded
//!    [`InterfaceState`]s (implicit iterations and [`flags::RESTORED`](crate::msgs::flags)
//!    included), for a driven `net1d` the recorded [`LesionResponse`] to each (step, iteration)
//!    the live side asks about — and compares every message the live side sends with the one
//!    recorded at the same place;
//! 3. the live participant runs its ordinary loop ([`run_local2d`] / [`run_net1d`]) over that
//!    link, recorded to `DIR/run.mcap`: the code of a live run, not a copy of it;
//! 4. [`DriveReport`] (`DIR/summary.json`): `max_abs_diff` per field and overall between the new
//!    outputs and the recorded ones — exactly 0 for an unchanged solver, because no numerical
//!    decision of either loop depends on timing and messages decode bit for bit.
//!
//! When the recording ends early (a damaged file, or a live side that asks for an exchange the
//! recording does not have) the partner is reported lost at that point: the live participant
//! stops there, the new recording is finalised, and the report says where and why.

use crate::cosim::{self, CosimError, Net1dOptions, Scenario, ScenarioError};
use crate::msgs::{
    CouplingIteration, HeartLoad, HeartOutput, InterfaceState, LesionResponse, Message,
    Participant, RunHeader, RunId, StepTiming, Topic,
};
use crate::record::reader::{ReadError, RecordedRun};
use crate::record::{RecordError, Recorder, RecorderOptions, RecordingLink, META_CONFIG};
use crate::transport::{Envelope, Link, LinkError, LinkOptions, PartnerStatus};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, VecDeque};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// Which participant runs live.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Driven {
    /// The 2D lesion model, fed the recorded interface states.
    Local2d,
    /// The 1D network, fed the recorded lesion responses as the 2D side's answers.
    Net1d,
}

impl Driven {
    /// The name on the command line and in the report.
    pub fn name(self) -> &'static str {
        self.participant().name()
    }

    /// The participant.
    pub fn participant(self) -> Participant {
        match self {
            Driven::Local2d => Participant::Local2d,
            Driven::Net1d => Participant::Net1d,
        }
    }

    /// The recorded partner.
    pub fn partner(self) -> Participant {
        match self {
            Driven::Local2d => Participant::Net1d,
            Driven::Net1d => Participant::Local2d,
        }
    }
}

/// Why a drive could not run.
#[derive(Debug, thiserror::Error)]
pub enum DriveError {
    /// The recording could not be read (or has another schema version).
    #[error(transparent)]
    Read(#[from] ReadError),
    /// The recording lacks something the drive needs.
    #[error("{path}: {detail}")]
    Recording {
        /// The recording.
        path: PathBuf,
        /// What is missing or wrong.
        detail: String,
    },
    /// The recorded (or given) scenario is invalid.
    #[error("the scenario of the drive: {0}")]
    Scenario(#[from] ScenarioError),
    /// The live participant failed for a reason of its own (not the end of the recording).
    #[error("the live {driven} failed: {source}")]
    Live {
        /// Who.
        driven: &'static str,
        /// Its error.
        source: CosimError,
    },
    /// The output could not be written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The new recording could not be written.
    #[error(transparent)]
    Record(#[from] RecordError),
}

/// How to drive.
#[derive(Debug, Clone)]
pub struct DriveOptions {
    /// Which participant runs live.
    pub driven: Driven,
    /// Output folder: `run.mcap` and `summary.json`.
    pub out_dir: PathBuf,
    /// The live model's scenario instead of the recorded one (a changed model). Its coupling
    /// windows and scheme should be the recorded ones, or the exchanges no longer line up.
    pub scenario: Option<Scenario>,
}

/// The largest difference of one field [field unit].
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct FieldDiff {
    /// max |new − recorded| over the compared messages.
    pub max_abs_diff: f64,
    /// Messages compared.
    pub compared: u64,
}

/// The result of a drive (`DIR/summary.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DriveReport {
    /// The recording driven from.
    pub recording: PathBuf,
    /// Which participant ran live.
    pub driven: Driven,
    /// Whether the scenario was the recorded one (`false`: a changed model was given).
    pub recorded_scenario: bool,
    /// Overall max |new − recorded| over every compared field [Pa, m³/s, s, … as each field].
    pub max_abs_diff: f64,
    /// Per `Type.field`.
    pub max_abs_diff_by_field: BTreeMap<String, FieldDiff>,
    /// Messages of the live side compared with their recorded counterparts.
    pub compared: u64,
    /// Live messages whose step, iteration or flags differ from the recorded ones at the same
    /// place (0 for an unchanged solver).
    pub sequence_mismatches: u64,
    /// Live messages beyond the recorded ones (nothing to compare with).
    pub unmatched: u64,
    /// Whether the live participant ran to the recorded end of the run.
    pub complete: bool,
    /// Where and why the drive stopped early.
    pub stopped: Option<String>,
    /// The damage of the recording, if any.
    pub damage: Option<String>,
    /// The new recording.
    pub new_recording: PathBuf,
}

impl DriveReport {
    /// Writes the report as pretty JSON.
    pub fn write(&self, path: &Path) -> Result<(), DriveError> {
        let text = serde_json::to_string_pretty(self).expect("a report always serialises");
        std::fs::write(path, text + "\n").map_err(|source| DriveError::Io {
            path: path.into(),
            source,
        })
    }
}

/// The compared fields of a message: physical values, and the ids that place it.
trait Compared: Message {
    const N: usize;
    fn values(&self) -> [(&'static str, f64); 7];
    fn ids(&self) -> (u64, u32, u32);
}

impl Compared for InterfaceState {
    const N: usize = 5;
    fn values(&self) -> [(&'static str, f64); 7] {
        [
            ("InterfaceState.time_s", self.time_s),
            ("InterfaceState.dt_s", self.dt_s),
            ("InterfaceState.q_in_m3_s", self.q_in_m3_s),
            ("InterfaceState.p_proximal_pa", self.p_proximal_pa),
            ("InterfaceState.p_distal_pa", self.p_distal_pa),
            ("", 0.0),
            ("", 0.0),
        ]
    }
    fn ids(&self) -> (u64, u32, u32) {
        (self.step, self.iteration, self.flags)
    }
}

impl Compared for LesionResponse {
    const N: usize = 7;
    fn values(&self) -> [(&'static str, f64); 7] {
        [
            ("LesionResponse.time_s", self.time_s),
            ("LesionResponse.p_proximal_pa", self.p_proximal_pa),
            ("LesionResponse.dp_pa", self.dp_pa),
            ("LesionResponse.ddp_dq_pa_s_m3", self.ddp_dq_pa_s_m3),
            ("LesionResponse.p_probe_pa", self.p_probe_pa),
            ("LesionResponse.wss_max_pa", self.wss_max_pa),
            ("LesionResponse.residual", self.residual),
        ]
    }
    fn ids(&self) -> (u64, u32, u32) {
        (self.step, self.iteration, self.flags)
    }
}

impl Compared for CouplingIteration {
    const N: usize = 4;
    fn values(&self) -> [(&'static str, f64); 7] {
        [
            ("CouplingIteration.time_s", self.time_s),
            ("CouplingIteration.residual_q", self.residual_q),
            ("CouplingIteration.residual_p", self.residual_p),
            ("CouplingIteration.omega", self.omega),
            ("", 0.0),
            ("", 0.0),
            ("", 0.0),
        ]
    }
    fn ids(&self) -> (u64, u32, u32) {
        (self.step, self.iteration, self.flags)
    }
}

/// Running comparison of the live side's outputs with the recorded ones.
#[derive(Debug, Default)]
struct Comparison {
    fields: BTreeMap<&'static str, FieldDiff>,
    compared: u64,
    mismatches: u64,
    unmatched: u64,
    /// Where the recorded partner ran out, if it did.
    starved: Option<String>,
}

impl Comparison {
    fn compare<M: Compared>(&mut self, new: &M, recorded: Option<&M>) {
        let Some(old) = recorded else {
            self.unmatched += 1;
            return;
        };
        self.compared += 1;
        if new.ids() != old.ids() {
            self.mismatches += 1;
        }
        for ((name, a), (_, b)) in new.values().into_iter().zip(old.values()).take(M::N) {
            // A field name is a static string: after the first message this never allocates.
            let f = self.fields.entry(name).or_default();
            f.compared += 1;
            let d = (a - b).abs();
            // NaN on one side only is a difference; on both it is not.
            let d = if d.is_nan() {
                if a.is_nan() && b.is_nan() {
                    0.0
                } else {
                    f64::INFINITY
                }
            } else {
                d
            };
            f.max_abs_diff = f.max_abs_diff.max(d);
        }
    }
}

/// The partner's recorded messages, in file order, per topic.
#[derive(Debug, Default)]
struct Served {
    header: Option<RunHeader>,
    states: VecDeque<InterfaceState>,
    responses: Vec<LesionResponse>,
    timings: VecDeque<StepTiming>,
}

/// The driven side's recorded outputs, in file order.
#[derive(Debug, Default)]
struct Expected {
    states: Vec<InterfaceState>,
    responses: Vec<LesionResponse>,
    iterations: Vec<CouplingIteration>,
}

/// A [`Link`] whose partner is a recording: it serves the partner's recorded messages and
/// compares what the live participant sends with what it sent in the recorded run.
#[derive(Debug)]
pub struct RecordedPartner {
    options: LinkOptions,
    served: Served,
    expected: Expected,
    /// Index of the next recorded response to consider (driven net1d).
    response_cursor: usize,
    /// The (step, iteration) of the last state the live net1d sent.
    pending: Option<(u64, u32)>,
    sent: [usize; 3],
    served_states: usize,
    end_note: String,
    log: Arc<Mutex<Comparison>>,
}

impl RecordedPartner {
    fn new(run: &RecordedRun, run_id: RunId, driven: Driven) -> Result<Self, DriveError> {
        let partner = driven.partner();
        let mut served = Served::default();
        let mut expected = Expected::default();
        // Envelopes in file order, whatever the channel.
        let by_channel: BTreeMap<u16, Topic> = run
            .channels
            .values()
            .filter_map(|c| {
                let t = crate::record::replay::topic_of_channel(&c.topic)?;
                (c.schema_name == topic_type_name(t)).then_some((c.id, t))
            })
            .collect();
        for m in &run.messages {
            let Some(&topic) = by_channel.get(&m.channel) else {
                continue;
            };
            let env = Envelope::from_json(topic, &m.data).map_err(|e| DriveError::Recording {
                path: run.path.clone(),
                detail: format!("message {} of channel {}: {e}", m.sequence, m.channel),
            })?;
            match (env, driven) {
                (Envelope::Header(h), _) if h.participant == partner && served.header.is_none() => {
                    served.header = Some(h)
                }
                (Envelope::Interface(s), Driven::Local2d) => served.states.push_back(s),
                (Envelope::Interface(s), Driven::Net1d) => expected.states.push(s),
                (Envelope::Response(r), Driven::Net1d) => served.responses.push(r),
                (Envelope::Response(r), Driven::Local2d) => expected.responses.push(r),
                (Envelope::Iteration(i), Driven::Net1d) => expected.iterations.push(i),
                (Envelope::Timing(t), _) if t.participant == partner => served.timings.push_back(t),
                _ => {}
            }
        }
        if served.header.is_none() {
            return Err(DriveError::Recording {
                path: run.path.clone(),
                detail: format!("no run header of {partner} was recorded"),
            });
        }
        let end_note = match run.damage() {
            Some(d) => format!("the recording is damaged ({d})"),
            None => "the recording ends there".to_string(),
        };
        Ok(Self {
            options: LinkOptions::new(run_id, driven.participant(), partner),
            served,
            expected,
            response_cursor: 0,
            pending: None,
            sent: [0; 3],
            served_states: 0,
            end_note,
            log: Arc::new(Mutex::new(Comparison::default())),
        })
    }

    fn starve(&mut self, what: String) {
        let mut log = self.log.lock().expect("comparison lock");
        if log.starved.is_none() {
            log.starved = Some(what);
        }
    }
}

fn topic_type_name(t: Topic) -> &'static str {
    match t {
        Topic::Interface => InterfaceState::TYPE_NAME,
        Topic::Response => LesionResponse::TYPE_NAME,
        Topic::Header => RunHeader::TYPE_NAME,
        Topic::Iteration => CouplingIteration::TYPE_NAME,
        Topic::Timing => StepTiming::TYPE_NAME,
        Topic::HeartLoad => HeartLoad::TYPE_NAME,
        Topic::HeartOutput => HeartOutput::TYPE_NAME,
    }
}

impl Link for RecordedPartner {
    fn backend(&self) -> &'static str {
        "recording"
    }

    fn options(&self) -> &LinkOptions {
        &self.options
    }

    fn send<M: Message>(&mut self, msg: &M) -> Result<(), LinkError> {
        let mut log = self.log.lock().expect("comparison lock");
        match Envelope::wrap(msg) {
            Envelope::Interface(s) => {
                self.pending = Some((s.step, s.iteration));
                log.compare(&s, self.expected.states.get(self.sent[0]));
                self.sent[0] += 1;
            }
            Envelope::Response(r) => {
                log.compare(&r, self.expected.responses.get(self.sent[1]));
                self.sent[1] += 1;
            }
            Envelope::Iteration(i) => {
                log.compare(&i, self.expected.iterations.get(self.sent[2]));
                self.sent[2] += 1;
            }
            // Headers, heartbeats and timings depend on the wall clock: not compared. The heart
            // travels on a link of its own, never on this one.
            Envelope::Header(_)
            | Envelope::Timing(_)
            | Envelope::HeartLoad(_)
            | Envelope::HeartOutput(_) => {}
        }
        Ok(())
    }

    fn try_recv<M: Message>(&mut self) -> Result<Option<M>, LinkError> {
        let env = match M::TOPIC {
            Topic::Header => self.served.header.take().map(Envelope::Header),
            Topic::Timing => self.served.timings.pop_front().map(Envelope::Timing),
            Topic::Iteration | Topic::HeartLoad | Topic::HeartOutput => None,
            Topic::Interface => match self.served.states.pop_front() {
                Some(s) => {
                    self.served_states += 1;
                    Some(Envelope::Interface(s))
                }
                None => {
                    let note = format!(
                        "no recorded InterfaceState after the {} served: {}",
                        self.served_states, self.end_note
                    );
                    self.starve(note);
                    None
                }
            },
            Topic::Response => {
                let Some((step, iteration)) = self.pending else {
                    return Ok(None);
                };
                let found = self.served.responses[self.response_cursor..]
                    .iter()
                    .position(|r| r.step == step && r.iteration == iteration);
                match found {
                    Some(k) => {
                        let r = self.served.responses[self.response_cursor + k];
                        self.response_cursor += k + 1;
                        self.pending = None;
                        Some(Envelope::Response(r))
                    }
                    None => {
                        let note = format!(
                            "no recorded LesionResponse to step {step} iteration {iteration}: {}",
                            if self.response_cursor >= self.served.responses.len() {
                                self.end_note.clone()
                            } else {
                                "the live 1D side has left the recorded exchanges".to_string()
                            }
                        );
                        self.starve(note);
                        None
                    }
                }
            }
        };
        Ok(env.and_then(|e| e.get::<M>()))
    }

    fn wait(&mut self, _timeout: Duration) -> Result<(), LinkError> {
        // Everything the recording holds is already here: waiting brings nothing new.
        Ok(())
    }

    fn partner_status(&mut self) -> PartnerStatus {
        match &self.log.lock().expect("comparison lock").starved {
            Some(why) => PartnerStatus::Lost(why.clone()),
            None => PartnerStatus::Alive,
        }
    }

    fn spin_budget(&self) -> Duration {
        Duration::ZERO
    }

    fn close(self) -> Result<(), LinkError> {
        Ok(())
    }
}

/// The scenario recorded in `run`'s `run_config` metadata.
pub fn recorded_scenario(run: &RecordedRun) -> Result<Scenario, DriveError> {
    let text = run
        .metadata
        .get(META_CONFIG)
        .and_then(|m| m.get("scenario"))
        .ok_or_else(|| DriveError::Recording {
            path: run.path.clone(),
            detail: format!("no '{META_CONFIG}' metadata with a 'scenario' (not a coupled run?)"),
        })?;
    let s = Scenario::parse(text)?;
    s.validate()?;
    Ok(s)
}

/// Drives `opts.driven` live from the recording at `path`; writes `out_dir/run.mcap` and
/// `out_dir/summary.json` and returns the report. A recording that ends early is not an error:
/// the report says where the drive stopped (`complete == false`).
pub fn drive(path: &Path, opts: &DriveOptions) -> Result<DriveReport, DriveError> {
    let run = RecordedRun::open(path)?;
    let recorded = recorded_scenario(&run)?;
    let s = match &opts.scenario {
        Some(s) => {
            s.validate()?;
            s.clone()
        }
        None => recorded.clone(),
    };
    let run_id = run
        .run_id()
        .and_then(|id| RunId::new(id).ok())
        .ok_or_else(|| DriveError::Recording {
            path: run.path.clone(),
            detail: "no valid run id in the metadata".into(),
        })?;
    let link = RecordedPartner::new(&run, run_id, opts.driven)?;
    let log = link.log.clone();
    std::fs::create_dir_all(&opts.out_dir).map_err(|source| DriveError::Io {
        path: opts.out_dir.clone(),
        source,
    })?;
    let stop = AtomicBool::new(false);
    let new_mcap = opts.out_dir.join("run.mcap");
    let result = match opts.driven {
        Driven::Local2d => {
            let config = BTreeMap::from([
                ("scenario".to_string(), s.to_toml()),
                ("transport".to_string(), "recording".to_string()),
                ("driven".to_string(), opts.driven.name().to_string()),
                ("driven_from".to_string(), path.display().to_string()),
                (
                    "recorded_by".to_string(),
                    Participant::Local2d.name().to_string(),
                ),
            ]);
            let recorder =
                Recorder::create(&new_mcap, &run_id, &config, &RecorderOptions::default())?;
            cosim::run_local2d(RecordingLink::new(link, recorder), &s, &stop).map(|_| ())
        }
        Driven::Net1d => {
            // A heart participant of the recorded run is not replayed: the driven 1D side runs
            // the same heart in its own process, which gives the heart participant's numbers
            // bit for bit (`cosim::heart`).
            let mut s = s.clone();
            s.inlet.process = false;
            let r = cosim::run_net1d(link, &s, &Net1dOptions::new(&opts.out_dir)).map(|_| ());
            // The live 1D side's own summary (FFR, iFR, …) stays beside the drive report.
            let own = opts.out_dir.join("summary.json");
            if own.exists() {
                let to = opts.out_dir.join("net1d_summary.json");
                std::fs::rename(&own, &to).map_err(|source| DriveError::Io { path: to, source })?;
            }
            r
        }
    };
    let log = std::mem::take(&mut *log.lock().expect("comparison lock"));
    let stopped = match result {
        Ok(()) => None,
        Err(e) if e.is_partner_lost() && log.starved.is_some() => log.starved.clone(),
        Err(source) => {
            return Err(DriveError::Live {
                driven: opts.driven.name(),
                source,
            })
        }
    };
    let by_field: BTreeMap<String, FieldDiff> = log
        .fields
        .iter()
        .map(|(k, v)| ((*k).to_string(), *v))
        .collect();
    let report = DriveReport {
        recording: path.into(),
        driven: opts.driven,
        recorded_scenario: s == recorded,
        max_abs_diff: by_field
            .values()
            .map(|f| f.max_abs_diff)
            .fold(0.0, f64::max),
        max_abs_diff_by_field: by_field,
        compared: log.compared,
        sequence_mismatches: log.mismatches,
        unmatched: log.unmatched,
        complete: stopped.is_none(),
        stopped,
        damage: run.damage().map(|d| d.to_string()),
        new_recording: new_mcap,
    };
    report.write(&opts.out_dir.join("summary.json"))?;
    Ok(report)
}
