//! The co-simulation (`hemocosim::cosim`, `hemocosim run`): the coupling scheme on a closed-form
//! problem, the coupled run's behaviour, the heart at the inlet and as a third participant, every
//! transport between real processes, faults, and zenoh across network namespaces.
//!
//! One test binary, a module per file: `cargo test --test cosim [FILTER]`, e.g. the filter
//! `faults::` for one file's tests.

#[path = "../common/mod.rs"]
mod common;

mod clinical;
mod coupling;
mod coupling_scheme;
mod faults;
mod heart;
mod heart_bus;
mod netns;
mod table_lesion;
mod transports;
