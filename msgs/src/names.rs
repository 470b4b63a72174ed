//! Run identifiers and the topic / service names built from them.

use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;
use schemars::JsonSchema;
use std::borrow::Cow;
use std::fmt;

/// Longest run id, in bytes.
pub const RUN_ID_MAX_LEN: usize = 32;

/// Suffix of the heart link's run id ([`RunId::heart_link`]).
pub const HEART_LINK_SUFFIX: &str = "-heart";

/// Why a run id was refused.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum NameError {
    /// The id is empty or longer than [`RUN_ID_MAX_LEN`] bytes.
    Length(usize),
    /// The id holds a character outside `[A-Za-z0-9_-]`.
    Character(char),
    /// The id is too long to derive the heart link's id from it ([`RunId::heart_link`]).
    HeartLink(usize),
}

impl fmt::Display for NameError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            NameError::Length(n) => write!(
                f,
                "run id must be 1 to {RUN_ID_MAX_LEN} characters long, got {n}"
            ),
            NameError::Character(c) => write!(
                f,
                "run id may hold only letters, digits, '-' and '_', got {c:?}"
            ),
            NameError::HeartLink(n) => write!(
                f,
                "run id of a run with a heart participant must be at most {} characters long \
                 (its heart link is `<run id>-heart`), got {n}",
                RUN_ID_MAX_LEN - HEART_LINK_SUFFIX.len()
            ),
        }
    }
}

impl std::error::Error for NameError {}

/// Identifier of one coupled run: 1–32 characters of `[A-Za-z0-9_-]`, stored inline so that it
/// travels in fixed-size messages. It is a valid iceoryx2 service-name part and zenoh key chunk.
#[repr(C)]
#[derive(Clone, Copy, PartialEq, Eq, Hash, ZeroCopySend)]
#[type_name("hemocosim::RunId")]
pub struct RunId {
    len: u8,
    bytes: [u8; RUN_ID_MAX_LEN],
}

impl RunId {
    /// Validates and stores a run id.
    pub fn new(id: &str) -> Result<Self, NameError> {
        if id.is_empty() || id.len() > RUN_ID_MAX_LEN {
            return Err(NameError::Length(id.len()));
        }
        if let Some(c) = id
            .chars()
            .find(|c| !(c.is_ascii_alphanumeric() || *c == '-' || *c == '_'))
        {
            return Err(NameError::Character(c));
        }
        let mut bytes = [0u8; RUN_ID_MAX_LEN];
        bytes[..id.len()].copy_from_slice(id.as_bytes());
        Ok(Self {
            len: id.len() as u8,
            bytes,
        })
    }

    /// The id as text.
    pub fn as_str(&self) -> &str {
        let n = usize::from(self.len).min(RUN_ID_MAX_LEN);
        // Only ASCII is ever stored (checked in `new` and in deserialisation).
        std::str::from_utf8(&self.bytes[..n]).unwrap_or("")
    }
}

impl Default for RunId {
    fn default() -> Self {
        Self::new("default").expect("literal is a valid run id")
    }
}

impl fmt::Debug for RunId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "RunId({:?})", self.as_str())
    }
}

impl fmt::Display for RunId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for RunId {
    type Err = NameError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::new(s)
    }
}

impl serde::Serialize for RunId {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.as_str())
    }
}

impl<'de> serde::Deserialize<'de> for RunId {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = <Cow<'de, str>>::deserialize(d)?;
        RunId::new(&s).map_err(serde::de::Error::custom)
    }
}

impl JsonSchema for RunId {
    fn schema_name() -> Cow<'static, str> {
        "RunId".into()
    }
    fn json_schema(_: &mut schemars::SchemaGenerator) -> schemars::Schema {
        schemars::json_schema!({
            "type": "string",
            "minLength": 1,
            "maxLength": RUN_ID_MAX_LEN,
            "pattern": "^[A-Za-z0-9_-]+$",
            "description": "Identifier of one coupled run"
        })
    }
}

/// The channels of a coupled run. Each message type travels on exactly one of them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Topic {
    /// 1D → 2D interface state, one per coupling step (and implicit iteration).
    Interface,
    /// 2D → 1D lesion response, one per interface state.
    Response,
    /// Run header and heartbeats of every participant.
    Header,
    /// Implicit-coupling iteration residuals.
    Iteration,
    /// Per-step wall-clock timings.
    Timing,
    /// 1D → heart: the linearised aortic load of one 1D step (and interface iteration).
    HeartLoad,
    /// Heart → 1D: the heart's answer to one load.
    HeartOutput,
}

impl Topic {
    /// Every topic, in a fixed order.
    pub const ALL: [Topic; 7] = [
        Topic::Interface,
        Topic::Response,
        Topic::Header,
        Topic::Iteration,
        Topic::Timing,
        Topic::HeartLoad,
        Topic::HeartOutput,
    ];

    /// The topic's last name component.
    pub const fn name(self) -> &'static str {
        match self {
            Topic::Interface => "interface",
            Topic::Response => "response",
            Topic::Header => "header",
            Topic::Iteration => "iteration",
            Topic::Timing => "timing",
            Topic::HeartLoad => "heart_load",
            Topic::HeartOutput => "heart_output",
        }
    }
}

impl RunId {
    /// The run id of the 1D network's link to a heart participant in run `self`:
    /// `<run id>-heart`. A separate run id keeps the heart's link apart from the 2D side's
    /// (its own services, nodes and headers), so a run id of a heart-driven run with a heart
    /// participant may be at most `RUN_ID_MAX_LEN − 6` = 26 characters long.
    pub fn heart_link(&self) -> Result<RunId, NameError> {
        RunId::new(&format!("{}{HEART_LINK_SUFFIX}", self.as_str()))
            .map_err(|_| NameError::HeartLink(self.as_str().len()))
    }
}

/// Full topic / service names of one run: `hemocosim/<run id>/<topic>`.
///
/// The per-run prefix keeps two runs on one host (or one zenoh network) apart.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Topics {
    prefix: String,
}

impl Topics {
    /// Root of every hemocosim name.
    pub const ROOT: &'static str = "hemocosim";

    /// Names for the run `id`.
    pub fn new(id: &RunId) -> Self {
        Self {
            prefix: format!("{}/{}", Self::ROOT, id),
        }
    }

    /// The per-run prefix, `hemocosim/<run id>`.
    pub fn prefix(&self) -> &str {
        &self.prefix
    }

    /// The full name of `topic` in this run.
    pub fn name(&self, topic: Topic) -> String {
        format!("{}/{}", self.prefix, topic.name())
    }
}
