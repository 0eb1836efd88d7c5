//! FMI 3.0 co-simulation entry points: thin shells over [`crate::model::Instance`], like
//! [`crate::fmi2`]. Model Exchange and Scheduled Execution instantiation return NULL with a
//! logged reason; the functions of those interfaces, FMU state, derivatives and clocks return
//! `fmi3Error` with a logged reason (an importer binds every symbol).

use crate::ffi::{slice, slice_mut, string};
use crate::model::{Instance, ModelError, State, VR_SCENE};
use crate::xml::VR_TIME;
use crate::{Logger, LoggerFn};
use std::ffi::{CStr, CString, c_char, c_int, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};

/// `fmi3Status`
pub type Fmi3Status = c_int;
/// fmi3OK
pub const OK: Fmi3Status = 0;
/// fmi3Discard
pub const DISCARD: Fmi3Status = 2;
/// fmi3Error
pub const ERROR: Fmi3Status = 3;
/// fmi3Fatal
pub const FATAL: Fmi3Status = 4;

/// `fmi3DependencyKind` (an enum in C: passed as int)
pub type Fmi3DependencyKind = c_int;
/// `fmi3IntervalQualifier` (an enum in C: passed as int)
pub type Fmi3IntervalQualifier = c_int;

/// `fmi3LogMessageCallback`
pub type Fmi3LogMessage =
    Option<unsafe extern "C" fn(*mut c_void, c_int, *const c_char, *const c_char)>;
/// `fmi3IntermediateUpdateCallback` (not used)
pub type Fmi3IntermediateUpdate =
    Option<unsafe extern "C" fn(*mut c_void, f64, bool, bool, bool, bool, *mut bool, *mut f64)>;
/// `fmi3ClockUpdateCallback` (not used)
pub type Fmi3ClockUpdate = Option<unsafe extern "C" fn(*mut c_void)>;
/// `fmi3LockPreemptionCallback` (not used)
pub type Fmi3LockPreemption = Option<unsafe extern "C" fn()>;
/// `fmi3UnlockPreemptionCallback` (not used)
pub type Fmi3UnlockPreemption = Option<unsafe extern "C" fn()>;

/// What an `fmi3Instance` points to.
pub struct Component {
    log: Logger,
    inst: Instance,
    scene_name: CString,
}

fn with(c: *mut c_void, call: &str, f: impl FnOnce(&mut Component) -> Fmi3Status) -> Fmi3Status {
    if c.is_null() {
        return ERROR;
    }
    // SAFETY: a non-null fmi3Instance is a pointer this library returned from
    // fmi3InstantiateCoSimulation and that the importer has not freed.
    let comp = unsafe { &mut *(c as *mut Component) };
    match catch_unwind(AssertUnwindSafe(|| f(comp))) {
        Ok(s) => s,
        Err(_) => {
            comp.log.emit(
                FATAL,
                "logStatusFatal",
                &format!("{call}: internal error (panic caught)"),
            );
            comp.inst.state = State::Error;
            ERROR
        }
    }
}

/// OK, or the error logged as `call: error` and ERROR.
fn done(r: Result<(), ModelError>, comp: &mut Component, call: &str) -> Fmi3Status {
    match r {
        Ok(()) => OK,
        Err(e) => fail(comp, call, e),
    }
}

fn fail(comp: &mut Component, call: &str, e: ModelError) -> Fmi3Status {
    comp.log
        .emit(ERROR, "logStatusError", &format!("{call}: {e}"));
    ERROR
}

fn unsupported(c: *mut c_void, call: &str) -> Fmi3Status {
    with(c, call, |comp| {
        comp.log.emit(
            ERROR,
            "logStatusError",
            &format!("{call} is not supported by this FMU"),
        );
        ERROR
    })
}

fn no_vars(c: *mut c_void, call: &str, vr: *const u32, nvr: usize) -> Fmi3Status {
    with(c, call, |comp| {
        // SAFETY: FMI 3.0 argument rules
        match unsafe { slice(vr, nvr) } {
            Some([]) => OK,
            Some(v) => fail(comp, call, ModelError::UnknownVr(v[0])),
            None => {
                comp.log
                    .emit(ERROR, "logStatusError", &format!("{call}: NULL array"));
                ERROR
            }
        }
    })
}

static VERSION: &CStr = c"3.0";

/// fmi3GetVersion
#[unsafe(no_mangle)]
pub extern "C" fn fmi3GetVersion() -> *const c_char {
    VERSION.as_ptr()
}

/// fmi3SetDebugLogging
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetDebugLogging(
    c: *mut c_void,
    logging_on: bool,
    _n: usize,
    _categories: *const *const c_char,
) -> Fmi3Status {
    with(c, "fmi3SetDebugLogging", |comp| {
        comp.log.on = logging_on;
        OK
    })
}

fn refuse_kind(
    name: *const c_char,
    on: bool,
    env: *mut c_void,
    log: Fmi3LogMessage,
    what: &str,
) -> *mut c_void {
    // SAFETY: FMI 3.0 argument rules
    let name = unsafe { string(name) }.unwrap_or_else(|| "demeter".into());
    Logger::new(&name, on, log.map(LoggerFn::V3), env).emit(
        ERROR,
        "logStatusError",
        &format!("{what}: this FMU supports co-simulation only"),
    );
    std::ptr::null_mut()
}

/// fmi3InstantiateModelExchange (not supported: returns NULL)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3InstantiateModelExchange(
    instance_name: *const c_char,
    _token: *const c_char,
    _resource_path: *const c_char,
    _visible: bool,
    logging_on: bool,
    env: *mut c_void,
    log: Fmi3LogMessage,
) -> *mut c_void {
    catch_unwind(|| {
        refuse_kind(
            instance_name,
            logging_on,
            env,
            log,
            "fmi3InstantiateModelExchange",
        )
    })
    .unwrap_or(std::ptr::null_mut())
}

/// fmi3InstantiateScheduledExecution (not supported: returns NULL)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn fmi3InstantiateScheduledExecution(
    instance_name: *const c_char,
    _token: *const c_char,
    _resource_path: *const c_char,
    _visible: bool,
    logging_on: bool,
    env: *mut c_void,
    log: Fmi3LogMessage,
    _clock_update: Fmi3ClockUpdate,
    _lock: Fmi3LockPreemption,
    _unlock: Fmi3UnlockPreemption,
) -> *mut c_void {
    catch_unwind(|| {
        refuse_kind(
            instance_name,
            logging_on,
            env,
            log,
            "fmi3InstantiateScheduledExecution",
        )
    })
    .unwrap_or(std::ptr::null_mut())
}

/// fmi3InstantiateCoSimulation
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn fmi3InstantiateCoSimulation(
    instance_name: *const c_char,
    token: *const c_char,
    resource_path: *const c_char,
    _visible: bool,
    logging_on: bool,
    event_mode_used: bool,
    early_return_allowed: bool,
    _required: *const u32,
    _n_required: usize,
    env: *mut c_void,
    log: Fmi3LogMessage,
    _intermediate: Fmi3IntermediateUpdate,
) -> *mut c_void {
    catch_unwind(|| {
        // SAFETY: FMI 3.0 argument rules
        let (name, token, path) = unsafe {
            (
                string(instance_name).unwrap_or_else(|| "demeter".into()),
                string(token),
                string(resource_path),
            )
        };
        let logger = Logger::new(&name, logging_on, log.map(LoggerFn::V3), env);
        if event_mode_used || early_return_allowed {
            logger.emit(
                ERROR,
                "logStatusError",
                "fmi3InstantiateCoSimulation: event mode and early return are not supported",
            );
            return std::ptr::null_mut();
        }
        let inst = match crate::open_instance(&name, path.as_deref(), token.as_deref()) {
            Ok(i) => i,
            Err(e) => {
                logger.emit(
                    ERROR,
                    "logStatusError",
                    &format!("fmi3InstantiateCoSimulation: {e}"),
                );
                return std::ptr::null_mut();
            }
        };
        Box::into_raw(Box::new(Component {
            log: logger,
            inst,
            scene_name: CString::default(),
        })) as *mut c_void
    })
    .unwrap_or(std::ptr::null_mut())
}

/// fmi3FreeInstance
///
/// # Safety
/// `c` is null or an instance of this library not yet freed.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3FreeInstance(c: *mut c_void) {
    if c.is_null() {
        return;
    }
    let _ = catch_unwind(|| {
        // SAFETY: the pointer came from Box::into_raw in fmi3InstantiateCoSimulation
        drop(unsafe { Box::from_raw(c as *mut Component) });
    });
}

/// fmi3EnterInitializationMode
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3EnterInitializationMode(
    c: *mut c_void,
    _tolerance_defined: bool,
    _tolerance: f64,
    start_time: f64,
    _stop_time_defined: bool,
    _stop_time: f64,
) -> Fmi3Status {
    with(c, "fmi3EnterInitializationMode", |comp| {
        done(
            comp.inst
                .setup(start_time)
                .and_then(|()| comp.inst.enter_initialization()),
            comp,
            "fmi3EnterInitializationMode",
        )
    })
}

/// fmi3ExitInitializationMode (co-simulation without event mode: straight to step mode)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3ExitInitializationMode(c: *mut c_void) -> Fmi3Status {
    with(c, "fmi3ExitInitializationMode", |comp| {
        done(
            comp.inst.exit_initialization(),
            comp,
            "fmi3ExitInitializationMode",
        )
    })
}

/// fmi3EnterStepMode (already in step mode without event mode)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3EnterStepMode(c: *mut c_void) -> Fmi3Status {
    with(c, "fmi3EnterStepMode", |comp| {
        if comp.inst.state == State::StepMode {
            OK
        } else {
            fail(
                comp,
                "fmi3EnterStepMode",
                ModelError::WrongState {
                    call: "fmi3EnterStepMode",
                    state: comp.inst.state,
                },
            )
        }
    })
}

/// fmi3Terminate
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3Terminate(c: *mut c_void) -> Fmi3Status {
    with(c, "fmi3Terminate", |comp| {
        done(comp.inst.terminate(), comp, "fmi3Terminate")
    })
}

/// fmi3Reset
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3Reset(c: *mut c_void) -> Fmi3Status {
    with(c, "fmi3Reset", |comp| {
        done(comp.inst.reset(), comp, "fmi3Reset")
    })
}

/// fmi3GetFloat64 (the ports, and the independent variable `time`)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetFloat64(
    c: *mut c_void,
    vr: *const u32,
    nvr: usize,
    values: *mut f64,
    n_values: usize,
) -> Fmi3Status {
    with(c, "fmi3GetFloat64", |comp| {
        // SAFETY: FMI 3.0 argument rules
        let (Some(vr), Some(out)) = (unsafe { slice(vr, nvr) }, unsafe {
            slice_mut(values, n_values)
        }) else {
            comp.log
                .emit(ERROR, "logStatusError", "fmi3GetFloat64: NULL array");
            return ERROR;
        };
        if out.len() != vr.len() {
            comp.log.emit(
                ERROR,
                "logStatusError",
                "fmi3GetFloat64: nValues differs from nValueReferences (no array variables)",
            );
            return ERROR;
        }
        for (r, o) in vr.iter().zip(out.iter_mut()) {
            if *r == VR_TIME {
                *o = comp.inst.time;
                continue;
            }
            match comp.inst.get_real(*r) {
                Ok(v) => *o = v,
                Err(e) => return fail(comp, "fmi3GetFloat64", e),
            }
        }
        OK
    })
}

/// fmi3SetFloat64
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetFloat64(
    c: *mut c_void,
    vr: *const u32,
    nvr: usize,
    values: *const f64,
    n_values: usize,
) -> Fmi3Status {
    with(c, "fmi3SetFloat64", |comp| {
        // SAFETY: FMI 3.0 argument rules
        let (Some(vr), Some(vals)) = (unsafe { slice(vr, nvr) }, unsafe {
            slice(values, n_values)
        }) else {
            comp.log
                .emit(ERROR, "logStatusError", "fmi3SetFloat64: NULL array");
            return ERROR;
        };
        if vals.len() != vr.len() {
            comp.log.emit(
                ERROR,
                "logStatusError",
                "fmi3SetFloat64: nValues differs from nValueReferences (no array variables)",
            );
            return ERROR;
        }
        for (r, v) in vr.iter().zip(vals) {
            if let Err(e) = comp.inst.set_real(*r, *v) {
                return fail(comp, "fmi3SetFloat64", e);
            }
        }
        OK
    })
}

/// fmi3GetString: the `scene` parameter
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetString(
    c: *mut c_void,
    vr: *const u32,
    nvr: usize,
    values: *mut *const c_char,
    n_values: usize,
) -> Fmi3Status {
    with(c, "fmi3GetString", |comp| {
        // SAFETY: FMI 3.0 argument rules
        let (Some(vr), Some(out)) = (unsafe { slice(vr, nvr) }, unsafe {
            slice_mut(values, n_values)
        }) else {
            comp.log
                .emit(ERROR, "logStatusError", "fmi3GetString: NULL array");
            return ERROR;
        };
        comp.scene_name = CString::new(comp.inst.scene_file.clone()).unwrap_or_default();
        for (r, o) in vr.iter().zip(out.iter_mut()) {
            if *r != VR_SCENE {
                return fail(comp, "fmi3GetString", ModelError::UnknownVr(*r));
            }
            *o = comp.scene_name.as_ptr();
        }
        OK
    })
}

/// fmi3SetString: the `scene` parameter (a file inside `resources/`)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetString(
    c: *mut c_void,
    vr: *const u32,
    nvr: usize,
    values: *const *const c_char,
    n_values: usize,
) -> Fmi3Status {
    with(c, "fmi3SetString", |comp| {
        // SAFETY: FMI 3.0 argument rules
        let (Some(vr), Some(vals)) = (unsafe { slice(vr, nvr) }, unsafe {
            slice(values, n_values)
        }) else {
            comp.log
                .emit(ERROR, "logStatusError", "fmi3SetString: NULL array");
            return ERROR;
        };
        for (r, v) in vr.iter().zip(vals) {
            if *r != VR_SCENE {
                return fail(comp, "fmi3SetString", ModelError::UnknownVr(*r));
            }
            // SAFETY: FMI 3.0 argument rules
            let Some(s) = (unsafe { string(*v) }) else {
                comp.log
                    .emit(ERROR, "logStatusError", "fmi3SetString: NULL string");
                return ERROR;
            };
            if let Err(e) = comp.inst.set_scene(&s) {
                return fail(comp, "fmi3SetString", e);
            }
        }
        OK
    })
}

/// fmi3DoStep
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn fmi3DoStep(
    c: *mut c_void,
    t: f64,
    h: f64,
    _no_set_prior: bool,
    event_handling_needed: *mut bool,
    terminate_simulation: *mut bool,
    early_return: *mut bool,
    last_successful_time: *mut f64,
) -> Fmi3Status {
    with(c, "fmi3DoStep", |comp| {
        let status = match comp.inst.do_step(t, h) {
            Ok(()) => OK,
            Err(e @ ModelError::CoSim(demeter::coupling::CoSimError::StepMismatch { .. })) => {
                comp.log
                    .emit(DISCARD, "logStatusDiscard", &format!("fmi3DoStep: {e}"));
                DISCARD
            }
            Err(e) => fail(comp, "fmi3DoStep", e),
        };
        // SAFETY: FMI 3.0 argument rules: the outputs are null or writable
        unsafe {
            if !event_handling_needed.is_null() {
                *event_handling_needed = false;
            }
            if !terminate_simulation.is_null() {
                *terminate_simulation = status == ERROR;
            }
            if !early_return.is_null() {
                *early_return = false;
            }
            if !last_successful_time.is_null() {
                *last_successful_time = comp.inst.time;
            }
        }
        status
    })
}

/// fmi3GetFloat32 (the FMU has no variables of this type: OK for an empty list, an unknown value reference otherwise)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetFloat32(
    c: *mut c_void,
    _a0: *const u32,
    _a1: usize,
    _a2: *mut f32,
    _a3: usize,
) -> Fmi3Status {
    no_vars(c, "fmi3GetFloat32", _a0, _a1)
}

/// fmi3GetInt8 (the FMU has no variables of this type: OK for an empty list, an unknown value reference otherwise)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetInt8(
    c: *mut c_void,
    _a0: *const u32,
    _a1: usize,
    _a2: *mut i8,
    _a3: usize,
) -> Fmi3Status {
    no_vars(c, "fmi3GetInt8", _a0, _a1)
}

/// fmi3GetUInt8 (the FMU has no variables of this type: OK for an empty list, an unknown value reference otherwise)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetUInt8(
    c: *mut c_void,
    _a0: *const u32,
    _a1: usize,
    _a2: *mut u8,
    _a3: usize,
) -> Fmi3Status {
    no_vars(c, "fmi3GetUInt8", _a0, _a1)
}

/// fmi3GetInt16 (the FMU has no variables of this type: OK for an empty list, an unknown value reference otherwise)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetInt16(
    c: *mut c_void,
    _a0: *const u32,
    _a1: usize,
    _a2: *mut i16,
    _a3: usize,
) -> Fmi3Status {
    no_vars(c, "fmi3GetInt16", _a0, _a1)
}

/// fmi3GetUInt16 (the FMU has no variables of this type: OK for an empty list, an unknown value reference otherwise)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetUInt16(
    c: *mut c_void,
    _a0: *const u32,
    _a1: usize,
    _a2: *mut u16,
    _a3: usize,
) -> Fmi3Status {
    no_vars(c, "fmi3GetUInt16", _a0, _a1)
}

/// fmi3GetInt32 (the FMU has no variables of this type: OK for an empty list, an unknown value reference otherwise)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetInt32(
    c: *mut c_void,
    _a0: *const u32,
    _a1: usize,
    _a2: *mut i32,
    _a3: usize,
) -> Fmi3Status {
    no_vars(c, "fmi3GetInt32", _a0, _a1)
}

/// fmi3GetUInt32 (the FMU has no variables of this type: OK for an empty list, an unknown value reference otherwise)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetUInt32(
    c: *mut c_void,
    _a0: *const u32,
    _a1: usize,
    _a2: *mut u32,
    _a3: usize,
) -> Fmi3Status {
    no_vars(c, "fmi3GetUInt32", _a0, _a1)
}

/// fmi3GetInt64 (the FMU has no variables of this type: OK for an empty list, an unknown value reference otherwise)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetInt64(
    c: *mut c_void,
    _a0: *const u32,
    _a1: usize,
    _a2: *mut i64,
    _a3: usize,
) -> Fmi3Status {
    no_vars(c, "fmi3GetInt64", _a0, _a1)
}

/// fmi3GetUInt64 (the FMU has no variables of this type: OK for an empty list, an unknown value reference otherwise)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetUInt64(
    c: *mut c_void,
    _a0: *const u32,
    _a1: usize,
    _a2: *mut u64,
    _a3: usize,
) -> Fmi3Status {
    no_vars(c, "fmi3GetUInt64", _a0, _a1)
}

/// fmi3GetBoolean (the FMU has no variables of this type: OK for an empty list, an unknown value reference otherwise)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetBoolean(
    c: *mut c_void,
    _a0: *const u32,
    _a1: usize,
    _a2: *mut bool,
    _a3: usize,
) -> Fmi3Status {
    no_vars(c, "fmi3GetBoolean", _a0, _a1)
}

/// fmi3GetBinary (the FMU has no variables of this type: OK for an empty list, an unknown value reference otherwise)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetBinary(
    c: *mut c_void,
    _a0: *const u32,
    _a1: usize,
    _a2: *mut usize,
    _a3: *mut *const u8,
    _a4: usize,
) -> Fmi3Status {
    no_vars(c, "fmi3GetBinary", _a0, _a1)
}

/// fmi3GetClock (the FMU has no variables of this type: OK for an empty list, an unknown value reference otherwise)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetClock(
    c: *mut c_void,
    _a0: *const u32,
    _a1: usize,
    _a2: *mut bool,
) -> Fmi3Status {
    no_vars(c, "fmi3GetClock", _a0, _a1)
}

/// fmi3SetFloat32 (the FMU has no variables of this type: OK for an empty list, an unknown value reference otherwise)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetFloat32(
    c: *mut c_void,
    _a0: *const u32,
    _a1: usize,
    _a2: *const f32,
    _a3: usize,
) -> Fmi3Status {
    no_vars(c, "fmi3SetFloat32", _a0, _a1)
}

/// fmi3SetInt8 (the FMU has no variables of this type: OK for an empty list, an unknown value reference otherwise)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetInt8(
    c: *mut c_void,
    _a0: *const u32,
    _a1: usize,
    _a2: *const i8,
    _a3: usize,
) -> Fmi3Status {
    no_vars(c, "fmi3SetInt8", _a0, _a1)
}

/// fmi3SetUInt8 (the FMU has no variables of this type: OK for an empty list, an unknown value reference otherwise)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetUInt8(
    c: *mut c_void,
    _a0: *const u32,
    _a1: usize,
    _a2: *const u8,
    _a3: usize,
) -> Fmi3Status {
    no_vars(c, "fmi3SetUInt8", _a0, _a1)
}

/// fmi3SetInt16 (the FMU has no variables of this type: OK for an empty list, an unknown value reference otherwise)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetInt16(
    c: *mut c_void,
    _a0: *const u32,
    _a1: usize,
    _a2: *const i16,
    _a3: usize,
) -> Fmi3Status {
    no_vars(c, "fmi3SetInt16", _a0, _a1)
}

/// fmi3SetUInt16 (the FMU has no variables of this type: OK for an empty list, an unknown value reference otherwise)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetUInt16(
    c: *mut c_void,
    _a0: *const u32,
    _a1: usize,
    _a2: *const u16,
    _a3: usize,
) -> Fmi3Status {
    no_vars(c, "fmi3SetUInt16", _a0, _a1)
}

/// fmi3SetInt32 (the FMU has no variables of this type: OK for an empty list, an unknown value reference otherwise)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetInt32(
    c: *mut c_void,
    _a0: *const u32,
    _a1: usize,
    _a2: *const i32,
    _a3: usize,
) -> Fmi3Status {
    no_vars(c, "fmi3SetInt32", _a0, _a1)
}

/// fmi3SetUInt32 (the FMU has no variables of this type: OK for an empty list, an unknown value reference otherwise)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetUInt32(
    c: *mut c_void,
    _a0: *const u32,
    _a1: usize,
    _a2: *const u32,
    _a3: usize,
) -> Fmi3Status {
    no_vars(c, "fmi3SetUInt32", _a0, _a1)
}

/// fmi3SetInt64 (the FMU has no variables of this type: OK for an empty list, an unknown value reference otherwise)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetInt64(
    c: *mut c_void,
    _a0: *const u32,
    _a1: usize,
    _a2: *const i64,
    _a3: usize,
) -> Fmi3Status {
    no_vars(c, "fmi3SetInt64", _a0, _a1)
}

/// fmi3SetUInt64 (the FMU has no variables of this type: OK for an empty list, an unknown value reference otherwise)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetUInt64(
    c: *mut c_void,
    _a0: *const u32,
    _a1: usize,
    _a2: *const u64,
    _a3: usize,
) -> Fmi3Status {
    no_vars(c, "fmi3SetUInt64", _a0, _a1)
}

/// fmi3SetBoolean (the FMU has no variables of this type: OK for an empty list, an unknown value reference otherwise)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetBoolean(
    c: *mut c_void,
    _a0: *const u32,
    _a1: usize,
    _a2: *const bool,
    _a3: usize,
) -> Fmi3Status {
    no_vars(c, "fmi3SetBoolean", _a0, _a1)
}

/// fmi3SetBinary (the FMU has no variables of this type: OK for an empty list, an unknown value reference otherwise)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetBinary(
    c: *mut c_void,
    _a0: *const u32,
    _a1: usize,
    _a2: *const usize,
    _a3: *const *const u8,
    _a4: usize,
) -> Fmi3Status {
    no_vars(c, "fmi3SetBinary", _a0, _a1)
}

/// fmi3SetClock (the FMU has no variables of this type: OK for an empty list, an unknown value reference otherwise)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetClock(
    c: *mut c_void,
    _a0: *const u32,
    _a1: usize,
    _a2: *const bool,
) -> Fmi3Status {
    no_vars(c, "fmi3SetClock", _a0, _a1)
}

/// fmi3GetNumberOfVariableDependencies (not supported by this FMU: returns fmi3Error with a logged reason)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetNumberOfVariableDependencies(
    c: *mut c_void,
    _a0: u32,
    _a1: *mut usize,
) -> Fmi3Status {
    unsupported(c, "fmi3GetNumberOfVariableDependencies")
}

/// fmi3GetVariableDependencies (not supported by this FMU: returns fmi3Error with a logged reason)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetVariableDependencies(
    c: *mut c_void,
    _a0: u32,
    _a1: *mut usize,
    _a2: *mut u32,
    _a3: *mut usize,
    _a4: *mut Fmi3DependencyKind,
    _a5: usize,
) -> Fmi3Status {
    unsupported(c, "fmi3GetVariableDependencies")
}

/// fmi3GetFMUState (not supported by this FMU: returns fmi3Error with a logged reason)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetFMUState(c: *mut c_void, _a0: *mut *mut c_void) -> Fmi3Status {
    unsupported(c, "fmi3GetFMUState")
}

/// fmi3SetFMUState (not supported by this FMU: returns fmi3Error with a logged reason)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetFMUState(c: *mut c_void, _a0: *mut c_void) -> Fmi3Status {
    unsupported(c, "fmi3SetFMUState")
}

/// fmi3FreeFMUState (not supported by this FMU: returns fmi3Error with a logged reason)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3FreeFMUState(c: *mut c_void, _a0: *mut *mut c_void) -> Fmi3Status {
    unsupported(c, "fmi3FreeFMUState")
}

/// fmi3SerializedFMUStateSize (not supported by this FMU: returns fmi3Error with a logged reason)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SerializedFMUStateSize(
    c: *mut c_void,
    _a0: *mut c_void,
    _a1: *mut usize,
) -> Fmi3Status {
    unsupported(c, "fmi3SerializedFMUStateSize")
}

/// fmi3SerializeFMUState (not supported by this FMU: returns fmi3Error with a logged reason)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SerializeFMUState(
    c: *mut c_void,
    _a0: *mut c_void,
    _a1: *mut u8,
    _a2: usize,
) -> Fmi3Status {
    unsupported(c, "fmi3SerializeFMUState")
}

/// fmi3DeserializeFMUState (not supported by this FMU: returns fmi3Error with a logged reason)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3DeserializeFMUState(
    c: *mut c_void,
    _a0: *const u8,
    _a1: usize,
    _a2: *mut *mut c_void,
) -> Fmi3Status {
    unsupported(c, "fmi3DeserializeFMUState")
}

/// fmi3GetDirectionalDerivative (not supported by this FMU: returns fmi3Error with a logged reason)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetDirectionalDerivative(
    c: *mut c_void,
    _a0: *const u32,
    _a1: usize,
    _a2: *const u32,
    _a3: usize,
    _a4: *const f64,
    _a5: usize,
    _a6: *mut f64,
    _a7: usize,
) -> Fmi3Status {
    unsupported(c, "fmi3GetDirectionalDerivative")
}

/// fmi3GetAdjointDerivative (not supported by this FMU: returns fmi3Error with a logged reason)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetAdjointDerivative(
    c: *mut c_void,
    _a0: *const u32,
    _a1: usize,
    _a2: *const u32,
    _a3: usize,
    _a4: *const f64,
    _a5: usize,
    _a6: *mut f64,
    _a7: usize,
) -> Fmi3Status {
    unsupported(c, "fmi3GetAdjointDerivative")
}

/// fmi3EnterConfigurationMode (not supported by this FMU: returns fmi3Error with a logged reason)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3EnterConfigurationMode(c: *mut c_void) -> Fmi3Status {
    unsupported(c, "fmi3EnterConfigurationMode")
}

/// fmi3ExitConfigurationMode (not supported by this FMU: returns fmi3Error with a logged reason)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3ExitConfigurationMode(c: *mut c_void) -> Fmi3Status {
    unsupported(c, "fmi3ExitConfigurationMode")
}

/// fmi3GetIntervalDecimal (not supported by this FMU: returns fmi3Error with a logged reason)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetIntervalDecimal(
    c: *mut c_void,
    _a0: *const u32,
    _a1: usize,
    _a2: *mut f64,
    _a3: *mut Fmi3IntervalQualifier,
) -> Fmi3Status {
    unsupported(c, "fmi3GetIntervalDecimal")
}

/// fmi3GetIntervalFraction (not supported by this FMU: returns fmi3Error with a logged reason)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetIntervalFraction(
    c: *mut c_void,
    _a0: *const u32,
    _a1: usize,
    _a2: *mut u64,
    _a3: *mut u64,
    _a4: *mut Fmi3IntervalQualifier,
) -> Fmi3Status {
    unsupported(c, "fmi3GetIntervalFraction")
}

/// fmi3GetShiftDecimal (not supported by this FMU: returns fmi3Error with a logged reason)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetShiftDecimal(
    c: *mut c_void,
    _a0: *const u32,
    _a1: usize,
    _a2: *mut f64,
) -> Fmi3Status {
    unsupported(c, "fmi3GetShiftDecimal")
}

/// fmi3GetShiftFraction (not supported by this FMU: returns fmi3Error with a logged reason)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetShiftFraction(
    c: *mut c_void,
    _a0: *const u32,
    _a1: usize,
    _a2: *mut u64,
    _a3: *mut u64,
) -> Fmi3Status {
    unsupported(c, "fmi3GetShiftFraction")
}

/// fmi3SetIntervalDecimal (not supported by this FMU: returns fmi3Error with a logged reason)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetIntervalDecimal(
    c: *mut c_void,
    _a0: *const u32,
    _a1: usize,
    _a2: *const f64,
) -> Fmi3Status {
    unsupported(c, "fmi3SetIntervalDecimal")
}

/// fmi3SetIntervalFraction (not supported by this FMU: returns fmi3Error with a logged reason)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetIntervalFraction(
    c: *mut c_void,
    _a0: *const u32,
    _a1: usize,
    _a2: *const u64,
    _a3: *const u64,
) -> Fmi3Status {
    unsupported(c, "fmi3SetIntervalFraction")
}

/// fmi3SetShiftDecimal (not supported by this FMU: returns fmi3Error with a logged reason)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetShiftDecimal(
    c: *mut c_void,
    _a0: *const u32,
    _a1: usize,
    _a2: *const f64,
) -> Fmi3Status {
    unsupported(c, "fmi3SetShiftDecimal")
}

/// fmi3SetShiftFraction (not supported by this FMU: returns fmi3Error with a logged reason)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetShiftFraction(
    c: *mut c_void,
    _a0: *const u32,
    _a1: usize,
    _a2: *const u64,
    _a3: *const u64,
) -> Fmi3Status {
    unsupported(c, "fmi3SetShiftFraction")
}

/// fmi3EvaluateDiscreteStates (not supported by this FMU: returns fmi3Error with a logged reason)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3EvaluateDiscreteStates(c: *mut c_void) -> Fmi3Status {
    unsupported(c, "fmi3EvaluateDiscreteStates")
}

/// fmi3UpdateDiscreteStates (not supported by this FMU: returns fmi3Error with a logged reason)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3UpdateDiscreteStates(
    c: *mut c_void,
    _a0: *mut bool,
    _a1: *mut bool,
    _a2: *mut bool,
    _a3: *mut bool,
    _a4: *mut bool,
    _a5: *mut f64,
) -> Fmi3Status {
    unsupported(c, "fmi3UpdateDiscreteStates")
}

/// fmi3EnterContinuousTimeMode (not supported by this FMU: returns fmi3Error with a logged reason)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3EnterContinuousTimeMode(c: *mut c_void) -> Fmi3Status {
    unsupported(c, "fmi3EnterContinuousTimeMode")
}

/// fmi3CompletedIntegratorStep (not supported by this FMU: returns fmi3Error with a logged reason)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3CompletedIntegratorStep(
    c: *mut c_void,
    _a0: bool,
    _a1: *mut bool,
    _a2: *mut bool,
) -> Fmi3Status {
    unsupported(c, "fmi3CompletedIntegratorStep")
}

/// fmi3SetTime (not supported by this FMU: returns fmi3Error with a logged reason)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetTime(c: *mut c_void, _a0: f64) -> Fmi3Status {
    unsupported(c, "fmi3SetTime")
}

/// fmi3SetContinuousStates (not supported by this FMU: returns fmi3Error with a logged reason)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetContinuousStates(
    c: *mut c_void,
    _a0: *const f64,
    _a1: usize,
) -> Fmi3Status {
    unsupported(c, "fmi3SetContinuousStates")
}

/// fmi3GetContinuousStateDerivatives (not supported by this FMU: returns fmi3Error with a logged reason)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetContinuousStateDerivatives(
    c: *mut c_void,
    _a0: *mut f64,
    _a1: usize,
) -> Fmi3Status {
    unsupported(c, "fmi3GetContinuousStateDerivatives")
}

/// fmi3GetEventIndicators (not supported by this FMU: returns fmi3Error with a logged reason)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetEventIndicators(
    c: *mut c_void,
    _a0: *mut f64,
    _a1: usize,
) -> Fmi3Status {
    unsupported(c, "fmi3GetEventIndicators")
}

/// fmi3GetContinuousStates (not supported by this FMU: returns fmi3Error with a logged reason)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetContinuousStates(
    c: *mut c_void,
    _a0: *mut f64,
    _a1: usize,
) -> Fmi3Status {
    unsupported(c, "fmi3GetContinuousStates")
}

/// fmi3GetNominalsOfContinuousStates (not supported by this FMU: returns fmi3Error with a logged reason)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetNominalsOfContinuousStates(
    c: *mut c_void,
    _a0: *mut f64,
    _a1: usize,
) -> Fmi3Status {
    unsupported(c, "fmi3GetNominalsOfContinuousStates")
}

/// fmi3GetNumberOfEventIndicators (not supported by this FMU: returns fmi3Error with a logged reason)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetNumberOfEventIndicators(
    c: *mut c_void,
    _a0: *mut usize,
) -> Fmi3Status {
    unsupported(c, "fmi3GetNumberOfEventIndicators")
}

/// fmi3GetNumberOfContinuousStates (not supported by this FMU: returns fmi3Error with a logged reason)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetNumberOfContinuousStates(
    c: *mut c_void,
    _a0: *mut usize,
) -> Fmi3Status {
    unsupported(c, "fmi3GetNumberOfContinuousStates")
}

/// fmi3GetOutputDerivatives (not supported by this FMU: returns fmi3Error with a logged reason)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetOutputDerivatives(
    c: *mut c_void,
    _a0: *const u32,
    _a1: usize,
    _a2: *const i32,
    _a3: *mut f64,
    _a4: usize,
) -> Fmi3Status {
    unsupported(c, "fmi3GetOutputDerivatives")
}

/// fmi3ActivateModelPartition (not supported by this FMU: returns fmi3Error with a logged reason)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3ActivateModelPartition(
    c: *mut c_void,
    _a0: u32,
    _a1: f64,
) -> Fmi3Status {
    unsupported(c, "fmi3ActivateModelPartition")
}

/// fmi3EnterEventMode (not supported by this FMU: returns fmi3Error with a logged reason)
///
/// # Safety
/// FMI 3.0 argument rules.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3EnterEventMode(c: *mut c_void) -> Fmi3Status {
    unsupported(c, "fmi3EnterEventMode")
}
