//! Replaying a recorded run: republishing its messages on the bus with the recorded timing,
//! and exporting them as CSV.
//!
//! The stages, whatever the use:
//! 1. **read** — [`RecordedRun::open`] refuses a file of another wire schema version and reads a
//!    damaged file up to the damage;
//! 2. **select** — [`ReplayPlan::new`] keeps the channels whose topic matches the
//!    [`ReplayOptions::topics`] globs and none of the [`ReplayOptions::exclude`] globs, and the
//!    messages whose log time lies in the window [`start_s`, `end_s`] (seconds after the first
//!    message of the file); it decodes each into its `msgs` type once, in log-time order, with its
//!    due offset from the start of the window;
//! 3. **publish** — [`replay`] announces the replayer as [`Participant::Replay`] (a run header,
//!    beat 0), then sends each message on its topic when it is due: at
//!    `pass start + offset / rate`, or at once with [`Rate::Max`]. It sleeps until shortly before
//!    the due time and yields the core for the last [`SPIN`], so it never busy-waits long. With
//!    [`ReplayOptions::looping`] it starts over until the stop flag is raised; at the end it keeps
//!    the link open for [`ReplayOptions::linger`] (or until the partner leaves) so that
//!    subscribers can take the last messages;
//! 4. **export** — [`export_csv`] writes one CSV per selected channel instead;
//!
//! Driving one participant live against the other's recorded messages (`--drive`) is the
//! co-simulation's: `cosim::drive`, next to the participants it runs.
//!
//! # Who receives a replay
//! The replayer is a [`Link`] user like any participant: it opens its link as
//! [`Participant::Replay`] with the participant it addresses as partner (that participant's
//! iceoryx2 wake-up event is notified after each message; its liveness is watched). A live
//! subscriber opens its own link as itself (e.g. [`Participant::Local2d`] to be fed interface
//! states) with [`Participant::Replay`] as partner: it then receives every replayed message,
//! sees the replayer's run header, and sees it leave when the replay ends. Both sides may call
//! [`Link::handshake`] first ([`ReplayOptions::handshake`]) so that no message is sent before
//! the subscriber listens.
//!
//! Recorded run headers are republished with the run id of the replay's link (so that
//! `--run-id` can move a replay to another run without the receivers refusing the headers); a
//! `Link` user only accepts run headers from its own partner, so it sees them only when its
//! partner is the recorded participant. Every other message is sent exactly as recorded: the
//! JSON in the file decodes bit for bit into the `msgs` type.

use super::{Damage, ReadError, RecordedRun};
use crate::msgs::{Participant, RunHeader, Topic};
use crate::transport::{topic_index, Envelope, Link, LinkError, PartnerStatus};
use serde::de::{MapAccess, Visitor};
use std::fmt;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// The last stretch before a message's due time that the replayer waits by yielding the core
/// instead of sleeping [s]: sleeps overshoot by up to a scheduler tick, yields do not.
pub const SPIN: Duration = Duration::from_micros(500);

/// Longest single sleep of the replayer [s], so that the stop flag is seen within this time.
pub const STOP_POLL: Duration = Duration::from_millis(50);

/// Why a replay or an export failed.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// The recording could not be read (or has another schema version).
    #[error(transparent)]
    Read(#[from] ReadError),
    /// An option is out of range.
    #[error("replay option {field}: {why}")]
    Invalid {
        /// The option.
        field: &'static str,
        /// The broken constraint.
        why: String,
    },
    /// A recorded message does not decode as the type of its channel.
    #[error("message {sequence} on {channel} is not a valid {type_name}: {detail}")]
    Decode {
        /// The channel's topic.
        channel: String,
        /// The message's sequence number.
        sequence: u32,
        /// The channel's message type.
        type_name: String,
        /// The decoder's message.
        detail: String,
    },
    /// Publishing on the bus failed.
    #[error("replay on {backend} failed after {published} messages: {source}")]
    Link {
        /// The transport.
        backend: &'static str,
        /// Messages published before the failure.
        published: u64,
        /// The transport's error.
        #[source]
        source: LinkError,
    },
    /// A CSV file could not be written.
    #[error("could not write {path}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
}

/// Replay speed.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Rate {
    /// As fast as the transport takes the messages: no waiting between them.
    Max,
    /// Recorded time divided by this factor: 1 is real time, 2 twice as fast. Range: finite, > 0.
    Factor(f64),
}

impl Default for Rate {
    fn default() -> Self {
        Rate::Factor(1.0)
    }
}

impl std::str::FromStr for Rate {
    type Err = ReplayError;

    /// `max`, or a positive number such as `1`, `0.5`, `10`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        if s.eq_ignore_ascii_case("max") {
            return Ok(Rate::Max);
        }
        let x: f64 = s.parse().map_err(|_| ReplayError::Invalid {
            field: "rate",
            why: format!("must be a positive number or 'max', got {s:?}"),
        })?;
        let rate = Rate::Factor(x);
        rate.validate()?;
        Ok(rate)
    }
}

impl fmt::Display for Rate {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Rate::Max => f.write_str("max"),
            Rate::Factor(x) => write!(f, "{x}"),
        }
    }
}

impl Rate {
    fn validate(&self) -> Result<(), ReplayError> {
        match *self {
            Rate::Factor(x) if !(x.is_finite() && x > 0.0) => Err(ReplayError::Invalid {
                field: "rate",
                why: format!("must be a finite number > 0 or 'max', got {x}"),
            }),
            _ => Ok(()),
        }
    }
}

/// What to replay and how.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReplayOptions {
    /// Replay speed; default real time.
    pub rate: Rate,
    /// Start of the window [s after the first message of the file]; ≥ 0. Default: the first
    /// message. The due time of a message is counted from here.
    pub start_s: Option<f64>,
    /// End of the window, inclusive [s after the first message of the file]; ≥ `start_s`.
    /// Default: the last message.
    pub end_s: Option<f64>,
    /// Channels to keep: globs on the topic name (`*` any run of characters, `?` one), matched
    /// against the full name `hemocosim/<run id>/<topic>` or its last part `<topic>`.
    /// Empty keeps every channel.
    pub topics: Vec<String>,
    /// Channels to drop, same globs; applied after `topics`.
    pub exclude: Vec<String>,
    /// Start over after the last message, until the stop flag is raised.
    pub looping: bool,
    /// Before the first message, wait at most this long for the partner's run header
    /// ([`Link::handshake`]) [s]; range 0.01–3600 s. Default: start at once.
    pub handshake: Option<Duration>,
    /// After the last message, keep the link open this long so that subscribers can take what
    /// was sent (an iceoryx2 subscriber loses the samples of a publisher that has gone, a zenoh
    /// session may drop what is still queued) [s]; ends early when the partner leaves. Range
    /// 0–600 s; default 0 (the caller keeps the link open).
    pub linger: Duration,
}

impl ReplayOptions {
    /// Checks every field; the error names the field and the broken constraint.
    pub fn validate(&self) -> Result<(), ReplayError> {
        self.rate.validate()?;
        let bad = |field, why: String| Err(ReplayError::Invalid { field, why });
        if let Some(s) = self.start_s {
            if !(s.is_finite() && s >= 0.0) {
                return bad("start", format!("must be a finite time >= 0 s, got {s}"));
            }
        }
        if let Some(e) = self.end_s {
            if !(e.is_finite() && e >= 0.0) {
                return bad("end", format!("must be a finite time >= 0 s, got {e}"));
            }
            let s = self.start_s.unwrap_or(0.0);
            if e < s {
                return bad(
                    "end",
                    format!("must not be before start ({s} s), got {e} s"),
                );
            }
        }
        for (field, globs) in [("topics", &self.topics), ("exclude", &self.exclude)] {
            if let Some(g) = globs.iter().find(|g| g.is_empty()) {
                return bad(field, format!("a glob must not be empty, got {g:?}"));
            }
        }
        if let Some(h) = self.handshake {
            let s = h.as_secs_f64();
            if !(0.01..=3600.0).contains(&s) {
                return bad("handshake", format!("must be 0.01 to 3600 s, got {s} s"));
            }
        }
        if self.linger > Duration::from_secs(600) {
            let s = self.linger.as_secs_f64();
            return bad("linger", format!("must be 0 to 600 s, got {s} s"));
        }
        Ok(())
    }
}

/// Whether `name` matches `glob`: `*` matches any run of characters (including `/`), `?` one
/// character, everything else itself.
pub fn glob_match(glob: &str, name: &str) -> bool {
    let g: Vec<char> = glob.chars().collect();
    let n: Vec<char> = name.chars().collect();
    // Iterative matcher with one backtrack point (the last `*`): linear in practice.
    let (mut gi, mut ni) = (0, 0);
    let mut star: Option<(usize, usize)> = None;
    while ni < n.len() {
        if gi < g.len() && (g[gi] == '?' || (g[gi] != '*' && g[gi] == n[ni])) {
            gi += 1;
            ni += 1;
        } else if gi < g.len() && g[gi] == '*' {
            star = Some((gi, ni));
            gi += 1;
        } else if let Some((sg, sn)) = star {
            gi = sg + 1;
            ni = sn + 1;
            star = Some((sg, sn + 1));
        } else {
            return false;
        }
    }
    g[gi..].iter().all(|&c| c == '*')
}

fn topic_matches(glob: &str, topic_name: &str) -> bool {
    let last = topic_name.rsplit('/').next().unwrap_or(topic_name);
    glob_match(glob, topic_name) || glob_match(glob, last)
}

/// The contract topic of a recorded channel name `hemocosim/<run id>/<topic>`.
pub fn topic_of_channel(name: &str) -> Option<Topic> {
    let last = name.rsplit('/').next()?;
    Topic::ALL.into_iter().find(|t| t.name() == last)
}

/// One message of a plan, decoded.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannedMessage {
    /// Channel id in the file.
    pub channel: u16,
    /// Sequence number within the channel.
    pub sequence: u32,
    /// When it was recorded [ns since the Unix epoch].
    pub log_time_ns: u64,
    /// When it was published [ns since the Unix epoch].
    pub publish_time_ns: u64,
    /// Due time after the start of the window, in recorded time [ns].
    pub offset_ns: u64,
    /// The message.
    pub message: Envelope,
}

/// A selected channel of a plan.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PlannedChannel {
    /// Channel id in the file.
    pub id: u16,
    /// Topic name in the file.
    pub name: String,
    /// The contract topic.
    pub topic: Topic,
    /// Messages of this channel in the plan.
    pub count: u64,
}

/// The selected messages of a recording, decoded, in log-time order, with their due offsets.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayPlan {
    /// The file.
    pub path: PathBuf,
    /// The messages to publish.
    pub messages: Vec<PlannedMessage>,
    /// The selected channels, by id.
    pub channels: Vec<PlannedChannel>,
    /// Channels left out: topic name and why ("excluded", "not selected", "not a hemocosim
    /// topic").
    pub skipped: Vec<(String, &'static str)>,
    /// Log time of the first message of the file [ns since the Unix epoch]; 0 if none.
    pub first_log_time_ns: u64,
    /// Start of the window [ns since the Unix epoch].
    pub window_start_ns: u64,
    /// Where reading the file stopped early, if it did: the plan holds what came before.
    pub damage: Option<Damage>,
}

impl ReplayPlan {
    /// Selects and decodes the messages of `run` that `options` keep.
    pub fn new(run: &RecordedRun, options: &ReplayOptions) -> Result<Self, ReplayError> {
        options.validate()?;
        let mut channels = Vec::new();
        let mut skipped = Vec::new();
        for c in run.channels.values() {
            let keep = options.topics.is_empty()
                || options.topics.iter().any(|g| topic_matches(g, &c.topic));
            let drop = options.exclude.iter().any(|g| topic_matches(g, &c.topic));
            match topic_of_channel(&c.topic) {
                None => skipped.push((c.topic.clone(), "not a hemocosim topic")),
                Some(_) if !keep => skipped.push((c.topic.clone(), "not selected")),
                Some(_) if drop => skipped.push((c.topic.clone(), "excluded")),
                Some(topic) => channels.push(PlannedChannel {
                    id: c.id,
                    name: c.topic.clone(),
                    topic,
                    count: 0,
                }),
            }
        }
        let first = run
            .messages
            .iter()
            .map(|m| m.log_time_ns)
            .min()
            .unwrap_or(0);
        let to_ns = |s: f64| (s * 1e9).round() as u64;
        let window_start = first.saturating_add(options.start_s.map_or(0, to_ns));
        let window_end = options
            .end_s
            .map_or(u64::MAX, |e| first.saturating_add(to_ns(e)));

        let mut messages = Vec::new();
        for m in &run.messages {
            if m.log_time_ns < window_start || m.log_time_ns > window_end {
                continue;
            }
            let Some(ch) = channels.iter_mut().find(|c| c.id == m.channel) else {
                continue;
            };
            let message =
                Envelope::from_json(ch.topic, &m.data).map_err(|e| ReplayError::Decode {
                    channel: ch.name.clone(),
                    sequence: m.sequence,
                    type_name: run
                        .channels
                        .get(&m.channel)
                        .map(|c| c.schema_name.clone())
                        .unwrap_or_default(),
                    detail: match e {
                        LinkError::Codec { detail, .. } => detail,
                        e => e.to_string(),
                    },
                })?;
            ch.count += 1;
            messages.push(PlannedMessage {
                channel: m.channel,
                sequence: m.sequence,
                log_time_ns: m.log_time_ns,
                publish_time_ns: m.publish_time_ns,
                offset_ns: m.log_time_ns - window_start,
                message,
            });
        }
        // Publish in log-time order; messages logged at the same instant keep the file order.
        messages.sort_by_key(|m| m.log_time_ns);
        Ok(Self {
            path: run.path.clone(),
            messages,
            channels,
            skipped,
            first_log_time_ns: first,
            window_start_ns: window_start,
            damage: run.damage.clone(),
        })
    }

    /// Recorded time from the start of the window to the last selected message [ns].
    pub fn span_ns(&self) -> u64 {
        self.messages.last().map_or(0, |m| m.offset_ns)
    }

    /// Selected messages per topic, in [`Topic::ALL`] order.
    pub fn counts(&self) -> [u64; Topic::ALL.len()] {
        let mut counts = [0; Topic::ALL.len()];
        for m in &self.messages {
            counts[topic_index(m.message.topic())] += 1;
        }
        counts
    }
}

/// What a replay did.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ReplayReport {
    /// Passes over the plan begun (the last one may have been cut short by the stop flag).
    pub passes: u64,
    /// Messages published.
    pub published: u64,
    /// Messages published per topic, in [`Topic::ALL`] order.
    pub per_topic: [u64; Topic::ALL.len()],
    /// From the start of the first pass to the last publication [s].
    pub elapsed: Duration,
    /// Wall time of the last pass, from its start to its last publication [s]; compare with
    /// [`ReplayPlan::span_ns`] divided by the rate.
    pub last_pass: Duration,
    /// Total time spent waiting for due times [s]; zero with [`Rate::Max`].
    pub waited: Duration,
    /// Latest publication after its due time [s] (scheduling delay).
    pub max_late: Duration,
    /// Whether the stop flag ended the replay.
    pub stopped: bool,
}

/// Waits until `due`: sleeps in slices of at most [`STOP_POLL`] until [`SPIN`] before it, then
/// yields the core until it is reached. False if `stop` was raised meanwhile.
fn wait_until(due: Instant, stop: &AtomicBool) -> bool {
    loop {
        if stop.load(Ordering::Relaxed) {
            return false;
        }
        let now = Instant::now();
        if now >= due {
            return true;
        }
        let left = due - now;
        if left > SPIN {
            std::thread::sleep((left - SPIN).min(STOP_POLL));
        } else {
            std::thread::yield_now();
        }
    }
}

fn publish<L: Link>(link: &mut L, env: &Envelope) -> Result<(), LinkError> {
    match *env {
        Envelope::Interface(m) => link.send(&m),
        Envelope::Response(m) => link.send(&m),
        Envelope::Header(mut h) => {
            h.run_id = link.run_id();
            link.send(&h)
        }
        Envelope::Iteration(m) => link.send(&m),
        Envelope::Timing(m) => link.send(&m),
        Envelope::HeartLoad(m) => link.send(&m),
        Envelope::HeartOutput(m) => link.send(&m),
    }
}

/// Publishes `plan` on `link` with the recorded timing scaled by `options.rate` (stage 3 of the
/// module header). Returns when the plan is done (or, with `options.looping`, when `stop` is
/// raised), and also stops early when `stop` is raised. `link` should be opened as
/// [`Participant::Replay`].
pub fn replay<L: Link>(
    link: &mut L,
    plan: &ReplayPlan,
    options: &ReplayOptions,
    stop: &AtomicBool,
) -> Result<ReplayReport, ReplayError> {
    options.validate()?;
    let mut report = ReplayReport::default();
    let link_err = |link: &L, published, source| ReplayError::Link {
        backend: link.backend(),
        published,
        source,
    };
    if let Some(timeout) = options.handshake {
        link.handshake(timeout).map_err(|e| link_err(link, 0, e))?;
    } else {
        let header = RunHeader::now(link.run_id(), Participant::Replay, 0);
        link.send(&header).map_err(|e| link_err(link, 0, e))?;
    }
    let scale = match options.rate {
        Rate::Max => None,
        Rate::Factor(x) => Some(1.0 / x),
    };
    let start = Instant::now();
    'passes: loop {
        report.passes += 1;
        let pass_start = Instant::now();
        for m in &plan.messages {
            if let Some(scale) = scale {
                let due = pass_start + Duration::from_secs_f64(m.offset_ns as f64 * 1e-9 * scale);
                let before = Instant::now();
                if !wait_until(due, stop) {
                    report.stopped = true;
                    break 'passes;
                }
                let now = Instant::now();
                report.waited += now - before;
                report.max_late = report.max_late.max(now.saturating_duration_since(due));
            } else if stop.load(Ordering::Relaxed) {
                report.stopped = true;
                break 'passes;
            }
            publish(link, &m.message).map_err(|e| link_err(link, report.published, e))?;
            report.published += 1;
            report.per_topic[topic_index(m.message.topic())] += 1;
            report.last_pass = pass_start.elapsed();
            report.elapsed = start.elapsed();
        }
        if !options.looping {
            break;
        }
        if plan.messages.is_empty() && !wait_until(Instant::now() + STOP_POLL, stop) {
            // Nothing to publish: wait for the stop flag without spinning.
            report.stopped = true;
            break;
        }
        if stop.load(Ordering::Relaxed) {
            report.stopped = true;
            break;
        }
    }
    // Linger so that subscribers drain what was sent before the link closes.
    let linger_end = Instant::now() + options.linger;
    while !stop.load(Ordering::Relaxed) {
        let now = Instant::now();
        if now >= linger_end || matches!(link.partner_status(), PartnerStatus::Lost(_)) {
            break;
        }
        link.wait((linger_end - now).min(STOP_POLL))
            .map_err(|e| link_err(link, report.published, e))?;
    }
    Ok(report)
}

/// One CSV file written by [`export_csv`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CsvFile {
    /// The file.
    pub path: PathBuf,
    /// The channel it holds.
    pub channel: String,
    /// Data rows written.
    pub rows: u64,
    /// The header columns.
    pub columns: Vec<String>,
}

/// A JSON object's members in the order of the text (the recorder writes struct field order).
struct Ordered(Vec<(String, serde_json::Value)>);

impl<'de> serde::Deserialize<'de> for Ordered {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Ordered;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a JSON object")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut a: A) -> Result<Ordered, A::Error> {
                let mut fields = Vec::new();
                while let Some(entry) = a.next_entry::<String, serde_json::Value>()? {
                    fields.push(entry);
                }
                Ok(Ordered(fields))
            }
        }
        d.deserialize_map(V)
    }
}

/// Flattens `value` under `name`: nested objects become `name.member` (members in key order).
fn flatten(name: String, value: serde_json::Value, out: &mut Vec<(String, serde_json::Value)>) {
    match value {
        serde_json::Value::Object(map) => {
            for (k, v) in map {
                flatten(format!("{name}.{k}"), v, out);
            }
        }
        v => out.push((name, v)),
    }
}

fn ordered_fields(bytes: &[u8]) -> Result<Vec<(String, serde_json::Value)>, serde_json::Error> {
    let Ordered(top) = serde_json::from_slice(bytes)?;
    let mut out = Vec::with_capacity(top.len());
    for (k, v) in top {
        flatten(k, v, &mut out);
    }
    Ok(out)
}

/// The JSON form of the default message of `topic`: gives the columns in struct field order.
fn default_json(topic: Topic) -> Vec<u8> {
    fn j<M: serde::Serialize>(m: M) -> Vec<u8> {
        serde_json::to_vec(&m).expect("a contract message always encodes")
    }
    match topic {
        Topic::Interface => j(crate::msgs::InterfaceState::default()),
        Topic::Response => j(crate::msgs::LesionResponse::default()),
        Topic::Header => j(RunHeader::default()),
        Topic::Iteration => j(crate::msgs::CouplingIteration::default()),
        Topic::Timing => j(crate::msgs::StepTiming::default()),
        Topic::HeartLoad => j(crate::msgs::HeartLoad::default()),
        Topic::HeartOutput => j(crate::msgs::HeartOutput::default()),
    }
}

/// One CSV cell: numbers in their shortest round-trip form (reading the cell back gives the
/// recorded value bit for bit), strings quoted when they need it, null (a non-finite float in
/// JSON) as an empty cell.
fn cell(v: &serde_json::Value, out: &mut String) {
    use serde_json::Value;
    let quoted = |s: &str, out: &mut String| {
        if s.contains([',', '"', '\n', '\r']) {
            out.push('"');
            out.push_str(&s.replace('"', "\"\""));
            out.push('"');
        } else {
            out.push_str(s);
        }
    };
    match v {
        Value::Null => {}
        Value::Bool(b) => out.push_str(if *b { "true" } else { "false" }),
        Value::Number(n) => out.push_str(&n.to_string()),
        Value::String(s) => quoted(s, out),
        v => quoted(&v.to_string(), out),
    }
}

/// Writes one CSV per selected channel of `plan` into `dir` (created if missing), named after
/// the topic's last part (`interface.csv`, …). Columns: `log_time_ns`, `publish_time_ns`
/// [ns since the Unix epoch], then the message's fields in struct order, named as in `msgs`
/// (which carry their units: `time_s`, `q_in_m3_s`, `p_proximal_pa`, …), nested objects
/// flattened as `field.member`. The raw JSON of `run` is read, so the cells are the recorded
/// values, not re-encoded ones.
pub fn export_csv(
    run: &RecordedRun,
    plan: &ReplayPlan,
    dir: &Path,
) -> Result<Vec<CsvFile>, ReplayError> {
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| ReplayError::Io { path, source }
    };
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    // Raw bytes by (channel, sequence, log time), in plan order.
    let mut raw = std::collections::HashMap::new();
    for m in &run.messages {
        raw.insert((m.channel, m.sequence, m.log_time_ns), m);
    }
    let mut files = Vec::new();
    for ch in &plan.channels {
        let columns: Vec<String> = ordered_fields(&default_json(ch.topic))
            .expect("a default message decodes")
            .into_iter()
            .map(|(k, _)| k)
            .collect();
        let path = dir.join(format!("{}.csv", ch.topic.name()));
        let file = std::fs::File::create(&path).map_err(io(&path))?;
        let mut w = std::io::BufWriter::new(file);
        let mut line = String::from("log_time_ns,publish_time_ns");
        for c in &columns {
            line.push(',');
            line.push_str(c);
        }
        line.push('\n');
        w.write_all(line.as_bytes()).map_err(io(&path))?;
        let mut rows = 0;
        for m in plan.messages.iter().filter(|m| m.channel == ch.id) {
            let Some(rec) = raw.get(&(m.channel, m.sequence, m.log_time_ns)) else {
                continue;
            };
            let fields = ordered_fields(&rec.data).map_err(|e| ReplayError::Decode {
                channel: ch.name.clone(),
                sequence: m.sequence,
                type_name: format!("JSON object for {}", ch.topic.name()),
                detail: e.to_string(),
            })?;
            line.clear();
            line.push_str(&format!("{},{}", m.log_time_ns, m.publish_time_ns));
            for c in &columns {
                line.push(',');
                if let Some((_, v)) = fields.iter().find(|(k, _)| k == c) {
                    cell(v, &mut line);
                }
            }
            line.push('\n');
            w.write_all(line.as_bytes()).map_err(io(&path))?;
            rows += 1;
        }
        w.flush().map_err(io(&path))?;
        files.push(CsvFile {
            path,
            channel: ch.name.clone(),
            rows,
            columns,
        });
    }
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn globs() {
        assert!(glob_match("*", "hemocosim/r/interface"));
        assert!(glob_match("hemocosim/*/inter*", "hemocosim/r1/interface"));
        assert!(glob_match("?esponse", "response"));
        assert!(!glob_match("?esponse", "rresponse"));
        assert!(glob_match("*a*b*c", "xxaxxbxxbc"));
        assert!(!glob_match("*a*b*c", "xxaxxbxxbcd"));
        assert!(!glob_match("interface", "hemocosim/r/interface"));
        assert!(topic_matches("interface", "hemocosim/r/interface"));
        assert!(topic_matches("hemocosim/r/*", "hemocosim/r/timing"));
        assert!(!topic_matches("time*", "hemocosim/r/timing"));
    }

    #[test]
    fn rate_parses_and_validates() {
        assert_eq!("max".parse::<Rate>().unwrap(), Rate::Max);
        assert_eq!("2.5".parse::<Rate>().unwrap(), Rate::Factor(2.5));
        for bad in ["0", "-1", "inf", "NaN", "fast"] {
            let e = bad.parse::<Rate>().unwrap_err().to_string();
            assert!(e.contains("rate"), "{e}");
        }
    }

    #[test]
    fn options_name_the_field() {
        let e = |o: ReplayOptions| o.validate().unwrap_err().to_string();
        let o = ReplayOptions {
            start_s: Some(2.0),
            end_s: Some(1.0),
            ..Default::default()
        };
        assert!(e(o).contains("option end"));
        let o = ReplayOptions {
            start_s: Some(-1.0),
            ..Default::default()
        };
        assert!(e(o).contains("option start"));
        let o = ReplayOptions {
            exclude: vec![String::new()],
            ..Default::default()
        };
        assert!(e(o).contains("option exclude"));
        assert!(ReplayOptions::default().validate().is_ok());
    }

    #[test]
    fn csv_cells_round_trip() {
        let json = br#"{"b":0.1,"a":1e-300,"c":"x,y","d":null,"e":18446744073709551615}"#;
        let fields = ordered_fields(json).unwrap();
        let names: Vec<_> = fields.iter().map(|(k, _)| k.as_str()).collect();
        assert_eq!(names, ["b", "a", "c", "d", "e"], "text order kept");
        let mut s = String::new();
        for (_, v) in &fields {
            cell(v, &mut s);
            s.push('|');
        }
        let parts: Vec<_> = s.split('|').collect();
        assert_eq!(parts[0].parse::<f64>().unwrap().to_bits(), 0.1f64.to_bits());
        assert_eq!(
            parts[1].parse::<f64>().unwrap().to_bits(),
            1e-300f64.to_bits()
        );
        assert_eq!(parts[2], "\"x,y\"");
        assert_eq!(parts[3], "");
        assert_eq!(parts[4], "18446744073709551615");
    }
}
