//! FMI 2.0 / 3.0 co-simulation layer over the hemocosim 2D lesion model.
//!
//! This crate is the only place in hemocosim where `unsafe` code is allowed: the C ABI of the FMI
//! standards. It depends on the library without transport features.
//!
//! Layers: [`vars`] is the one variable table (value references, units, start values) that both
//! the code and the generated modelDescription.xml files read; [`instance::Instance`] is the
//! safe FMU (state machine, stepping, snapshots); [`fmi2`] and [`fmi3`] are thin C shims whose
//! exports all run inside one panic guard that maps errors to an FMI status and logs them
//! through the importer's callback (never stdout).
//!
//! One shared library serves both FMUs (the FMI 2 and FMI 3 symbols have distinct names). It
//! holds no global mutable state and starts no threads (the sparse LU runs sequentially), so
//! instances are independent and free-instance has nothing to join; it is linked with
//! `-z nodelete` because importers such as FMPy `dlclose` it. The glibc floor of the binary is
//! that of the build host (2.35 for the one built here: check with
//! `objdump -T Stenosis2D.so | grep GLIBC_`).
//!
//! Communication steps of any size: a step longer than the `max_step` parameter is split into
//! equal substeps; when the substep differs from the previous one, the BDF2 integrator restarts
//! with one BDF1 step (see [`instance`]).

#![deny(missing_docs)]

mod ffi;
pub mod fmi2;
pub mod fmi3;
pub mod instance;
pub mod vars;
