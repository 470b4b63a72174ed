//! FMI 2.0 / 3.0 co-simulation layer over the hemocosim 2D lesion model.
//!
//! This crate is the only place in hemocosim where `unsafe` code is allowed: the C ABI of the FMI
//! standards. It depends on the library without transport features. The FMI exports are not
//! built yet (see the README's capability table); the crate exists so that the workspace layout,
//! its dependency footprint and its build settings are fixed from the start.
