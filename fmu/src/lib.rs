//! FMI 2.0 / 3.0 co-simulation layer over the hemocosim 2D lesion model.
//!
//! This crate is the only place in hemocosim where `unsafe` code is allowed: the C ABI of the FMI
//! standards. It depends on the library without transport features.
//!
//! Layers: [`vars`] is the one variable table (value references, units, start values) that both
//! the code and the generated modelDescription.xml read; [`instance::Instance`] is the safe FMU
//! (state machine, stepping, snapshots); [`fmi2`] is the thin C shim, every export wrapped in
//! one panic guard that maps errors to an FMI status and logs them through the importer's callback.
//! The instance holds no global state and starts no threads; the library is linked with
//! `-z nodelete` because importers `dlclose` it.

#![deny(missing_docs)]

mod ffi;
pub mod fmi2;
pub mod fmi3;
pub mod instance;
pub mod vars;
