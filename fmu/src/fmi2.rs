//! The FMI 2.0 co-simulation C API: thin shims over [`Instance`]. Every export runs its body
//! in one panic guard, which catches panics and maps errors to an FMI status after logging them
//! through the importer's callback.

use crate::ffi::{slice, slice_mut, Logs};
use crate::instance::{FmuError, Instance};
use crate::vars::{self, Kind};
use std::ffi::{c_char, c_int, c_uint, c_void, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

type Status = c_int;
const OK: Status = 0;
const ERROR: Status = 3;
const FATAL: Status = 4;
const DISCARD: Status = 2;

type Logger =
    unsafe extern "C" fn(*mut c_void, *const c_char, Status, *const c_char, *const c_char, ...);

/// `fmi2CallbackFunctions`.
#[repr(C)]
#[derive(Debug)]
pub struct Callbacks {
    logger: Option<Logger>,
    allocate: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    free: Option<unsafe extern "C" fn(*mut c_void)>,
    step_finished: Option<unsafe extern "C" fn(*mut c_void, Status)>,
    env: *mut c_void,
}

/// What an `fmi2Component` points to.
#[derive(Debug)]
pub struct Component {
    inst: Instance,
    name: CString,
    logger: Option<Logger>,
    env: *mut c_void,
    logging_on: bool,
    start_time: f64,
}

impl Logs for Component {
    fn log_status(&self, status: c_int, message: &str) {
        let category = if status == FATAL {
            "logStatusFatal"
        } else {
            "logStatusError"
        };
        self.log(status, category, message);
    }
}

fn guard(c: *mut c_void, f: impl FnOnce(&mut Component) -> Result<Status, FmuError>) -> Status {
    // SAFETY: a non-NULL fmi2Component is a pointer returned by fmi2Instantiate (Box::into_raw)
    // and not yet freed; the FMI standard forbids concurrent calls on one instance.
    unsafe { crate::ffi::guard(c as *mut Component, f) }
}

impl Component {
    fn log(&self, status: Status, category: &str, message: &str) {
        let Some(logger) = self.logger else { return };
        if status == OK && !self.logging_on {
            return;
        }
        // the message is a printf format: escape '%'
        let msg = CString::new(message.replace('%', "%%").replace('\0', " ")).unwrap_or_default();
        let cat = CString::new(category).unwrap_or_default();
        // SAFETY: the logger was given by the importer at instantiate and stays valid for the
        // instance's life; all strings are NUL-terminated and outlive the call.
        unsafe {
            logger(
                self.env,
                self.name.as_ptr(),
                status,
                cat.as_ptr(),
                msg.as_ptr(),
            )
        };
    }
}

static TYPES_PLATFORM: &CStr = c"default";
static VERSION: &CStr = c"2.0";

/// `fmi2GetTypesPlatform`.
#[no_mangle]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    TYPES_PLATFORM.as_ptr()
}

/// `fmi2GetVersion`.
#[no_mangle]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    VERSION.as_ptr()
}

/// `fmi2Instantiate`: checks the GUID and the type (co-simulation only).
///
/// # Safety
/// Strings NULL or NUL-terminated; `functions` NULL or a valid callback struct.
#[no_mangle]
pub unsafe extern "C" fn fmi2Instantiate(
    instance_name: *const c_char,
    fmu_type: c_int,
    guid: *const c_char,
    _resource_location: *const c_char,
    functions: *const Callbacks,
    _visible: c_int,
    logging_on: c_int,
) -> *mut c_void {
    let r = catch_unwind(|| {
        // SAFETY: NULL or a valid callback struct (FMI 2.0 §2.1.5), read once.
        let (logger, env) = unsafe { functions.as_ref() }
            .map_or((None, std::ptr::null_mut()), |f| (f.logger, f.env));
        let name = if instance_name.is_null() {
            CString::from(c"Stenosis2D")
        } else {
            // SAFETY: a non-NULL instance name is NUL-terminated.
            CString::from(unsafe { CStr::from_ptr(instance_name) })
        };
        let comp = Component {
            inst: Instance::new(),
            name,
            logger,
            env,
            logging_on: logging_on != 0,
            start_time: 0.0,
        };
        let given = if guid.is_null() {
            None
        } else {
            // SAFETY: a non-NULL GUID is NUL-terminated.
            Some(
                unsafe { CStr::from_ptr(guid) }
                    .to_string_lossy()
                    .into_owned(),
            )
        };
        let token = vars::token();
        if given.as_deref() != Some(token.as_str()) {
            comp.log(
                ERROR,
                "logStatusError",
                &format!("GUID {given:?} does not match this library's {token}"),
            );
            return std::ptr::null_mut();
        }
        if fmu_type != 1 {
            comp.log(
                ERROR,
                "logStatusError",
                "only co-simulation (fmi2CoSimulation) is supported",
            );
            return std::ptr::null_mut();
        }
        Box::into_raw(Box::new(comp)) as *mut c_void
    });
    r.unwrap_or(std::ptr::null_mut())
}

/// `fmi2FreeInstance`. The instance owns no threads (the solver runs sequentially).
///
/// # Safety
/// `c` NULL or from `fmi2Instantiate`, not used afterwards.
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeInstance(c: *mut c_void) {
    if c.is_null() {
        return;
    }
    // SAFETY: from Box::into_raw in fmi2Instantiate; the importer does not use it again.
    let b = unsafe { Box::from_raw(c as *mut Component) };
    let _ = catch_unwind(AssertUnwindSafe(move || drop(b)));
}

/// `fmi2SetDebugLogging`.
///
/// # Safety
/// `c` from `fmi2Instantiate`.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: *mut c_void,
    logging_on: c_int,
    _n: usize,
    _categories: *const *const c_char,
) -> Status {
    guard(c, |comp| {
        comp.logging_on = logging_on != 0;
        Ok(OK)
    })
}

/// `fmi2SetupExperiment`: the start time; tolerance and stop time are not used.
///
/// # Safety
/// `c` from `fmi2Instantiate`.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: *mut c_void,
    _tolerance_defined: c_int,
    _tolerance: f64,
    start_time: f64,
    _stop_time_defined: c_int,
    _stop_time: f64,
) -> Status {
    guard(c, |comp| {
        if comp.inst.phase() != crate::instance::Phase::Instantiated {
            return Err(FmuError::WrongPhase {
                call: "fmi2SetupExperiment",
                phase: comp.inst.phase(),
            });
        }
        comp.start_time = start_time;
        Ok(OK)
    })
}

/// `fmi2EnterInitializationMode`.
///
/// # Safety
/// `c` from `fmi2Instantiate`.
#[no_mangle]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: *mut c_void) -> Status {
    guard(c, |comp| {
        let t = comp.start_time;
        comp.inst.enter_initialization(t).map(|_| OK)
    })
}

/// `fmi2ExitInitializationMode`: builds the mesh and solves the steady initial flow.
///
/// # Safety
/// `c` from `fmi2Instantiate`.
#[no_mangle]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: *mut c_void) -> Status {
    guard(c, |comp| {
        comp.inst.exit_initialization()?;
        let dofs = comp.inst.dofs();
        comp.log(OK, "logInfo", &format!("2D model ready: {dofs} unknowns"));
        Ok(OK)
    })
}

/// `fmi2Terminate`.
///
/// # Safety
/// `c` from `fmi2Instantiate`.
#[no_mangle]
pub unsafe extern "C" fn fmi2Terminate(c: *mut c_void) -> Status {
    guard(c, |comp| comp.inst.terminate().map(|_| OK))
}

/// `fmi2Reset`.
///
/// # Safety
/// `c` from `fmi2Instantiate`.
#[no_mangle]
pub unsafe extern "C" fn fmi2Reset(c: *mut c_void) -> Status {
    guard(c, |comp| {
        comp.inst.reset();
        comp.start_time = 0.0;
        Ok(OK)
    })
}

fn get_values<T>(
    c: *mut c_void,
    vr: *const c_uint,
    n: usize,
    out: *mut T,
    kind: Kind,
    conv: fn(f64) -> T,
) -> Status {
    guard(c, |comp| {
        // SAFETY: the importer passes arrays of length n (FMI 2.0 §2.1.7).
        let (vr, out) = unsafe { (slice(vr, n)?, slice_mut(out, n)?) };
        for (r, o) in vr.iter().zip(out.iter_mut()) {
            *o = conv(comp.inst.get(*r, kind)?);
        }
        Ok(OK)
    })
}

fn set_values<T: Copy>(
    c: *mut c_void,
    vr: *const c_uint,
    n: usize,
    vals: *const T,
    kind: Kind,
    conv: fn(T) -> f64,
) -> Status {
    guard(c, |comp| {
        // SAFETY: the importer passes arrays of length n (FMI 2.0 §2.1.7).
        let (vr, vals) = unsafe { (slice(vr, n)?, slice(vals, n)?) };
        for (r, v) in vr.iter().zip(vals) {
            comp.inst.set(*r, kind, conv(*v))?;
        }
        Ok(OK)
    })
}

/// `fmi2GetReal`.
///
/// # Safety
/// `c` from `fmi2Instantiate`; arrays of length `n`.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetReal(
    c: *mut c_void,
    vr: *const c_uint,
    n: usize,
    value: *mut f64,
) -> Status {
    get_values(c, vr, n, value, Kind::Real, |x| x)
}

/// `fmi2GetInteger`.
///
/// # Safety
/// `c` from `fmi2Instantiate`; arrays of length `n`.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetInteger(
    c: *mut c_void,
    vr: *const c_uint,
    n: usize,
    value: *mut c_int,
) -> Status {
    get_values(c, vr, n, value, Kind::Integer, |x| x as c_int)
}

/// `fmi2GetBoolean`.
///
/// # Safety
/// `c` from `fmi2Instantiate`; arrays of length `n`.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetBoolean(
    c: *mut c_void,
    vr: *const c_uint,
    n: usize,
    value: *mut c_int,
) -> Status {
    get_values(c, vr, n, value, Kind::Boolean, |x| c_int::from(x != 0.0))
}

/// `fmi2GetString`: there are no string variables, so any reference is unknown.
///
/// # Safety
/// `c` from `fmi2Instantiate`; arrays of length `n`.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetString(
    c: *mut c_void,
    vr: *const c_uint,
    n: usize,
    _value: *mut *const c_char,
) -> Status {
    guard(c, |_| {
        // SAFETY: the importer passes an array of length n.
        match unsafe { slice(vr, n)? }.first() {
            Some(r) => Err(FmuError::UnknownVr(*r)),
            None => Ok(OK),
        }
    })
}

/// `fmi2SetReal`.
///
/// # Safety
/// `c` from `fmi2Instantiate`; arrays of length `n`.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetReal(
    c: *mut c_void,
    vr: *const c_uint,
    n: usize,
    value: *const f64,
) -> Status {
    set_values(c, vr, n, value, Kind::Real, |x| x)
}

/// `fmi2SetInteger`.
///
/// # Safety
/// `c` from `fmi2Instantiate`; arrays of length `n`.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetInteger(
    c: *mut c_void,
    vr: *const c_uint,
    n: usize,
    value: *const c_int,
) -> Status {
    set_values(c, vr, n, value, Kind::Integer, f64::from)
}

/// `fmi2SetBoolean`.
///
/// # Safety
/// `c` from `fmi2Instantiate`; arrays of length `n`.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetBoolean(
    c: *mut c_void,
    vr: *const c_uint,
    n: usize,
    value: *const c_int,
) -> Status {
    set_values(c, vr, n, value, Kind::Boolean, |b| {
        f64::from(u8::from(b != 0))
    })
}

/// `fmi2SetString`: there are no string variables.
///
/// # Safety
/// `c` from `fmi2Instantiate`; arrays of length `n`.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetString(
    c: *mut c_void,
    vr: *const c_uint,
    n: usize,
    _value: *const *const c_char,
) -> Status {
    guard(c, |_| {
        // SAFETY: the importer passes an array of length n.
        match unsafe { slice(vr, n)? }.first() {
            Some(r) => Err(FmuError::UnknownVr(*r)),
            None => Ok(OK),
        }
    })
}

/// `fmi2GetFMUstate`: a new snapshot, or overwrites the one `*state` points to.
///
/// # Safety
/// `c` from `fmi2Instantiate`; `state` a valid pointer to NULL or to a state from this API.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetFMUstate(c: *mut c_void, state: *mut *mut c_void) -> Status {
    guard(c, |comp| {
        if state.is_null() {
            return Err(FmuError::Argument("NULL FMUstate pointer"));
        }
        let snap = comp.inst.snapshot()?;
        // SAFETY: `state` is a valid pointer (checked non-NULL); *state is NULL or a
        // Box<Snapshot> from this function.
        unsafe {
            if (*state).is_null() {
                *state = Box::into_raw(Box::new(snap)) as *mut c_void;
            } else {
                *(*state as *mut crate::instance::Snapshot) = snap;
            }
        }
        Ok(OK)
    })
}

/// `fmi2SetFMUstate`.
///
/// # Safety
/// `c` from `fmi2Instantiate`; `state` NULL or from `fmi2GetFMUstate`/`fmi2DeSerializeFMUstate`.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetFMUstate(c: *mut c_void, state: *mut c_void) -> Status {
    guard(c, |comp| {
        // SAFETY: NULL or a live Box<Snapshot> from this API.
        let snap = unsafe { (state as *const crate::instance::Snapshot).as_ref() }
            .ok_or(FmuError::Argument("NULL FMUstate"))?;
        comp.inst.restore(snap).map(|_| OK)
    })
}

/// `fmi2FreeFMUstate`: frees `*state` and sets it to NULL.
///
/// # Safety
/// `c` from `fmi2Instantiate`; `state` NULL or a pointer to NULL or to a state from this API.
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeFMUstate(c: *mut c_void, state: *mut *mut c_void) -> Status {
    guard(c, |_| {
        if state.is_null() {
            return Ok(OK);
        }
        // SAFETY: *state is NULL or a Box<Snapshot> from this API, freed once here.
        unsafe {
            if !(*state).is_null() {
                drop(Box::from_raw(*state as *mut crate::instance::Snapshot));
                *state = std::ptr::null_mut();
            }
        }
        Ok(OK)
    })
}

/// `fmi2SerializedFMUstateSize`.
///
/// # Safety
/// `c` from `fmi2Instantiate`; `state` from this API; `size` writable.
#[no_mangle]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
    c: *mut c_void,
    state: *mut c_void,
    size: *mut usize,
) -> Status {
    guard(c, |_| {
        // SAFETY: NULL or a live Box<Snapshot>; `size` NULL or writable.
        unsafe {
            let snap = (state as *const crate::instance::Snapshot)
                .as_ref()
                .ok_or(FmuError::Argument("NULL FMUstate"))?;
            let size = size.as_mut().ok_or(FmuError::Argument("NULL size"))?;
            *size = snap.to_bytes().len();
        }
        Ok(OK)
    })
}

/// `fmi2SerializeFMUstate`.
///
/// # Safety
/// `c` from `fmi2Instantiate`; `state` from this API; `bytes` writable for `size` bytes.
#[no_mangle]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: *mut c_void,
    state: *mut c_void,
    bytes: *mut c_char,
    size: usize,
) -> Status {
    guard(c, |_| {
        // SAFETY: NULL or a live Box<Snapshot>; `bytes` holds `size` bytes.
        let (snap, out) = unsafe {
            (
                (state as *const crate::instance::Snapshot)
                    .as_ref()
                    .ok_or(FmuError::Argument("NULL FMUstate"))?,
                slice_mut(bytes as *mut u8, size)?,
            )
        };
        let b = snap.to_bytes();
        if b.len() != size {
            return Err(FmuError::Argument(
                "size differs from fmi2SerializedFMUstateSize",
            ));
        }
        out.copy_from_slice(&b);
        Ok(OK)
    })
}

/// `fmi2DeSerializeFMUstate`: a new state (or overwrites `*state`).
///
/// # Safety
/// `c` from `fmi2Instantiate`; `bytes` readable for `size` bytes; `state` valid.
#[no_mangle]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: *mut c_void,
    bytes: *const c_char,
    size: usize,
    state: *mut *mut c_void,
) -> Status {
    guard(c, |_| {
        if state.is_null() {
            return Err(FmuError::Argument("NULL FMUstate pointer"));
        }
        // SAFETY: `bytes` holds `size` bytes.
        let snap =
            crate::instance::Snapshot::from_bytes(unsafe { slice(bytes as *const u8, size)? })?;
        // SAFETY: `state` valid; *state NULL or a Box<Snapshot> from this API.
        unsafe {
            if (*state).is_null() {
                *state = Box::into_raw(Box::new(snap)) as *mut c_void;
            } else {
                *(*state as *mut crate::instance::Snapshot) = snap;
            }
        }
        Ok(OK)
    })
}

/// `fmi2GetDirectionalDerivative`: not provided (capability flag false).
///
/// # Safety
/// `c` from `fmi2Instantiate`.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: *mut c_void,
    _vu: *const c_uint,
    _nu: usize,
    _vk: *const c_uint,
    _nk: usize,
    _dvk: *const f64,
    _dvu: *mut f64,
) -> Status {
    guard(c, |_| {
        Err(FmuError::Argument(
            "directional derivatives are not provided",
        ))
    })
}

/// `fmi2SetRealInputDerivatives`: not provided (canInterpolateInputs = false).
///
/// # Safety
/// `c` from `fmi2Instantiate`.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: *mut c_void,
    _vr: *const c_uint,
    _n: usize,
    _order: *const c_int,
    _value: *const f64,
) -> Status {
    guard(c, |_| {
        Err(FmuError::Argument("input derivatives are not supported"))
    })
}

/// `fmi2GetRealOutputDerivatives`: not provided (maxOutputDerivativeOrder = 0).
///
/// # Safety
/// `c` from `fmi2Instantiate`.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: *mut c_void,
    _vr: *const c_uint,
    _n: usize,
    _order: *const c_int,
    _value: *mut f64,
) -> Status {
    guard(c, |_| {
        Err(FmuError::Argument("output derivatives are not provided"))
    })
}

/// `fmi2DoStep`: synchronous; see the instance module for how steps are split.
///
/// # Safety
/// `c` from `fmi2Instantiate`.
#[no_mangle]
pub unsafe extern "C" fn fmi2DoStep(
    c: *mut c_void,
    t: f64,
    h: f64,
    _no_set_prior_state: c_int,
) -> Status {
    guard(c, |comp| comp.inst.do_step(t, h).map(|_| OK))
}

/// `fmi2CancelStep`: steps are synchronous, nothing to cancel.
///
/// # Safety
/// `c` from `fmi2Instantiate`.
#[no_mangle]
pub unsafe extern "C" fn fmi2CancelStep(c: *mut c_void) -> Status {
    guard(c, |_| {
        Err(FmuError::Argument(
            "doStep is synchronous; nothing to cancel",
        ))
    })
}

macro_rules! status_getter {
    ($name:ident, $t:ty) => {
        /// Asynchronous-step status query: steps are synchronous, so `Discard`.
        ///
        /// # Safety
        /// `c` from `fmi2Instantiate`.
        #[no_mangle]
        pub unsafe extern "C" fn $name(c: *mut c_void, _kind: c_int, _value: *mut $t) -> Status {
            guard(c, |_| Ok(DISCARD))
        }
    };
}
status_getter!(fmi2GetStatus, c_int);
status_getter!(fmi2GetRealStatus, f64);
status_getter!(fmi2GetIntegerStatus, c_int);
status_getter!(fmi2GetBooleanStatus, c_int);
status_getter!(fmi2GetStringStatus, *const c_char);
