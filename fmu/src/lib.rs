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
//! set by the build host's glibc (symbols bind to the newest version the host offers): built on
//! Debian 12 (glibc 2.36), the newest version the shipped `Stenosis2D.so` needs is GLIBC_2.35
//! (`hypot`, from the solver's libm calls), then GLIBC_2.34 (the `pthread_*` and `dlsym` of
//! Rust's standard library); so it loads on glibc ≥ 2.35 (e.g. Ubuntu 22.04, Debian 12, RHEL
//! 10). Check a build with `objdump -T Stenosis2D.so | grep -o 'GLIBC_[0-9.]*' | sort -uV | tail -1`.
//! An older floor needs a build on (or a sysroot of) an older glibc; not done here.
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
