//! What the FMI 2 and FMI 3 C layers share: the one panic guard that maps errors to an FMI
//! status (both standards number OK 0, Warning 1, Discard 2, Error 3, Fatal 4), and checked
//! conversions of the importer's (pointer, length) arrays to slices.

use crate::instance::FmuError;
use std::ffi::c_int;
use std::panic::{catch_unwind, AssertUnwindSafe};

/// FMI status `Error`.
pub const ERROR: c_int = 3;
/// FMI status `Fatal`.
pub const FATAL: c_int = 4;

/// A component that can report a failed call through the importer's logger.
pub trait Logs {
    /// Logs `message` with FMI `status` (`Error` or `Fatal`).
    fn log_status(&self, status: c_int, message: &str);
}

/// Runs `f` on the component behind `c`: NULL → `Error`; an error is logged and gives `Error`;
/// a panic is caught, logged and gives `Fatal` (the host process survives).
///
/// # Safety
/// `c` is NULL or points to a live component that no other thread uses during the call.
pub unsafe fn guard<C: Logs>(
    c: *mut C,
    f: impl FnOnce(&mut C) -> Result<c_int, FmuError>,
) -> c_int {
    if c.is_null() {
        return ERROR;
    }
    // SAFETY: non-NULL, live and unshared by the caller's contract.
    let comp = unsafe { &mut *c };
    match catch_unwind(AssertUnwindSafe(|| f(comp))) {
        Ok(Ok(s)) => s,
        Ok(Err(e)) => {
            comp.log_status(ERROR, &e.to_string());
            ERROR
        }
        Err(p) => {
            let what = p
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown".into());
            let _ = catch_unwind(AssertUnwindSafe(|| {
                comp.log_status(FATAL, &format!("internal error (panic): {what}"))
            }));
            FATAL
        }
    }
}

/// Slices from an importer's (pointer, length) pair; NULL is fine only for length 0.
///
/// # Safety
/// `p` must point to `n` valid `T`s (or be anything when `n == 0`).
pub unsafe fn slice<'a, T>(p: *const T, n: usize) -> Result<&'a [T], FmuError> {
    if n == 0 {
        return Ok(&[]);
    }
    if p.is_null() {
        return Err(FmuError::Argument("NULL array"));
    }
    // SAFETY: non-NULL and the caller guarantees n elements.
    Ok(unsafe { std::slice::from_raw_parts(p, n) })
}

/// # Safety
/// `p` must point to `n` writable `T`s (or be anything when `n == 0`).
pub unsafe fn slice_mut<'a, T>(p: *mut T, n: usize) -> Result<&'a mut [T], FmuError> {
    if n == 0 {
        return Ok(&mut []);
    }
    if p.is_null() {
        return Err(FmuError::Argument("NULL array"));
    }
    // SAFETY: non-NULL and the caller guarantees n writable elements.
    Ok(unsafe { std::slice::from_raw_parts_mut(p, n) })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::cell::RefCell;

    #[derive(Default)]
    struct Recorder(RefCell<Vec<(c_int, String)>>);

    impl Logs for Recorder {
        fn log_status(&self, status: c_int, message: &str) {
            self.0.borrow_mut().push((status, message.to_string()));
        }
    }

    #[test]
    fn a_panic_becomes_fatal_and_is_logged() {
        let mut r = Recorder::default();
        // SAFETY: a live, unshared local.
        let s = unsafe { guard(&mut r as *mut Recorder, |_| panic!("forced solver panic")) };
        assert_eq!(s, FATAL);
        let log = r.0.borrow();
        assert_eq!(log[0].0, FATAL);
        assert!(log[0].1.contains("forced solver panic"), "{:?}", log);
    }

    #[test]
    fn errors_are_logged_and_null_is_refused() {
        let mut r = Recorder::default();
        // SAFETY: a live, unshared local.
        let s = unsafe { guard(&mut r as *mut Recorder, |_| Err(FmuError::UnknownVr(7))) };
        assert_eq!(s, ERROR);
        assert_eq!(r.0.borrow()[0].1, "unknown value reference 7");
        // SAFETY: NULL is checked before any use.
        let s = unsafe { guard(std::ptr::null_mut::<Recorder>(), |_| Ok(0)) };
        assert_eq!(s, ERROR);
    }

    #[test]
    fn arrays_need_pointers_unless_empty() {
        // SAFETY: length 0 never reads; a NULL pointer with a length is refused before reading.
        unsafe {
            assert!(slice::<f64>(std::ptr::null(), 0).unwrap().is_empty());
            assert!(slice::<f64>(std::ptr::null(), 2).is_err());
            assert!(slice_mut::<f64>(std::ptr::null_mut(), 1).is_err());
        }
    }
}
