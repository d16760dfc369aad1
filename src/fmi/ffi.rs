//! The 34 FMI 2.0 Co-Simulation exports (25 common + 9 co-simulation), each behind one panic
//! boundary: a panic is caught, logged through the instance's logger (never printed), the
//! instance enters the error state and the call returns `fmi2Error`; the host process lives.
//!
//! `fmi2Component` is an opaque `Box<Instance>`; FMU states are opaque `Box<Snapshot>`s owned
//! by their instance (checked on use, freed with it).

#![allow(non_snake_case, clippy::missing_safety_doc)]

use super::instance::Instance;
use super::logger::{Cat, Logger, Sink};
use super::machine::{Function, Standard};
use super::types::*;
use std::cell::Cell;
use std::ffi::{c_void, CStr};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;
use std::ptr::null_mut;
use std::sync::Once;

// ------------------------------------------------------------------------- panic boundary

thread_local! {
    /// Nesting depth of FMI calls on this thread (the hook only captures panics inside them).
    static DEPTH: Cell<u32> = const { Cell::new(0) };
    /// The message of the last captured panic (a leaked Box<String>, taken by `guarded`).
    /// Raw pointers need no thread-local destructor, so nothing is left registered when the
    /// library is unloaded.
    static PANIC_MSG: Cell<*mut String> = const { Cell::new(std::ptr::null_mut()) };
}

static HOOK: Once = Once::new();

type Hook = Box<dyn Fn(&std::panic::PanicHookInfo<'_>) + Sync + Send + 'static>;

/// The hook that was installed before ours (std's default one is a zero-sized box: nothing is
/// allocated, so nothing is left behind when the library is unloaded).
static PREVIOUS_HOOK: std::sync::OnceLock<Hook> = std::sync::OnceLock::new();

fn hook(info: &std::panic::PanicHookInfo<'_>) {
    if DEPTH.with(|d| d.get()) == 0 {
        if std::thread::current().name() == Some(crate::WORKER_THREAD_NAME) {
            // one of the library's own threads: its panic reaches the FMI call that joins it
            // (and is reported there); nothing is printed
            return;
        }
        // not inside an FMI call (the library is linked into a Rust program): as before
        if let Some(h) = PREVIOUS_HOOK.get() {
            h(info);
        }
        return;
    }
    let payload = info.payload();
    let text = if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic payload".to_string()
    };
    let text = match info.location() {
        Some(l) => format!("{text} at {}:{}", l.file(), l.line()),
        None => text,
    };
    let old = PANIC_MSG.with(|m| m.replace(Box::into_raw(Box::new(text))));
    if !old.is_null() {
        // SAFETY: produced by Box::into_raw above and not taken since.
        drop(unsafe { Box::from_raw(old) });
    }
}

/// Installs the hook once: panics inside FMI calls go to the instance's logger, not stderr.
fn install_hook() {
    HOOK.call_once(|| {
        let _ = PREVIOUS_HOOK.set(std::panic::take_hook());
        // a plain fn item: a zero-sized box, no allocation
        std::panic::set_hook(Box::new(hook));
    });
}

/// Runs `f`, catching panics; Err carries the panic message.
pub(super) fn guarded<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    install_hook();
    DEPTH.with(|d| d.set(d.get() + 1));
    let r = catch_unwind(AssertUnwindSafe(f));
    DEPTH.with(|d| d.set(d.get() - 1));
    r.map_err(|_| {
        let p = PANIC_MSG.with(|m| m.replace(std::ptr::null_mut()));
        if p.is_null() {
            "panic".to_string()
        } else {
            // SAFETY: produced by Box::into_raw in the hook.
            *unsafe { Box::from_raw(p) }
        }
    })
}

/// Addresses of the live instances of this library. A component that is not in it (NULL, freed
/// already, never ours) is refused without being dereferenced, so a double `fmi2FreeInstance`
/// or a call after it returns `fmi2Error` instead of touching freed memory. (A pointer freed and
/// then handed out again by a later `fmi2Instantiate` is that new, live instance.)
static LIVE: std::sync::Mutex<Vec<usize>> = std::sync::Mutex::new(Vec::new());

fn live() -> std::sync::MutexGuard<'static, Vec<usize>> {
    // a panic never happens while the lock is held; recover from poisoning anyway
    LIVE.lock().unwrap_or_else(|e| e.into_inner())
}

/// Registers a new instance; the address is what the master gets as `fmi2Component`.
pub(super) fn register(i: Box<Instance>) -> fmi2Component {
    let p = Box::into_raw(i);
    live().push(p as usize);
    p as fmi2Component
}

/// Takes `c` out of the registry; false when it was not a live instance.
pub(super) fn unregister(c: fmi2Component) -> bool {
    let mut l = live();
    match l.iter().position(|&p| p == c as usize) {
        Some(k) => {
            l.swap_remove(k);
            if l.is_empty() {
                // give the buffer back: nothing stays allocated when the library is unloaded
                *l = Vec::new();
            }
            true
        }
        None => false,
    }
}

/// The instance behind `c`, if it is a live one of this library.
pub(super) unsafe fn instance<'a>(c: fmi2Component) -> Option<&'a mut Instance> {
    if c.is_null() || !live().contains(&(c as usize)) {
        return None;
    }
    let i = &mut *(c as *mut Instance);
    i.is_live().then_some(i)
}

/// Runs an FMI 2.0 instance call behind the panic boundary.
fn with(c: fmi2Component, func: &str, f: impl FnOnce(&mut Instance) -> fmi2Status) -> fmi2Status {
    with_standard(c, Standard::Fmi2, func, f)
}

/// Runs an instance call of `standard` behind the panic boundary: a live instance of another
/// standard is refused (logged, error state).
pub(super) fn with_standard(
    c: fmi2Component,
    standard: Standard,
    func: &str,
    f: impl FnOnce(&mut Instance) -> fmi2Status,
) -> fmi2Status {
    // SAFETY: the master passes a component from fmi2Instantiate (checked by magic).
    let Some(inst) = (unsafe { instance(c) }) else { return fmi2Error };
    if inst.standard() != standard {
        let msg = format!("{func}: the instance was created through {:?}, not {standard:?}", inst.standard());
        return guarded(|| inst.error(&msg)).unwrap_or(fmi2Error);
    }
    let ip: *mut Instance = inst;
    // SAFETY: `ip` is valid for the whole call; the closure is the only user while it runs.
    match guarded(|| f(unsafe { &mut *ip })) {
        Ok(s) => s,
        Err(msg) => {
            let inst = unsafe { &mut *ip };
            // (error() enters the error state before it logs)
            let _ = guarded(|| {
                inst.error(&format!("{func}: internal error (panic: {msg}); the instance is unusable until fmi2Reset"))
            });
            fmi2Error
        }
    }
}

/// A slice from a C array; `n == 0` is always fine, NULL with `n > 0` is None.
pub(super) unsafe fn slice<'a, T>(p: *const T, n: usize) -> Option<&'a [T]> {
    if n == 0 {
        Some(&[])
    } else if p.is_null() {
        None
    } else {
        Some(std::slice::from_raw_parts(p, n))
    }
}

pub(super) unsafe fn slice_mut<'a, T>(p: *mut T, n: usize) -> Option<&'a mut [T]> {
    if n == 0 {
        Some(&mut [])
    } else if p.is_null() {
        None
    } else {
        Some(std::slice::from_raw_parts_mut(p, n))
    }
}

pub(super) unsafe fn string(s: fmi2String) -> Option<String> {
    (!s.is_null()).then(|| CStr::from_ptr(s).to_string_lossy().into_owned())
}

// ------------------------------------------------------------------------- common functions

#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetTypesPlatform() -> *const fmi2Char {
    c"default".as_ptr()
}

#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetVersion() -> *const fmi2Char {
    c"2.0".as_ptr()
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: fmi2Component,
    loggingOn: fmi2Boolean,
    nCategories: usize,
    categories: *const fmi2String,
) -> fmi2Status {
    with(c, "fmi2SetDebugLogging", |i| {
        let Some(cats) = slice(categories, nCategories) else {
            return i.null_arg(Function::SetDebugLogging, "categories");
        };
        let mut names = Vec::with_capacity(cats.len());
        for &p in cats {
            match string(p) {
                Some(s) => names.push(s),
                None => return i.null_arg(Function::SetDebugLogging, "a category name"),
            }
        }
        let refs: Vec<&str> = names.iter().map(String::as_str).collect();
        i.set_debug_logging(loggingOn != 0, &refs)
    })
}

/// Path of this shared library (for the resources fallback).
pub(super) fn library_path() -> Option<PathBuf> {
    // SAFETY: dladdr only reads; the address is one of our functions.
    unsafe {
        let mut info: libc::Dl_info = std::mem::zeroed();
        let addr = fmi2Instantiate as *const c_void;
        if libc::dladdr(addr, &mut info) != 0 && !info.dli_fname.is_null() {
            let p = CStr::from_ptr(info.dli_fname).to_string_lossy().into_owned();
            return Some(PathBuf::from(p));
        }
    }
    None
}

/// The resources directory of `fmi2Instantiate`: the decoded `fmuResourceLocation`, else the
/// one beside the library `lib` (logged); None (the failure logged) when neither is usable.
pub(super) fn resources_dir(location: Option<&str>, lib: Option<&std::path::Path>, log: &Logger) -> Option<PathBuf> {
    if let Some(p) = location.and_then(super::uri::decode_resource_location).filter(|p| p.is_dir()) {
        return Some(p);
    }
    let shown = location.unwrap_or("NULL");
    match lib.and_then(super::uri::resources_beside_library) {
        Some(p) => {
            let msg = format!(
                "fmuResourceLocation {shown:?} is not a usable directory; using {} beside the library",
                p.display()
            );
            log.log(fmi2OK, Cat::Events, &msg);
            Some(p)
        }
        None => {
            log.log(
                fmi2Error,
                Cat::Error,
                &format!("fmi2Instantiate: fmuResourceLocation {shown:?} is not a usable file URI of the resources directory, and there is none beside the library"),
            );
            None
        }
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Instantiate(
    instanceName: fmi2String,
    fmuType: fmi2Type,
    fmuGUID: fmi2String,
    fmuResourceLocation: fmi2String,
    functions: *const fmi2CallbackFunctions,
    visible: fmi2Boolean,
    loggingOn: fmi2Boolean,
) -> fmi2Component {
    let _ = visible;
    if functions.is_null() {
        return null_mut();
    }
    // Copy the callbacks: the struct itself need not outlive this call.
    let cb: fmi2CallbackFunctions = *functions;
    if cb.logger.is_none() {
        return null_mut();
    }
    let r = guarded(|| {
        let name = string(instanceName).unwrap_or_default();
        let log = Logger::new(Sink::C { logger: cb.logger, env: cb.componentEnvironment }, &name, loggingOn != 0);
        let fail = |msg: &str| {
            log.log(fmi2Error, Cat::Error, &format!("fmi2Instantiate: {msg}"));
        };
        if name.trim().is_empty() {
            fail("instanceName is NULL or empty");
            return null_mut();
        }
        if fmuType != fmi2CoSimulation {
            fail(&format!(
                "fmuType {fmuType} requested: this FMU supports Co-Simulation (fmi2CoSimulation = 1) only, not Model Exchange"
            ));
            return null_mut();
        }
        let Some(guid) = string(fmuGUID) else {
            fail("fmuGUID is NULL");
            return null_mut();
        };
        let lib = library_path();
        let Some(resources) = resources_dir(string(fmuResourceLocation).as_deref(), lib.as_deref(), &log) else {
            return null_mut();
        };
        let id = lib.as_ref().and_then(|p| p.file_stem()).map(|s| s.to_string_lossy().into_owned());
        match Instance::new(log, &resources, Some(&guid), id.as_deref()) {
            Ok(inst) => register(Box::new(inst)),
            Err(e) => {
                // the logger moved into Instance::new; build a new one for the message
                let log =
                    Logger::new(Sink::C { logger: cb.logger, env: cb.componentEnvironment }, &name, loggingOn != 0);
                log.log(fmi2Error, Cat::Error, &format!("fmi2Instantiate: {}", e.0));
                null_mut()
            }
        }
    });
    match r {
        Ok(c) => c,
        Err(msg) => {
            let name = string(instanceName).unwrap_or_default();
            let log = Logger::new(Sink::C { logger: cb.logger, env: cb.componentEnvironment }, &name, true);
            let _ =
                guarded(|| log.log(fmi2Error, Cat::Error, &format!("fmi2Instantiate: internal error (panic: {msg})")));
            null_mut()
        }
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2FreeInstance(c: fmi2Component) {
    // a NULL, foreign or already freed component is ignored (there is no logger to tell)
    let Some(inst) = instance(c) else { return };
    let ip: *mut Instance = inst;
    let free = guarded(|| {
        let inst = &mut *ip;
        inst.trace(|| "fmi2FreeInstance".into());
        inst.may_free()
    });
    if free == Ok(true) {
        unregister(c);
        // dropping the instance frees the FMU states the master did not free
        let _ = guarded(|| drop(Box::from_raw(ip)));
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: fmi2Component,
    toleranceDefined: fmi2Boolean,
    tolerance: fmi2Real,
    startTime: fmi2Real,
    stopTimeDefined: fmi2Boolean,
    stopTime: fmi2Real,
) -> fmi2Status {
    with(c, "fmi2SetupExperiment", |i| {
        i.trace(|| format!("fmi2SetupExperiment(toleranceDefined={toleranceDefined}, tolerance={tolerance}, startTime={startTime}, stopTimeDefined={stopTimeDefined}, stopTime={stopTime})"));
        i.setup_experiment(
            (toleranceDefined != 0).then_some(tolerance),
            startTime,
            (stopTimeDefined != 0).then_some(stopTime),
        )
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status {
    with(c, "fmi2EnterInitializationMode", |i| {
        i.trace(|| "fmi2EnterInitializationMode".into());
        i.enter_initialization_mode()
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status {
    with(c, "fmi2ExitInitializationMode", |i| {
        i.trace(|| "fmi2ExitInitializationMode".into());
        i.exit_initialization_mode()
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Terminate(c: fmi2Component) -> fmi2Status {
    with(c, "fmi2Terminate", |i| {
        i.trace(|| "fmi2Terminate".into());
        i.terminate()
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Reset(c: fmi2Component) -> fmi2Status {
    with(c, "fmi2Reset", |i| {
        i.trace(|| "fmi2Reset".into());
        i.reset()
    })
}

// (written out, not by macro: cbindgen does not expand macros)

unsafe fn get_values<T>(
    c: fmi2Component,
    f: Function,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut T,
    call: impl FnOnce(&mut Instance, &[u32], &mut [T]) -> fmi2Status,
) -> fmi2Status {
    let name = f.name();
    with(c, name, |i| {
        let Some(vrs) = slice(vr, nvr) else { return i.null_arg(f, "vr") };
        let Some(out) = slice_mut(value, nvr) else { return i.null_arg(f, "value") };
        i.trace(|| format!("{name}(vr={vrs:?})"));
        call(i, vrs, out)
    })
}

unsafe fn set_values<T: std::fmt::Debug>(
    c: fmi2Component,
    f: Function,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const T,
    call: impl FnOnce(&mut Instance, &[u32], &[T]) -> fmi2Status,
) -> fmi2Status {
    let name = f.name();
    with(c, name, |i| {
        let Some(vrs) = slice(vr, nvr) else { return i.null_arg(f, "vr") };
        let Some(vals) = slice(value, nvr) else { return i.null_arg(f, "value") };
        i.trace(|| format!("{name}(vr={vrs:?}, value={vals:?})"));
        call(i, vrs, vals)
    })
}

/// `fmi2Get/SetBoolean` and `fmi2Get/SetString` (this FMU has no such variables).
unsafe fn no_such_type(
    c: fmi2Component,
    f: Function,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value_is_null: bool,
) -> fmi2Status {
    with(c, f.name(), |i| {
        let Some(vrs) = slice(vr, nvr) else { return i.null_arg(f, "vr") };
        if nvr > 0 && value_is_null {
            return i.null_arg(f, "value");
        }
        i.no_such_type(f, vrs)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Real,
) -> fmi2Status {
    get_values(c, Function::GetReal, vr, nvr, value, |i, v, o| i.get_real(v, o))
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Integer,
) -> fmi2Status {
    get_values(c, Function::GetInteger, vr, nvr, value, |i, v, o| i.get_integer(v, o))
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Real,
) -> fmi2Status {
    set_values(c, Function::SetReal, vr, nvr, value, |i, v, x| i.set_real(v, x))
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Integer,
) -> fmi2Status {
    set_values(c, Function::SetInteger, vr, nvr, value, |i, v, x| i.set_integer(v, x))
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetBoolean(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    no_such_type(c, Function::GetBoolean, vr, nvr, value.is_null())
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetString(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2String,
) -> fmi2Status {
    no_such_type(c, Function::GetString, vr, nvr, value.is_null())
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetBoolean(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Boolean,
) -> fmi2Status {
    no_such_type(c, Function::SetBoolean, vr, nvr, value.is_null())
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetString(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2String,
) -> fmi2Status {
    no_such_type(c, Function::SetString, vr, nvr, value.is_null())
}

// ------------------------------------------------------------------------- FMU state

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetFMUstate(c: fmi2Component, FMUstate: *mut fmi2FMUstate) -> fmi2Status {
    with(c, "fmi2GetFMUstate", |i| {
        if FMUstate.is_null() {
            return i.null_arg(Function::GetFMUstate, "FMUstate");
        }
        match i.get_fmu_state(*FMUstate) {
            Ok(h) => {
                *FMUstate = h;
                fmi2OK
            }
            Err(s) => s,
        }
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetFMUstate(c: fmi2Component, FMUstate: fmi2FMUstate) -> fmi2Status {
    with(c, "fmi2SetFMUstate", |i| i.set_fmu_state(FMUstate))
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2FreeFMUstate(c: fmi2Component, FMUstate: *mut fmi2FMUstate) -> fmi2Status {
    with(c, "fmi2FreeFMUstate", |i| {
        if FMUstate.is_null() {
            return fmi2OK; // nothing to free
        }
        let s = i.free_fmu_state(*FMUstate);
        if s == fmi2OK {
            *FMUstate = null_mut();
        }
        s
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
    c: fmi2Component,
    FMUstate: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    let f = Function::SerializedFMUstateSize;
    with(c, f.name(), |i| {
        if size.is_null() {
            return i.null_arg(f, "size");
        }
        match i.serialize_fmu_state(f, FMUstate) {
            Ok(bytes) => {
                *size = bytes.len();
                fmi2OK
            }
            Err(s) => s,
        }
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: fmi2Component,
    FMUstate: fmi2FMUstate,
    serializedState: *mut fmi2Byte,
    size: usize,
) -> fmi2Status {
    let f = Function::SerializeFMUstate;
    with(c, f.name(), |i| {
        let bytes = match i.serialize_fmu_state(f, FMUstate) {
            Ok(b) => b,
            Err(s) => return s,
        };
        if size < bytes.len() {
            return i.error(&format!(
                "fmi2SerializeFMUstate: buffer of {size} bytes is smaller than the state ({} bytes)",
                bytes.len()
            ));
        }
        let Some(out) = slice_mut(serializedState as *mut u8, bytes.len()) else {
            return i.null_arg(f, "serializedState");
        };
        out.copy_from_slice(&bytes);
        fmi2OK
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: fmi2Component,
    serializedState: *const fmi2Byte,
    size: usize,
    FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    let f = Function::DeSerializeFMUstate;
    with(c, f.name(), |i| {
        if FMUstate.is_null() {
            return i.null_arg(f, "FMUstate");
        }
        let Some(bytes) = slice(serializedState as *const u8, size) else {
            return i.null_arg(f, "serializedState");
        };
        match i.deserialize_fmu_state(bytes, *FMUstate) {
            Ok(h) => {
                *FMUstate = h;
                fmi2OK
            }
            Err(s) => s,
        }
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: fmi2Component,
    vUnknown_ref: *const fmi2ValueReference,
    nUnknown: usize,
    vKnown_ref: *const fmi2ValueReference,
    nKnown: usize,
    dvKnown: *const fmi2Real,
    dvUnknown: *mut fmi2Real,
) -> fmi2Status {
    let _ = (vUnknown_ref, nUnknown, vKnown_ref, nKnown, dvKnown, dvUnknown);
    with(c, "fmi2GetDirectionalDerivative", |i| i.unsupported(Function::GetDirectionalDerivative))
}

// ------------------------------------------------------------------------- co-simulation

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    order: *const fmi2Integer,
    value: *const fmi2Real,
) -> fmi2Status {
    let f = Function::SetRealInputDerivatives;
    with(c, f.name(), |i| {
        let Some(vrs) = slice(vr, nvr) else { return i.null_arg(f, "vr") };
        let Some(orders) = slice(order, nvr) else { return i.null_arg(f, "order") };
        let Some(vals) = slice(value, nvr) else { return i.null_arg(f, "value") };
        i.trace(|| format!("fmi2SetRealInputDerivatives(vr={vrs:?}, order={orders:?}, value={vals:?})"));
        i.set_real_input_derivatives(vrs, orders, vals)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    order: *const fmi2Integer,
    value: *mut fmi2Real,
) -> fmi2Status {
    let _ = (vr, order, value);
    with(c, "fmi2GetRealOutputDerivatives", |i| {
        if nvr == 0 {
            return fmi2OK;
        }
        i.unsupported(Function::GetRealOutputDerivatives)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2DoStep(
    c: fmi2Component,
    currentCommunicationPoint: fmi2Real,
    communicationStepSize: fmi2Real,
    noSetFMUStatePriorToCurrentPoint: fmi2Boolean,
) -> fmi2Status {
    with(c, "fmi2DoStep", |i| {
        i.trace(|| {
            format!("fmi2DoStep(currentCommunicationPoint={currentCommunicationPoint}, communicationStepSize={communicationStepSize}, noSetFMUStatePriorToCurrentPoint={noSetFMUStatePriorToCurrentPoint})")
        });
        i.do_step(currentCommunicationPoint, communicationStepSize)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2CancelStep(c: fmi2Component) -> fmi2Status {
    with(c, "fmi2CancelStep", |i| i.unsupported(Function::CancelStep))
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetStatus(c: fmi2Component, s: fmi2StatusKind, value: *mut fmi2Status) -> fmi2Status {
    with(c, "fmi2GetStatus", |i| {
        if value.is_null() {
            return i.null_arg(Function::GetStatus, "value");
        }
        i.get_status(Function::GetStatus, s)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetRealStatus(c: fmi2Component, s: fmi2StatusKind, value: *mut fmi2Real) -> fmi2Status {
    with(c, "fmi2GetRealStatus", |i| {
        if value.is_null() {
            return i.null_arg(Function::GetRealStatus, "value");
        }
        i.get_real_status(s, &mut *value)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetIntegerStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Integer,
) -> fmi2Status {
    with(c, "fmi2GetIntegerStatus", |i| {
        if value.is_null() {
            return i.null_arg(Function::GetIntegerStatus, "value");
        }
        i.get_status(Function::GetIntegerStatus, s)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetBooleanStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    with(c, "fmi2GetBooleanStatus", |i| {
        if value.is_null() {
            return i.null_arg(Function::GetBooleanStatus, "value");
        }
        i.get_boolean_status(s, &mut *value)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetStringStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2String,
) -> fmi2Status {
    with(c, "fmi2GetStringStatus", |i| {
        if value.is_null() {
            return i.null_arg(Function::GetStringStatus, "value");
        }
        i.get_status(Function::GetStringStatus, s)
    })
}

// ------------------------------------------------------------------------- test support

/// Not part of FMI, and only in a build with the `test-panic` feature (never a packaged FMU):
/// panics inside the boundary of `c`, so tests can prove that a panic becomes `fmi2Error`, a log
/// message, and a poisoned instance, and never kills the host.
#[cfg(feature = "test-panic")]
#[unsafe(no_mangle)]
pub unsafe extern "C" fn ancf_shell_fmi_test_panic(c: fmi2Component) -> fmi2Status {
    with(c, "ancf_shell_fmi_test_panic", |_| panic!("deliberate test panic"))
}

#[cfg(test)]
mod tests;
