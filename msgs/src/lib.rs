//! The hemocosim wire contract.
//!
//! Every participant of a coupled run — the 1D network process, the 2D lesion process, the
//! recorder, replay, the FMU and the tools — exchanges exactly these types. They are small,
//! fixed-size, `#[repr(C)]` and `Copy`, so that iceoryx2 can loan them zero-copy between processes
//! (`ZeroCopySend` with a stable type name), and they carry serde and JSON-Schema derives, so the
//! recorder writes them to MCAP as `json` messages with a `jsonschema` schema that any viewer plots.
//!
//! Units are SI throughout (s, Pa, m³/s); each field's doc comment names its unit.
//!
//! The stages of one coupling step, as seen on the wire:
//! 1. the 1D side publishes an [`InterfaceState`] on [`Topic::Interface`];
//! 2. the 2D side answers with a [`LesionResponse`] on [`Topic::Response`];
//! 3. with implicit coupling, steps 1–2 repeat with a growing `iteration` and each participant
//!    may publish a [`CouplingIteration`]; both publish [`StepTiming`] per step;
//! 4. every participant publishes a [`RunHeader`] when it starts (beat 0) and then as a heartbeat.
//!
//! A heart participant (a lumped heart as its own process, or a user's heart model) meets the
//! 1D side on a link of its own (run id [`RunId::heart_link`]): every 1D step the 1D side
//! publishes a [`HeartLoad`] on [`Topic::HeartLoad`] and the heart answers with a
//! [`HeartOutput`] on [`Topic::HeartOutput`] (iterated within the step; see `HeartLoad`).
//!
//! Changing any type's layout or meaning bumps [`SCHEMA_VERSION`]; the layout is pinned by tests.
#![deny(missing_docs)]

mod names;
mod types;

pub use names::{NameError, RunId, Topic, Topics, HEART_LINK_SUFFIX, RUN_ID_MAX_LEN};
pub use types::{
    flags, CouplingIteration, HeartLoad, HeartOutput, InterfaceState, LesionResponse, Participant,
    RunHeader, StepTiming,
};

/// Re-exported so that transports can name the trait the message types implement.
pub use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

/// Version of the wire contract. Participants refuse partners with another version.
pub const SCHEMA_VERSION: u32 = 2;

/// A message type of the contract: its stable name and the topic it travels on.
pub trait Message:
    Copy
    + Send
    + Sync
    + std::fmt::Debug
    + PartialEq
    + serde::Serialize
    + serde::de::DeserializeOwned
    + schemars::JsonSchema
    + ZeroCopySend
    + 'static
{
    /// Stable type name, identical to the iceoryx2 `type_name` and the MCAP schema name.
    const TYPE_NAME: &'static str;
    /// The topic this type is published on.
    const TOPIC: Topic;
}

/// JSON Schema (draft 2020-12) of a message type, as the recorder stores it in MCAP.
pub fn json_schema<M: Message>() -> serde_json::Value {
    let schema = schemars::schema_for!(M);
    serde_json::to_value(&schema).expect("a generated schema is always valid JSON")
}

/// The schemas of every message type of the contract, with their type names and topics.
pub fn all_schemas() -> Vec<(&'static str, Topic, serde_json::Value)> {
    fn one<M: Message>() -> (&'static str, Topic, serde_json::Value) {
        (M::TYPE_NAME, M::TOPIC, json_schema::<M>())
    }
    vec![
        one::<InterfaceState>(),
        one::<LesionResponse>(),
        one::<RunHeader>(),
        one::<CouplingIteration>(),
        one::<StepTiming>(),
        one::<HeartLoad>(),
        one::<HeartOutput>(),
    ]
}
