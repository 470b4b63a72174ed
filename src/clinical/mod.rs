//! Clinical indices of a stenosis from proximal (P_a) and distal (P_d) pressure waveforms.
//!
//! - [`ffr`]: fractional flow reserve, mean P_d / mean P_a over whole cardiac cycles (to be fed
//!   with a hyperaemic state);
//! - [`ifr`]: instantaneous wave-free ratio, mean P_d / mean P_a over the wave-free period of each
//!   beat at rest, averaged over beats (Sen et al. 2012);
//! - [`pressure_drop`]: mean, peak and wave-free mean of P_a − P_d.
//!
//! The stages, for a record `t, p_a, p_d` and the cardiac period `T`:
//! 1. validate the samples ([`Record::new`]): equal lengths, strictly increasing time, finite;
//! 2. cut the record into whole beats of length `T` counted back from its end, so that a record of
//!    a converged periodic state is used from its last cycles ([`Record::beats`]);
//! 3. per beat, find the systolic peak of P_a, the dicrotic notch after it and end-diastole
//!    ([`wave_free`]);
//! 4. average with the trapezoidal rule, interpolating linearly at window edges.
//!
//! All pressures are absolute or gauge, in Pa, as long as both waveforms use the same reference.

mod indices;
mod record;
mod wave_free;

pub use indices::{ffr, ifr, pressure_drop, Ffr, Ifr, PressureDrop, FFR_CUTOFF, IFR_CUTOFF};
pub use record::{Beat, ClinicalError, Record};
pub use wave_free::{wave_free, WaveFreeWindow, END_MARGIN_S, START_FRACTION};
