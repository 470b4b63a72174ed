//! The FMI 3.0 co-simulation C API: thin shims over [`Instance`], the same as [`crate::fmi2`]
//! with the FMI 3 types (`Float64`, `Int32`, one-byte `Boolean`, array lengths on both sides).
//! Parameters are structural: settable in the Instantiated state (and until initialisation
//! ends). Model exchange, scheduled execution, clocks, event mode and derivatives are not
//! provided: those entry points exist (importers resolve every symbol) and return `Error` with a
//! log message.

use crate::ffi::{slice, slice_mut, Logs, ERROR};
use crate::instance::{FmuError, Instance, Snapshot};
use crate::vars::{self, Kind};
use std::ffi::{c_char, c_int, c_uint, c_void, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

type Status = c_int;
const OK: Status = 0;

type LogMessage = unsafe extern "C" fn(*mut c_void, Status, *const c_char, *const c_char);

/// What an `fmi3Instance` points to.
#[derive(Debug)]
pub struct Component {
    inst: Instance,
    logger: Option<LogMessage>,
    env: *mut c_void,
    logging_on: bool,
}

impl Component {
    fn log(&self, status: Status, category: &str, message: &str) {
        let Some(logger) = self.logger else { return };
        if status == OK && !self.logging_on {
            return;
        }
        let msg = CString::new(message.replace('\0', " ")).unwrap_or_default();
        let cat = CString::new(category).unwrap_or_default();
        // SAFETY: the callback was given at instantiate and stays valid for the instance's life;
        // both strings are NUL-terminated and outlive the call.
        unsafe { logger(self.env, status, cat.as_ptr(), msg.as_ptr()) };
    }
}

impl Logs for Component {
    fn log_status(&self, status: c_int, message: &str) {
        let category = if status == ERROR {
            "logStatusError"
        } else {
            "logStatusFatal"
        };
        self.log(status, category, message);
    }
}

fn guard(c: *mut c_void, f: impl FnOnce(&mut Component) -> Result<Status, FmuError>) -> Status {
    // SAFETY: a non-NULL fmi3Instance is a pointer returned by fmi3InstantiateCoSimulation
    // (Box::into_raw) and not yet freed; the standard forbids concurrent calls on one instance.
    unsafe { crate::ffi::guard(c as *mut Component, f) }
}

static VERSION: &CStr = c"3.0";

/// `fmi3GetVersion`.
#[no_mangle]
pub extern "C" fn fmi3GetVersion() -> *const c_char {
    VERSION.as_ptr()
}

/// `fmi3InstantiateCoSimulation`: checks the instantiation token; event mode and early return
/// are not supported (both must be false).
///
/// # Safety
/// Strings NULL or NUL-terminated; `log_message` NULL or a valid callback.
#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateCoSimulation(
    _instance_name: *const c_char,
    token: *const c_char,
    _resource_path: *const c_char,
    _visible: bool,
    logging_on: bool,
    event_mode_used: bool,
    early_return_allowed: bool,
    _required_intermediate: *const c_uint,
    _n_required_intermediate: usize,
    env: *mut c_void,
    log_message: Option<LogMessage>,
    _intermediate_update: *mut c_void,
) -> *mut c_void {
    let r = catch_unwind(|| {
        let comp = Component {
            inst: Instance::new(),
            logger: log_message,
            env,
            logging_on,
        };
        let given = if token.is_null() {
            None
        } else {
            // SAFETY: a non-NULL token is NUL-terminated.
            Some(
                unsafe { CStr::from_ptr(token) }
                    .to_string_lossy()
                    .into_owned(),
            )
        };
        let expected = vars::token();
        if given.as_deref() != Some(expected.as_str()) {
            comp.log(
                ERROR,
                "logStatusError",
                &format!("instantiation token {given:?} does not match this library's {expected}"),
            );
            return std::ptr::null_mut();
        }
        if event_mode_used || early_return_allowed {
            comp.log(
                ERROR,
                "logStatusError",
                "event mode and early return are not supported",
            );
            return std::ptr::null_mut();
        }
        Box::into_raw(Box::new(comp)) as *mut c_void
    });
    r.unwrap_or(std::ptr::null_mut())
}

/// `fmi3InstantiateModelExchange`: not provided, returns NULL.
#[no_mangle]
pub extern "C" fn fmi3InstantiateModelExchange(
    _instance_name: *const c_char,
    _token: *const c_char,
    _resource_path: *const c_char,
    _visible: bool,
    _logging_on: bool,
    _env: *mut c_void,
    _log_message: *mut c_void,
) -> *mut c_void {
    std::ptr::null_mut()
}

/// `fmi3InstantiateScheduledExecution`: not provided, returns NULL.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub extern "C" fn fmi3InstantiateScheduledExecution(
    _instance_name: *const c_char,
    _token: *const c_char,
    _resource_path: *const c_char,
    _visible: bool,
    _logging_on: bool,
    _env: *mut c_void,
    _log_message: *mut c_void,
    _clock_update: *mut c_void,
    _lock: *mut c_void,
    _unlock: *mut c_void,
) -> *mut c_void {
    std::ptr::null_mut()
}

/// `fmi3FreeInstance`. The instance owns no threads (the solver runs sequentially).
///
/// # Safety
/// `c` NULL or from `fmi3InstantiateCoSimulation`, not used afterwards.
#[no_mangle]
pub unsafe extern "C" fn fmi3FreeInstance(c: *mut c_void) {
    if c.is_null() {
        return;
    }
    // SAFETY: from Box::into_raw at instantiate; the importer does not use it again.
    let b = unsafe { Box::from_raw(c as *mut Component) };
    let _ = catch_unwind(AssertUnwindSafe(move || drop(b)));
}

/// `fmi3SetDebugLogging`.
///
/// # Safety
/// `c` from instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi3SetDebugLogging(
    c: *mut c_void,
    logging_on: bool,
    _n: usize,
    _categories: *const *const c_char,
) -> Status {
    guard(c, |comp| {
        comp.logging_on = logging_on;
        Ok(OK)
    })
}

/// `fmi3EnterInitializationMode`.
///
/// # Safety
/// `c` from instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi3EnterInitializationMode(
    c: *mut c_void,
    _tolerance_defined: bool,
    _tolerance: f64,
    start_time: f64,
    _stop_time_defined: bool,
    _stop_time: f64,
) -> Status {
    guard(c, |comp| {
        comp.inst.enter_initialization(start_time).map(|_| OK)
    })
}

/// `fmi3ExitInitializationMode`: builds the mesh, solves the steady initial flow, enters Step
/// Mode.
///
/// # Safety
/// `c` from instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi3ExitInitializationMode(c: *mut c_void) -> Status {
    guard(c, |comp| {
        comp.inst.exit_initialization()?;
        let dofs = comp.inst.dofs();
        comp.log(OK, "logInfo", &format!("2D model ready: {dofs} unknowns"));
        Ok(OK)
    })
}

/// `fmi3Terminate`.
///
/// # Safety
/// `c` from instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi3Terminate(c: *mut c_void) -> Status {
    guard(c, |comp| comp.inst.terminate().map(|_| OK))
}

/// `fmi3Reset`.
///
/// # Safety
/// `c` from instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi3Reset(c: *mut c_void) -> Status {
    guard(c, |comp| {
        comp.inst.reset();
        Ok(OK)
    })
}

fn get_values<T>(
    c: *mut c_void,
    vr: *const c_uint,
    n: usize,
    out: *mut T,
    n_out: usize,
    kind: Kind,
    conv: fn(f64) -> T,
) -> Status {
    guard(c, |comp| {
        if n_out != n {
            return Err(FmuError::Argument(
                "nValues differs (all variables are scalars)",
            ));
        }
        // SAFETY: the importer passes arrays of the given lengths (FMI 3.0 §2.2.6).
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
    n_vals: usize,
    kind: Kind,
    conv: fn(T) -> f64,
) -> Status {
    guard(c, |comp| {
        if n_vals != n {
            return Err(FmuError::Argument(
                "nValues differs (all variables are scalars)",
            ));
        }
        // SAFETY: the importer passes arrays of the given lengths (FMI 3.0 §2.2.6).
        let (vr, vals) = unsafe { (slice(vr, n)?, slice(vals, n)?) };
        for (r, v) in vr.iter().zip(vals) {
            comp.inst.set(*r, kind, conv(*v))?;
        }
        Ok(OK)
    })
}

/// `fmi3GetFloat64`.
///
/// # Safety
/// `c` from instantiate; arrays of the given lengths.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetFloat64(
    c: *mut c_void,
    vr: *const c_uint,
    n: usize,
    values: *mut f64,
    n_values: usize,
) -> Status {
    get_values(c, vr, n, values, n_values, Kind::Real, |x| x)
}

/// `fmi3GetInt32`.
///
/// # Safety
/// `c` from instantiate; arrays of the given lengths.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetInt32(
    c: *mut c_void,
    vr: *const c_uint,
    n: usize,
    values: *mut i32,
    n_values: usize,
) -> Status {
    get_values(c, vr, n, values, n_values, Kind::Integer, |x| x as i32)
}

/// `fmi3GetBoolean` (one byte per value, written as 0 or 1).
///
/// # Safety
/// `c` from instantiate; arrays of the given lengths.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetBoolean(
    c: *mut c_void,
    vr: *const c_uint,
    n: usize,
    values: *mut u8,
    n_values: usize,
) -> Status {
    get_values(c, vr, n, values, n_values, Kind::Boolean, |x| {
        u8::from(x != 0.0)
    })
}

/// `fmi3SetFloat64`.
///
/// # Safety
/// `c` from instantiate; arrays of the given lengths.
#[no_mangle]
pub unsafe extern "C" fn fmi3SetFloat64(
    c: *mut c_void,
    vr: *const c_uint,
    n: usize,
    values: *const f64,
    n_values: usize,
) -> Status {
    set_values(c, vr, n, values, n_values, Kind::Real, |x| x)
}

/// `fmi3SetInt32`.
///
/// # Safety
/// `c` from instantiate; arrays of the given lengths.
#[no_mangle]
pub unsafe extern "C" fn fmi3SetInt32(
    c: *mut c_void,
    vr: *const c_uint,
    n: usize,
    values: *const i32,
    n_values: usize,
) -> Status {
    set_values(c, vr, n, values, n_values, Kind::Integer, f64::from)
}

/// `fmi3SetBoolean` (read as bytes: any non-zero byte is true).
///
/// # Safety
/// `c` from instantiate; arrays of the given lengths.
#[no_mangle]
pub unsafe extern "C" fn fmi3SetBoolean(
    c: *mut c_void,
    vr: *const c_uint,
    n: usize,
    values: *const u8,
    n_values: usize,
) -> Status {
    set_values(c, vr, n, values, n_values, Kind::Boolean, |b| {
        f64::from(u8::from(b != 0))
    })
}

macro_rules! no_such_type {
    ($get:ident, $set:ident, $t:ty) => {
        /// Getter of a type this FMU has no variables of: any reference is unknown.
        ///
        /// # Safety
        /// `c` from instantiate; `vr` holds `n` references.
        #[no_mangle]
        pub unsafe extern "C" fn $get(
            c: *mut c_void,
            vr: *const c_uint,
            n: usize,
            _values: *mut $t,
            _n_values: usize,
        ) -> Status {
            guard(c, |_| {
                // SAFETY: the importer passes n references.
                match unsafe { slice(vr, n)? }.first() {
                    Some(r) => Err(FmuError::UnknownVr(*r)),
                    None => Ok(OK),
                }
            })
        }

        /// Setter of a type this FMU has no variables of: any reference is unknown.
        ///
        /// # Safety
        /// `c` from instantiate; `vr` holds `n` references.
        #[no_mangle]
        pub unsafe extern "C" fn $set(
            c: *mut c_void,
            vr: *const c_uint,
            n: usize,
            _values: *const $t,
            _n_values: usize,
        ) -> Status {
            guard(c, |_| {
                // SAFETY: the importer passes n references.
                match unsafe { slice(vr, n)? }.first() {
                    Some(r) => Err(FmuError::UnknownVr(*r)),
                    None => Ok(OK),
                }
            })
        }
    };
}
no_such_type!(fmi3GetFloat32, fmi3SetFloat32, f32);
no_such_type!(fmi3GetInt8, fmi3SetInt8, i8);
no_such_type!(fmi3GetUInt8, fmi3SetUInt8, u8);
no_such_type!(fmi3GetInt16, fmi3SetInt16, i16);
no_such_type!(fmi3GetUInt16, fmi3SetUInt16, u16);
no_such_type!(fmi3GetUInt32, fmi3SetUInt32, u32);
no_such_type!(fmi3GetInt64, fmi3SetInt64, i64);
no_such_type!(fmi3GetUInt64, fmi3SetUInt64, u64);
no_such_type!(fmi3GetString, fmi3SetString, *const c_char);

/// `fmi3GetBinary`: no binary variables.
///
/// # Safety
/// `c` from instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetBinary(
    c: *mut c_void,
    _vr: *const c_uint,
    _n: usize,
    _sizes: *mut usize,
    _values: *mut *const u8,
    _n_values: usize,
) -> Status {
    guard(c, |_| {
        Err(FmuError::Argument("this FMU has no Binary variables"))
    })
}

/// `fmi3SetBinary`: no binary variables.
///
/// # Safety
/// `c` from instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi3SetBinary(
    c: *mut c_void,
    _vr: *const c_uint,
    _n: usize,
    _sizes: *const usize,
    _values: *const *const u8,
    _n_values: usize,
) -> Status {
    guard(c, |_| {
        Err(FmuError::Argument("this FMU has no Binary variables"))
    })
}

/// `fmi3GetFMUState`: a new snapshot, or overwrites the one `*state` points to.
///
/// # Safety
/// `c` from instantiate; `state` valid, pointing to NULL or a state from this API.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetFMUState(c: *mut c_void, state: *mut *mut c_void) -> Status {
    guard(c, |comp| {
        if state.is_null() {
            return Err(FmuError::Argument("NULL FMUState pointer"));
        }
        let snap = comp.inst.snapshot()?;
        // SAFETY: `state` non-NULL and valid; *state NULL or a Box<Snapshot> of this API.
        unsafe { store(state, snap) };
        Ok(OK)
    })
}

/// Stores `snap` in `*state` (a new box when NULL).
///
/// # Safety
/// `state` valid; `*state` NULL or a live `Box<Snapshot>` from this API.
unsafe fn store(state: *mut *mut c_void, snap: Snapshot) {
    // SAFETY: by the contract above.
    unsafe {
        if (*state).is_null() {
            *state = Box::into_raw(Box::new(snap)) as *mut c_void;
        } else {
            *(*state as *mut Snapshot) = snap;
        }
    }
}

/// # Safety
/// `state` NULL or a live `Box<Snapshot>` from this API.
unsafe fn snapshot_ref<'a>(state: *mut c_void) -> Result<&'a Snapshot, FmuError> {
    // SAFETY: by the contract above.
    unsafe { (state as *const Snapshot).as_ref() }.ok_or(FmuError::Argument("NULL FMUState"))
}

/// `fmi3SetFMUState`.
///
/// # Safety
/// `c` from instantiate; `state` NULL or from this API.
#[no_mangle]
pub unsafe extern "C" fn fmi3SetFMUState(c: *mut c_void, state: *mut c_void) -> Status {
    guard(c, |comp| {
        // SAFETY: NULL or a state of this API.
        let snap = unsafe { snapshot_ref(state)? };
        comp.inst.restore(snap).map(|_| OK)
    })
}

/// `fmi3FreeFMUState`: frees `*state` and sets it to NULL.
///
/// # Safety
/// `c` from instantiate; `state` NULL or pointing to NULL or a state from this API.
#[no_mangle]
pub unsafe extern "C" fn fmi3FreeFMUState(c: *mut c_void, state: *mut *mut c_void) -> Status {
    guard(c, |_| {
        if state.is_null() {
            return Ok(OK);
        }
        // SAFETY: *state NULL or a Box<Snapshot> of this API, freed once here.
        unsafe {
            if !(*state).is_null() {
                drop(Box::from_raw(*state as *mut Snapshot));
                *state = std::ptr::null_mut();
            }
        }
        Ok(OK)
    })
}

/// `fmi3SerializedFMUStateSize`.
///
/// # Safety
/// `c` from instantiate; `state` from this API; `size` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn fmi3SerializedFMUStateSize(
    c: *mut c_void,
    state: *mut c_void,
    size: *mut usize,
) -> Status {
    guard(c, |_| {
        // SAFETY: NULL or a state of this API; `size` NULL or writable.
        unsafe {
            let snap = snapshot_ref(state)?;
            *size.as_mut().ok_or(FmuError::Argument("NULL size"))? = snap.to_bytes().len();
        }
        Ok(OK)
    })
}

/// `fmi3SerializeFMUState`.
///
/// # Safety
/// `c` from instantiate; `state` from this API; `bytes` writable for `size` bytes.
#[no_mangle]
pub unsafe extern "C" fn fmi3SerializeFMUState(
    c: *mut c_void,
    state: *mut c_void,
    bytes: *mut u8,
    size: usize,
) -> Status {
    guard(c, |_| {
        // SAFETY: NULL or a state of this API; `bytes` holds `size` bytes.
        let (snap, out) = unsafe { (snapshot_ref(state)?, slice_mut(bytes, size)?) };
        let b = snap.to_bytes();
        if b.len() != size {
            return Err(FmuError::Argument(
                "size differs from fmi3SerializedFMUStateSize",
            ));
        }
        out.copy_from_slice(&b);
        Ok(OK)
    })
}

/// `fmi3DeserializeFMUState`: a new state (or overwrites `*state`).
///
/// # Safety
/// `c` from instantiate; `bytes` readable for `size` bytes; `state` valid.
#[no_mangle]
pub unsafe extern "C" fn fmi3DeserializeFMUState(
    c: *mut c_void,
    bytes: *const u8,
    size: usize,
    state: *mut *mut c_void,
) -> Status {
    guard(c, |_| {
        if state.is_null() {
            return Err(FmuError::Argument("NULL FMUState pointer"));
        }
        // SAFETY: `bytes` holds `size` bytes.
        let snap = Snapshot::from_bytes(unsafe { slice(bytes, size)? })?;
        // SAFETY: `state` valid; *state NULL or a state of this API.
        unsafe { store(state, snap) };
        Ok(OK)
    })
}

/// `fmi3DoStep`: synchronous, never requests events or returns early.
///
/// # Safety
/// `c` from instantiate; the out-pointers NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn fmi3DoStep(
    c: *mut c_void,
    t: f64,
    h: f64,
    _no_set_prior_state: bool,
    event_handling_needed: *mut bool,
    terminate_simulation: *mut bool,
    early_return: *mut bool,
    last_successful_time: *mut f64,
) -> Status {
    guard(c, |comp| {
        let r = comp.inst.do_step(t, h);
        // SAFETY: each out-pointer is NULL or writable (FMI 3.0 §4.2.1).
        unsafe {
            for p in [event_handling_needed, terminate_simulation, early_return] {
                if let Some(p) = p.as_mut() {
                    *p = false;
                }
            }
            if let Some(p) = last_successful_time.as_mut() {
                *p = comp.inst.time();
            }
        }
        r.map(|_| OK)
    })
}

macro_rules! not_provided {
    ($name:ident, $what:literal $(, $arg:ident : $t:ty)*) => {
        #[doc = concat!("`", stringify!($name), "`: ", $what, " (returns Error and logs).")]
        ///
        /// # Safety
        /// `c` NULL or from instantiate.
        #[no_mangle]
        pub unsafe extern "C" fn $name(c: *mut c_void $(, $arg: $t)*) -> Status {
            $(let _ = $arg;)*
            guard(c, |_| Err(FmuError::Argument(concat!(stringify!($name), ": ", $what))))
        }
    };
}

not_provided!(fmi3EnterEventMode, "event mode is not supported");
not_provided!(
    fmi3EnterStepMode,
    "only needed with event mode, which is not supported"
);
not_provided!(
    fmi3EnterConfigurationMode,
    "structural parameters are set in the Instantiated state"
);
not_provided!(
    fmi3ExitConfigurationMode,
    "structural parameters are set in the Instantiated state"
);
not_provided!(fmi3GetClock, "this FMU has no clocks", vr: *const c_uint, n: usize, v: *mut u8);
not_provided!(fmi3SetClock, "this FMU has no clocks", vr: *const c_uint, n: usize, v: *const u8);
not_provided!(fmi3GetNumberOfVariableDependencies, "dependencies are not provided",
    vr: c_uint, n: *mut usize);
not_provided!(fmi3GetVariableDependencies, "dependencies are not provided",
    dependent: c_uint, element_dep: *mut usize, independents: *mut c_uint,
    element_ind: *mut usize, kinds: *mut c_int, n: usize);
not_provided!(fmi3GetDirectionalDerivative, "derivatives are not provided",
    unknowns: *const c_uint, nu: usize, knowns: *const c_uint, nk: usize,
    seed: *const f64, ns: usize, sens: *mut f64, nsens: usize);
not_provided!(fmi3GetAdjointDerivative, "derivatives are not provided",
    unknowns: *const c_uint, nu: usize, knowns: *const c_uint, nk: usize,
    seed: *const f64, ns: usize, sens: *mut f64, nsens: usize);
not_provided!(fmi3GetIntervalDecimal, "this FMU has no clocks",
    vr: *const c_uint, n: usize, iv: *mut f64, q: *mut c_int);
not_provided!(fmi3GetIntervalFraction, "this FMU has no clocks",
    vr: *const c_uint, n: usize, cn: *mut u64, rs: *mut u64, q: *mut c_int);
not_provided!(fmi3GetShiftDecimal, "this FMU has no clocks",
    vr: *const c_uint, n: usize, sh: *mut f64);
not_provided!(fmi3GetShiftFraction, "this FMU has no clocks",
    vr: *const c_uint, n: usize, cn: *mut u64, rs: *mut u64);
not_provided!(fmi3SetIntervalDecimal, "this FMU has no clocks",
    vr: *const c_uint, n: usize, iv: *const f64);
not_provided!(fmi3SetIntervalFraction, "this FMU has no clocks",
    vr: *const c_uint, n: usize, cn: *const u64, rs: *const u64);
not_provided!(fmi3SetShiftDecimal, "this FMU has no clocks",
    vr: *const c_uint, n: usize, sh: *const f64);
not_provided!(fmi3SetShiftFraction, "this FMU has no clocks",
    vr: *const c_uint, n: usize, cn: *const u64, rs: *const u64);
not_provided!(fmi3EvaluateDiscreteStates, "model exchange is not provided");
not_provided!(fmi3UpdateDiscreteStates, "event mode is not supported",
    a: *mut bool, b: *mut bool, cc: *mut bool, d: *mut bool, e: *mut bool, f: *mut f64);
not_provided!(
    fmi3EnterContinuousTimeMode,
    "model exchange is not provided"
);
not_provided!(fmi3CompletedIntegratorStep, "model exchange is not provided",
    no_set: bool, enter: *mut bool, term: *mut bool);
not_provided!(fmi3SetTime, "model exchange is not provided", t: f64);
not_provided!(fmi3SetContinuousStates, "model exchange is not provided",
    x: *const f64, n: usize);
not_provided!(fmi3GetContinuousStateDerivatives, "model exchange is not provided",
    x: *mut f64, n: usize);
not_provided!(fmi3GetEventIndicators, "model exchange is not provided", x: *mut f64, n: usize);
not_provided!(fmi3GetContinuousStates, "model exchange is not provided", x: *mut f64, n: usize);
not_provided!(fmi3GetNominalsOfContinuousStates, "model exchange is not provided",
    x: *mut f64, n: usize);
not_provided!(fmi3GetNumberOfEventIndicators, "model exchange is not provided", n: *mut usize);
not_provided!(fmi3GetNumberOfContinuousStates, "model exchange is not provided", n: *mut usize);
not_provided!(fmi3GetOutputDerivatives, "output derivatives are not provided",
    vr: *const c_uint, n: usize, orders: *const c_int, v: *mut f64, nv: usize);
not_provided!(fmi3ActivateModelPartition, "scheduled execution is not provided",
    clock: c_uint, t: f64);
