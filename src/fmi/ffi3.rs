//! The FMI 3.0 Co-Simulation exports: every FMI 3.0 function (masters such as fmpy load them
//! all); the Model Exchange and Scheduled Execution ones, the instantiate functions included,
//! refuse. Each runs behind the panic boundary of `ffi.rs`, over the same
//! registry of live instances, on the same `Instance` as FMI 2.0: an instance created by
//! `fmi3InstantiateCoSimulation` checks the FMI 3.0 table (`machine::allowed3`) and logs in
//! FMI 3.0 words through the master's `fmi3LogMessageCallback`; it refuses FMI 2.0 calls, and
//! an FMI 2.0 instance refuses FMI 3.0 calls.
//!
//! Variables are scalars: `Float64` (the FMI 2.0 `Real`s) and `Int32` (the `Integer`s); the
//! getters and setters of the other types refuse any variable. `nValues` must equal
//! `nValueReferences`.

#![allow(non_snake_case, clippy::missing_safety_doc, clippy::too_many_arguments)]

use super::ffi::{guarded, instance, library_path, register, slice, slice_mut, string, unregister, with_standard};
use super::instance::Instance;
use super::logger::{Cat, Logger, Sink};
use super::machine::{Function, Function3, Standard};
use super::types::*;
use super::types3::*;
use std::ffi::c_char;
use std::path::PathBuf;
use std::ptr::null_mut;

/// Runs an FMI 3.0 instance call behind the panic boundary.
fn with3(c: fmi3Instance, func: &str, f: impl FnOnce(&mut Instance) -> fmi2Status) -> fmi3Status {
    with_standard(c, Standard::Fmi3, func, f)
}

/// Refuses a NULL pointer argument `what` of `f`.
fn null3(i: &mut Instance, f: Function3, what: &str) -> fmi3Status {
    i.error(&format!("{}: {what} is NULL", f.name()))
}

/// `nValues` of a scalar getter or setter must equal `nValueReferences`.
fn check_counts(i: &mut Instance, f: Function3, nvr: usize, n_values: usize) -> Result<(), fmi3Status> {
    if n_values == nvr {
        return Ok(());
    }
    Err(i.error(&format!(
        "{}: nValues = {n_values} but nValueReferences = {nvr} (the variables of this FMU are scalars)",
        f.name()
    )))
}

// ------------------------------------------------------------------------- common functions

#[unsafe(no_mangle)]
pub extern "C" fn fmi3GetVersion() -> *const c_char {
    c"3.0".as_ptr()
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetDebugLogging(
    instance: fmi3Instance,
    loggingOn: fmi3Boolean,
    nCategories: usize,
    categories: *const fmi3String,
) -> fmi3Status {
    let f = Function3::SetDebugLogging;
    with3(instance, f.name(), |i| {
        let Some(cats) = slice(categories, nCategories) else { return null3(i, f, "categories") };
        let mut names = Vec::with_capacity(cats.len());
        for &p in cats {
            match string(p) {
                Some(s) => names.push(s),
                None => return null3(i, f, "a category name"),
            }
        }
        let refs: Vec<&str> = names.iter().map(String::as_str).collect();
        i.set_debug_logging(loggingOn, &refs)
    })
}

/// Logs `msg` (an error of an instantiate function) through the master's logger.
fn instantiate_error(logMessage: fmi3LogMessageCallback, env: fmi3InstanceEnvironment, name: &str, msg: &str) {
    let log = Logger::new(Sink::C3 { logger: logMessage, env }, name, true);
    let _ = guarded(|| log.log(fmi2Error, Cat::Error, msg));
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3InstantiateModelExchange(
    instanceName: fmi3String,
    instantiationToken: fmi3String,
    resourcePath: fmi3String,
    visible: fmi3Boolean,
    loggingOn: fmi3Boolean,
    instanceEnvironment: fmi3InstanceEnvironment,
    logMessage: fmi3LogMessageCallback,
) -> fmi3Instance {
    let _ = (instantiationToken, resourcePath, visible, loggingOn);
    let name = string(instanceName).unwrap_or_default();
    let msg = "fmi3InstantiateModelExchange: this FMU supports Co-Simulation only (fmi3InstantiateCoSimulation)";
    instantiate_error(logMessage, instanceEnvironment, &name, msg);
    null_mut()
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3InstantiateScheduledExecution(
    instanceName: fmi3String,
    instantiationToken: fmi3String,
    resourcePath: fmi3String,
    visible: fmi3Boolean,
    loggingOn: fmi3Boolean,
    instanceEnvironment: fmi3InstanceEnvironment,
    logMessage: fmi3LogMessageCallback,
    clockUpdate: fmi3ClockUpdateCallback,
    lockPreemption: fmi3LockPreemptionCallback,
    unlockPreemption: fmi3UnlockPreemptionCallback,
) -> fmi3Instance {
    let _ = (instantiationToken, resourcePath, visible, loggingOn, clockUpdate, lockPreemption, unlockPreemption);
    let name = string(instanceName).unwrap_or_default();
    let msg = "fmi3InstantiateScheduledExecution: this FMU supports Co-Simulation only (fmi3InstantiateCoSimulation)";
    instantiate_error(logMessage, instanceEnvironment, &name, msg);
    null_mut()
}

/// The resources directory of `fmi3InstantiateCoSimulation`: `resourcePath` (a directory
/// path), else the one beside the library (logged); None (logged) when neither is usable.
fn resources3(path: Option<&str>, log: &Logger) -> Option<PathBuf> {
    if let Some(p) = path.map(PathBuf::from).filter(|p| p.is_dir()) {
        return Some(p);
    }
    let shown = path.unwrap_or("NULL");
    match library_path().as_deref().and_then(super::uri::resources_beside_library) {
        Some(p) => {
            let msg =
                format!("resourcePath {shown:?} is not a usable directory; using {} beside the library", p.display());
            log.log(fmi2OK, Cat::Events, &msg);
            Some(p)
        }
        None => {
            log.log(
                fmi2Error,
                Cat::Error,
                &format!("fmi3InstantiateCoSimulation: resourcePath {shown:?} is not a directory, and there is no resources directory beside the library"),
            );
            None
        }
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3InstantiateCoSimulation(
    instanceName: fmi3String,
    instantiationToken: fmi3String,
    resourcePath: fmi3String,
    visible: fmi3Boolean,
    loggingOn: fmi3Boolean,
    eventModeUsed: fmi3Boolean,
    earlyReturnAllowed: fmi3Boolean,
    requiredIntermediateVariables: *const fmi3ValueReference,
    nRequiredIntermediateVariables: usize,
    instanceEnvironment: fmi3InstanceEnvironment,
    logMessage: fmi3LogMessageCallback,
    intermediateUpdate: fmi3IntermediateUpdateCallback,
) -> fmi3Instance {
    // steps never return early and there is no intermediate update: both flags may be anything
    let _ = (visible, earlyReturnAllowed, requiredIntermediateVariables, intermediateUpdate);
    let name = string(instanceName).unwrap_or_default();
    let fail = |msg: &str| instantiate_error(logMessage, instanceEnvironment, &name, msg);
    let r = guarded(|| {
        let log = Logger::new(Sink::C3 { logger: logMessage, env: instanceEnvironment }, &name, loggingOn);
        let f = "fmi3InstantiateCoSimulation";
        if name.trim().is_empty() {
            fail(&format!("{f}: instanceName is NULL or empty"));
            return null_mut();
        }
        if eventModeUsed {
            fail(&format!("{f}: eventModeUsed = true, but this FMU has no Event Mode (hasEventMode = false)"));
            return null_mut();
        }
        if nRequiredIntermediateVariables > 0 {
            fail(&format!("{f}: requiredIntermediateVariables given, but this FMU has no intermediate update"));
            return null_mut();
        }
        let Some(token) = string(instantiationToken) else {
            fail(&format!("{f}: instantiationToken is NULL"));
            return null_mut();
        };
        let Some(resources) = resources3(string(resourcePath).as_deref(), &log) else { return null_mut() };
        let id = library_path().and_then(|p| p.file_stem().map(|s| s.to_string_lossy().into_owned()));
        match Instance::for_standard(Standard::Fmi3, log, &resources, Some(&token), id.as_deref()) {
            Ok(inst) => register(Box::new(inst)),
            Err(e) => {
                fail(&format!("{f}: {}", e.0.replace("fmuGUID", "instantiationToken")));
                null_mut()
            }
        }
    });
    r.unwrap_or_else(|msg| {
        fail(&format!("fmi3InstantiateCoSimulation: internal error (panic: {msg})"));
        null_mut()
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3FreeInstance(instance: fmi3Instance) {
    // a NULL, foreign, already freed or FMI 2.0 instance is ignored (there is no logger to tell)
    let Some(inst) = self::instance_of(instance) else { return };
    let ip: *mut Instance = inst;
    let free = guarded(|| {
        let inst = &mut *ip;
        inst.trace(|| "fmi3FreeInstance".into());
        inst.may_free()
    });
    if free == Ok(true) {
        unregister(instance);
        let _ = guarded(|| drop(Box::from_raw(ip)));
    }
}

/// The live FMI 3.0 instance behind `c`.
unsafe fn instance_of<'a>(c: fmi3Instance) -> Option<&'a mut Instance> {
    instance(c).filter(|i| i.standard() == Standard::Fmi3)
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3EnterInitializationMode(
    instance: fmi3Instance,
    toleranceDefined: fmi3Boolean,
    tolerance: fmi3Float64,
    startTime: fmi3Float64,
    stopTimeDefined: fmi3Boolean,
    stopTime: fmi3Float64,
) -> fmi3Status {
    with3(instance, "fmi3EnterInitializationMode", |i| {
        i.trace(|| format!("fmi3EnterInitializationMode(toleranceDefined={toleranceDefined}, tolerance={tolerance}, startTime={startTime}, stopTimeDefined={stopTimeDefined}, stopTime={stopTime})"));
        let s =
            i.setup_experiment(toleranceDefined.then_some(tolerance), startTime, stopTimeDefined.then_some(stopTime));
        if s != fmi2OK {
            return s;
        }
        i.enter_initialization_mode()
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3ExitInitializationMode(instance: fmi3Instance) -> fmi3Status {
    with3(instance, "fmi3ExitInitializationMode", |i| {
        i.trace(|| "fmi3ExitInitializationMode".into());
        i.exit_initialization_mode()
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3EnterEventMode(instance: fmi3Instance) -> fmi3Status {
    with3(instance, "fmi3EnterEventMode", |i| i.unsupported3(Function3::EnterEventMode))
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3Terminate(instance: fmi3Instance) -> fmi3Status {
    with3(instance, "fmi3Terminate", |i| {
        i.trace(|| "fmi3Terminate".into());
        i.terminate()
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3Reset(instance: fmi3Instance) -> fmi3Status {
    with3(instance, "fmi3Reset", |i| {
        i.trace(|| "fmi3Reset".into());
        i.reset()
    })
}

// ------------------------------------------------------------------------- get / set

/// A scalar getter of a type this FMU has variables of.
unsafe fn get3<T>(
    c: fmi3Instance,
    f: Function3,
    vr: *const fmi3ValueReference,
    nvr: usize,
    values: *mut T,
    n_values: usize,
    call: impl FnOnce(&mut Instance, &[u32], &mut [T]) -> fmi2Status,
) -> fmi3Status {
    with3(c, f.name(), |i| {
        let Some(vrs) = slice(vr, nvr) else { return null3(i, f, "valueReferences") };
        if let Err(s) = check_counts(i, f, nvr, n_values) {
            return s;
        }
        let Some(out) = slice_mut(values, nvr) else { return null3(i, f, "values") };
        i.trace(|| format!("{}(valueReferences={vrs:?})", f.name()));
        call(i, vrs, out)
    })
}

/// A scalar setter of a type this FMU has variables of.
unsafe fn set3<T: std::fmt::Debug>(
    c: fmi3Instance,
    f: Function3,
    vr: *const fmi3ValueReference,
    nvr: usize,
    values: *const T,
    n_values: usize,
    call: impl FnOnce(&mut Instance, &[u32], &[T]) -> fmi2Status,
) -> fmi3Status {
    with3(c, f.name(), |i| {
        let Some(vrs) = slice(vr, nvr) else { return null3(i, f, "valueReferences") };
        if let Err(s) = check_counts(i, f, nvr, n_values) {
            return s;
        }
        let Some(vals) = slice(values, nvr) else { return null3(i, f, "values") };
        i.trace(|| format!("{}(valueReferences={vrs:?}, values={vals:?})", f.name()));
        call(i, vrs, vals)
    })
}

/// A getter or setter of a type this FMU has no variables of (`values_null`: the values
/// pointer is NULL).
unsafe fn no_such_type3(
    c: fmi3Instance,
    f: Function3,
    vr: *const fmi3ValueReference,
    nvr: usize,
    values_null: bool,
) -> fmi3Status {
    with3(c, f.name(), |i| {
        let Some(vrs) = slice(vr, nvr) else { return null3(i, f, "valueReferences") };
        if nvr > 0 && values_null {
            return null3(i, f, "values");
        }
        i.no_such_type3(f, vrs)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetFloat64(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3Float64,
    nValues: usize,
) -> fmi3Status {
    get3(instance, Function3::GetFloat64, valueReferences, nValueReferences, values, nValues, |i, v, x| {
        i.get_real(v, x)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetInt32(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3Int32,
    nValues: usize,
) -> fmi3Status {
    get3(instance, Function3::GetInt32, valueReferences, nValueReferences, values, nValues, |i, v, x| {
        i.get_integer(v, x)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetFloat64(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3Float64,
    nValues: usize,
) -> fmi3Status {
    set3(instance, Function3::SetFloat64, valueReferences, nValueReferences, values, nValues, |i, v, x| {
        i.set_real(v, x)
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetInt32(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3Int32,
    nValues: usize,
) -> fmi3Status {
    set3(instance, Function3::SetInt32, valueReferences, nValueReferences, values, nValues, |i, v, x| {
        i.set_integer(v, x)
    })
}

// The getters and setters of the types without variables (written out: cbindgen does not
// expand macros).

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetFloat32(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3Float32,
    nValues: usize,
) -> fmi3Status {
    let _ = nValues;
    no_such_type3(instance, Function3::GetFloat32, valueReferences, nValueReferences, values.is_null())
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetInt8(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3Int8,
    nValues: usize,
) -> fmi3Status {
    let _ = nValues;
    no_such_type3(instance, Function3::GetInt8, valueReferences, nValueReferences, values.is_null())
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetUInt8(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3UInt8,
    nValues: usize,
) -> fmi3Status {
    let _ = nValues;
    no_such_type3(instance, Function3::GetUInt8, valueReferences, nValueReferences, values.is_null())
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetInt16(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3Int16,
    nValues: usize,
) -> fmi3Status {
    let _ = nValues;
    no_such_type3(instance, Function3::GetInt16, valueReferences, nValueReferences, values.is_null())
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetUInt16(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3UInt16,
    nValues: usize,
) -> fmi3Status {
    let _ = nValues;
    no_such_type3(instance, Function3::GetUInt16, valueReferences, nValueReferences, values.is_null())
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetUInt32(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3UInt32,
    nValues: usize,
) -> fmi3Status {
    let _ = nValues;
    no_such_type3(instance, Function3::GetUInt32, valueReferences, nValueReferences, values.is_null())
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetInt64(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3Int64,
    nValues: usize,
) -> fmi3Status {
    let _ = nValues;
    no_such_type3(instance, Function3::GetInt64, valueReferences, nValueReferences, values.is_null())
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetUInt64(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3UInt64,
    nValues: usize,
) -> fmi3Status {
    let _ = nValues;
    no_such_type3(instance, Function3::GetUInt64, valueReferences, nValueReferences, values.is_null())
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetBoolean(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3Boolean,
    nValues: usize,
) -> fmi3Status {
    let _ = nValues;
    no_such_type3(instance, Function3::GetBoolean, valueReferences, nValueReferences, values.is_null())
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetString(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3String,
    nValues: usize,
) -> fmi3Status {
    let _ = nValues;
    no_such_type3(instance, Function3::GetString, valueReferences, nValueReferences, values.is_null())
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetBinary(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    valueSizes: *mut usize,
    values: *mut fmi3Binary,
    nValues: usize,
) -> fmi3Status {
    let _ = nValues;
    let null = values.is_null() || valueSizes.is_null();
    no_such_type3(instance, Function3::GetBinary, valueReferences, nValueReferences, null)
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetClock(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3Clock,
) -> fmi3Status {
    no_such_type3(instance, Function3::GetClock, valueReferences, nValueReferences, values.is_null())
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetFloat32(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3Float32,
    nValues: usize,
) -> fmi3Status {
    let _ = nValues;
    no_such_type3(instance, Function3::SetFloat32, valueReferences, nValueReferences, values.is_null())
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetInt8(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3Int8,
    nValues: usize,
) -> fmi3Status {
    let _ = nValues;
    no_such_type3(instance, Function3::SetInt8, valueReferences, nValueReferences, values.is_null())
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetUInt8(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3UInt8,
    nValues: usize,
) -> fmi3Status {
    let _ = nValues;
    no_such_type3(instance, Function3::SetUInt8, valueReferences, nValueReferences, values.is_null())
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetInt16(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3Int16,
    nValues: usize,
) -> fmi3Status {
    let _ = nValues;
    no_such_type3(instance, Function3::SetInt16, valueReferences, nValueReferences, values.is_null())
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetUInt16(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3UInt16,
    nValues: usize,
) -> fmi3Status {
    let _ = nValues;
    no_such_type3(instance, Function3::SetUInt16, valueReferences, nValueReferences, values.is_null())
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetUInt32(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3UInt32,
    nValues: usize,
) -> fmi3Status {
    let _ = nValues;
    no_such_type3(instance, Function3::SetUInt32, valueReferences, nValueReferences, values.is_null())
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetInt64(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3Int64,
    nValues: usize,
) -> fmi3Status {
    let _ = nValues;
    no_such_type3(instance, Function3::SetInt64, valueReferences, nValueReferences, values.is_null())
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetUInt64(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3UInt64,
    nValues: usize,
) -> fmi3Status {
    let _ = nValues;
    no_such_type3(instance, Function3::SetUInt64, valueReferences, nValueReferences, values.is_null())
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetBoolean(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3Boolean,
    nValues: usize,
) -> fmi3Status {
    let _ = nValues;
    no_such_type3(instance, Function3::SetBoolean, valueReferences, nValueReferences, values.is_null())
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetString(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3String,
    nValues: usize,
) -> fmi3Status {
    let _ = nValues;
    no_such_type3(instance, Function3::SetString, valueReferences, nValueReferences, values.is_null())
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetBinary(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    valueSizes: *const usize,
    values: *const fmi3Binary,
    nValues: usize,
) -> fmi3Status {
    let _ = nValues;
    let null = values.is_null() || valueSizes.is_null();
    no_such_type3(instance, Function3::SetBinary, valueReferences, nValueReferences, null)
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetClock(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3Clock,
) -> fmi3Status {
    no_such_type3(instance, Function3::SetClock, valueReferences, nValueReferences, values.is_null())
}

// ------------------------------------------------------------------------- dependencies

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetNumberOfVariableDependencies(
    instance: fmi3Instance,
    valueReference: fmi3ValueReference,
    nDependencies: *mut usize,
) -> fmi3Status {
    let _ = (valueReference, nDependencies);
    let f = Function3::GetNumberOfVariableDependencies;
    with3(instance, f.name(), |i| i.unsupported3(f))
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetVariableDependencies(
    instance: fmi3Instance,
    dependent: fmi3ValueReference,
    elementIndicesOfDependent: *mut usize,
    independents: *mut fmi3ValueReference,
    elementIndicesOfIndependents: *mut usize,
    dependencyKinds: *mut fmi3DependencyKind,
    nDependencies: usize,
) -> fmi3Status {
    let _ = (dependent, elementIndicesOfDependent, independents, elementIndicesOfIndependents, dependencyKinds);
    let _ = nDependencies;
    let f = Function3::GetVariableDependencies;
    with3(instance, f.name(), |i| i.unsupported3(f))
}

// ------------------------------------------------------------------------- FMU state

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetFMUState(instance: fmi3Instance, FMUState: *mut fmi3FMUState) -> fmi3Status {
    with3(instance, "fmi3GetFMUState", |i| {
        if FMUState.is_null() {
            return null3(i, Function3::GetFMUState, "FMUState");
        }
        match i.get_fmu_state(*FMUState) {
            Ok(h) => {
                *FMUState = h;
                fmi2OK
            }
            Err(s) => s,
        }
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetFMUState(instance: fmi3Instance, FMUState: fmi3FMUState) -> fmi3Status {
    with3(instance, "fmi3SetFMUState", |i| i.set_fmu_state(FMUState))
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3FreeFMUState(instance: fmi3Instance, FMUState: *mut fmi3FMUState) -> fmi3Status {
    with3(instance, "fmi3FreeFMUState", |i| {
        if FMUState.is_null() {
            return fmi2OK; // nothing to free
        }
        let s = i.free_fmu_state(*FMUState);
        if s == fmi2OK {
            *FMUState = null_mut();
        }
        s
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SerializedFMUStateSize(
    instance: fmi3Instance,
    FMUState: fmi3FMUState,
    size: *mut usize,
) -> fmi3Status {
    with3(instance, "fmi3SerializedFMUStateSize", |i| {
        if size.is_null() {
            return null3(i, Function3::SerializedFMUStateSize, "size");
        }
        match i.serialize_fmu_state(Function::SerializedFMUstateSize, FMUState) {
            Ok(bytes) => {
                *size = bytes.len();
                fmi2OK
            }
            Err(s) => s,
        }
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SerializeFMUState(
    instance: fmi3Instance,
    FMUState: fmi3FMUState,
    serializedState: *mut fmi3Byte,
    size: usize,
) -> fmi3Status {
    let f = Function3::SerializeFMUState;
    with3(instance, f.name(), |i| {
        let bytes = match i.serialize_fmu_state(Function::SerializeFMUstate, FMUState) {
            Ok(b) => b,
            Err(s) => return s,
        };
        if size < bytes.len() {
            return i.error(&format!(
                "fmi3SerializeFMUState: buffer of {size} bytes is smaller than the state ({} bytes)",
                bytes.len()
            ));
        }
        let Some(out) = slice_mut(serializedState, bytes.len()) else { return null3(i, f, "serializedState") };
        out.copy_from_slice(&bytes);
        fmi2OK
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3DeserializeFMUState(
    instance: fmi3Instance,
    serializedState: *const fmi3Byte,
    size: usize,
    FMUState: *mut fmi3FMUState,
) -> fmi3Status {
    let f = Function3::DeserializeFMUState;
    with3(instance, f.name(), |i| {
        if FMUState.is_null() {
            return null3(i, f, "FMUState");
        }
        let Some(bytes) = slice(serializedState, size) else { return null3(i, f, "serializedState") };
        match i.deserialize_fmu_state(bytes, *FMUState) {
            Ok(h) => {
                *FMUState = h;
                fmi2OK
            }
            Err(s) => s,
        }
    })
}

// ------------------------------------------------------------------------- derivatives

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetDirectionalDerivative(
    instance: fmi3Instance,
    unknowns: *const fmi3ValueReference,
    nUnknowns: usize,
    knowns: *const fmi3ValueReference,
    nKnowns: usize,
    seed: *const fmi3Float64,
    nSeed: usize,
    sensitivity: *mut fmi3Float64,
    nSensitivity: usize,
) -> fmi3Status {
    let _ = (unknowns, nUnknowns, knowns, nKnowns, seed, nSeed, sensitivity, nSensitivity);
    let f = Function3::GetDirectionalDerivative;
    with3(instance, f.name(), |i| i.unsupported3(f))
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetAdjointDerivative(
    instance: fmi3Instance,
    unknowns: *const fmi3ValueReference,
    nUnknowns: usize,
    knowns: *const fmi3ValueReference,
    nKnowns: usize,
    seed: *const fmi3Float64,
    nSeed: usize,
    sensitivity: *mut fmi3Float64,
    nSensitivity: usize,
) -> fmi3Status {
    let _ = (unknowns, nUnknowns, knowns, nKnowns, seed, nSeed, sensitivity, nSensitivity);
    let f = Function3::GetAdjointDerivative;
    with3(instance, f.name(), |i| i.unsupported3(f))
}

// ------------------------------------------------------------------------- configuration mode

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3EnterConfigurationMode(instance: fmi3Instance) -> fmi3Status {
    let f = Function3::EnterConfigurationMode;
    with3(instance, f.name(), |i| i.unsupported3(f))
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3ExitConfigurationMode(instance: fmi3Instance) -> fmi3Status {
    let f = Function3::ExitConfigurationMode;
    with3(instance, f.name(), |i| i.unsupported3(f))
}

// ------------------------------------------------------------------------- clocks

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetIntervalDecimal(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    intervals: *mut fmi3Float64,
    qualifiers: *mut fmi3IntervalQualifier,
) -> fmi3Status {
    let _ = (valueReferences, nValueReferences, intervals, qualifiers);
    let f = Function3::GetIntervalDecimal;
    with3(instance, f.name(), |i| i.unsupported3(f))
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetIntervalFraction(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    counters: *mut fmi3UInt64,
    resolutions: *mut fmi3UInt64,
    qualifiers: *mut fmi3IntervalQualifier,
) -> fmi3Status {
    let _ = (valueReferences, nValueReferences, counters, resolutions, qualifiers);
    let f = Function3::GetIntervalFraction;
    with3(instance, f.name(), |i| i.unsupported3(f))
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetShiftDecimal(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    shifts: *mut fmi3Float64,
) -> fmi3Status {
    let _ = (valueReferences, nValueReferences, shifts);
    let f = Function3::GetShiftDecimal;
    with3(instance, f.name(), |i| i.unsupported3(f))
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetShiftFraction(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    counters: *mut fmi3UInt64,
    resolutions: *mut fmi3UInt64,
) -> fmi3Status {
    let _ = (valueReferences, nValueReferences, counters, resolutions);
    let f = Function3::GetShiftFraction;
    with3(instance, f.name(), |i| i.unsupported3(f))
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetIntervalDecimal(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    intervals: *const fmi3Float64,
) -> fmi3Status {
    let _ = (valueReferences, nValueReferences, intervals);
    let f = Function3::SetIntervalDecimal;
    with3(instance, f.name(), |i| i.unsupported3(f))
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetIntervalFraction(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    counters: *const fmi3UInt64,
    resolutions: *const fmi3UInt64,
) -> fmi3Status {
    let _ = (valueReferences, nValueReferences, counters, resolutions);
    let f = Function3::SetIntervalFraction;
    with3(instance, f.name(), |i| i.unsupported3(f))
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetShiftDecimal(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    shifts: *const fmi3Float64,
) -> fmi3Status {
    let _ = (valueReferences, nValueReferences, shifts);
    let f = Function3::SetShiftDecimal;
    with3(instance, f.name(), |i| i.unsupported3(f))
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetShiftFraction(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    counters: *const fmi3UInt64,
    resolutions: *const fmi3UInt64,
) -> fmi3Status {
    let _ = (valueReferences, nValueReferences, counters, resolutions);
    let f = Function3::SetShiftFraction;
    with3(instance, f.name(), |i| i.unsupported3(f))
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3EvaluateDiscreteStates(instance: fmi3Instance) -> fmi3Status {
    let f = Function3::EvaluateDiscreteStates;
    with3(instance, f.name(), |i| i.unsupported3(f))
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3UpdateDiscreteStates(
    instance: fmi3Instance,
    discreteStatesNeedUpdate: *mut fmi3Boolean,
    terminateSimulation: *mut fmi3Boolean,
    nominalsOfContinuousStatesChanged: *mut fmi3Boolean,
    valuesOfContinuousStatesChanged: *mut fmi3Boolean,
    nextEventTimeDefined: *mut fmi3Boolean,
    nextEventTime: *mut fmi3Float64,
) -> fmi3Status {
    let _ = (discreteStatesNeedUpdate, terminateSimulation, nominalsOfContinuousStatesChanged);
    let _ = (valuesOfContinuousStatesChanged, nextEventTimeDefined, nextEventTime);
    let f = Function3::UpdateDiscreteStates;
    with3(instance, f.name(), |i| i.unsupported3(f))
}

// ------------------------------------------------------------------------- model exchange

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3EnterContinuousTimeMode(instance: fmi3Instance) -> fmi3Status {
    let f = Function3::EnterContinuousTimeMode;
    with3(instance, f.name(), |i| i.unsupported3(f))
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3CompletedIntegratorStep(
    instance: fmi3Instance,
    noSetFMUStatePriorToCurrentPoint: fmi3Boolean,
    enterEventMode: *mut fmi3Boolean,
    terminateSimulation: *mut fmi3Boolean,
) -> fmi3Status {
    let _ = (noSetFMUStatePriorToCurrentPoint, enterEventMode, terminateSimulation);
    let f = Function3::CompletedIntegratorStep;
    with3(instance, f.name(), |i| i.unsupported3(f))
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetTime(instance: fmi3Instance, time: fmi3Float64) -> fmi3Status {
    let _ = time;
    let f = Function3::SetTime;
    with3(instance, f.name(), |i| i.unsupported3(f))
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetContinuousStates(
    instance: fmi3Instance,
    continuousStates: *const fmi3Float64,
    nContinuousStates: usize,
) -> fmi3Status {
    let _ = (continuousStates, nContinuousStates);
    let f = Function3::SetContinuousStates;
    with3(instance, f.name(), |i| i.unsupported3(f))
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetContinuousStateDerivatives(
    instance: fmi3Instance,
    derivatives: *mut fmi3Float64,
    nContinuousStates: usize,
) -> fmi3Status {
    let _ = (derivatives, nContinuousStates);
    let f = Function3::GetContinuousStateDerivatives;
    with3(instance, f.name(), |i| i.unsupported3(f))
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetEventIndicators(
    instance: fmi3Instance,
    eventIndicators: *mut fmi3Float64,
    nEventIndicators: usize,
) -> fmi3Status {
    let _ = (eventIndicators, nEventIndicators);
    let f = Function3::GetEventIndicators;
    with3(instance, f.name(), |i| i.unsupported3(f))
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetContinuousStates(
    instance: fmi3Instance,
    continuousStates: *mut fmi3Float64,
    nContinuousStates: usize,
) -> fmi3Status {
    let _ = (continuousStates, nContinuousStates);
    let f = Function3::GetContinuousStates;
    with3(instance, f.name(), |i| i.unsupported3(f))
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetNominalsOfContinuousStates(
    instance: fmi3Instance,
    nominals: *mut fmi3Float64,
    nContinuousStates: usize,
) -> fmi3Status {
    let _ = (nominals, nContinuousStates);
    let f = Function3::GetNominalsOfContinuousStates;
    with3(instance, f.name(), |i| i.unsupported3(f))
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetNumberOfEventIndicators(
    instance: fmi3Instance,
    nEventIndicators: *mut usize,
) -> fmi3Status {
    let _ = nEventIndicators;
    let f = Function3::GetNumberOfEventIndicators;
    with3(instance, f.name(), |i| i.unsupported3(f))
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetNumberOfContinuousStates(
    instance: fmi3Instance,
    nContinuousStates: *mut usize,
) -> fmi3Status {
    let _ = nContinuousStates;
    let f = Function3::GetNumberOfContinuousStates;
    with3(instance, f.name(), |i| i.unsupported3(f))
}

// ------------------------------------------------------------------------- scheduled execution

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3ActivateModelPartition(
    instance: fmi3Instance,
    clockReference: fmi3ValueReference,
    activationTime: fmi3Float64,
) -> fmi3Status {
    let _ = (clockReference, activationTime);
    let f = Function3::ActivateModelPartition;
    with3(instance, f.name(), |i| i.unsupported3(f))
}

// ------------------------------------------------------------------------- co-simulation

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3EnterStepMode(instance: fmi3Instance) -> fmi3Status {
    let f = Function3::EnterStepMode;
    with3(instance, f.name(), |i| i.unsupported3(f))
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetOutputDerivatives(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    orders: *const fmi3Int32,
    values: *mut fmi3Float64,
    nValues: usize,
) -> fmi3Status {
    let _ = (valueReferences, orders, values, nValues);
    let f = Function3::GetOutputDerivatives;
    with3(instance, f.name(), |i| if nValueReferences == 0 { fmi2OK } else { i.unsupported3(f) })
}

/// `fmi3DoStep`: a step of the same core as `fmi2DoStep`. A step that cannot be completed
/// returns `fmi3Discard` with the state at `currentCommunicationPoint` (which is then
/// `lastSuccessfulTime`) and the instance in Step Mode: the master may retry, e.g. with a
/// shorter step. Steps never return early and need no event handling.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3DoStep(
    instance: fmi3Instance,
    currentCommunicationPoint: fmi3Float64,
    communicationStepSize: fmi3Float64,
    noSetFMUStatePriorToCurrentPoint: fmi3Boolean,
    eventHandlingNeeded: *mut fmi3Boolean,
    terminateSimulation: *mut fmi3Boolean,
    earlyReturn: *mut fmi3Boolean,
    lastSuccessfulTime: *mut fmi3Float64,
) -> fmi3Status {
    let f = Function3::DoStep;
    with3(instance, f.name(), |i| {
        i.trace(|| {
            format!("fmi3DoStep(currentCommunicationPoint={currentCommunicationPoint}, communicationStepSize={communicationStepSize}, noSetFMUStatePriorToCurrentPoint={noSetFMUStatePriorToCurrentPoint})")
        });
        for (p, what) in [
            (eventHandlingNeeded.is_null(), "eventHandlingNeeded"),
            (terminateSimulation.is_null(), "terminateSimulation"),
            (earlyReturn.is_null(), "earlyReturn"),
            (lastSuccessfulTime.is_null(), "lastSuccessfulTime"),
        ] {
            if p {
                return null3(i, f, what);
            }
        }
        let s = i.do_step(currentCommunicationPoint, communicationStepSize);
        *eventHandlingNeeded = false;
        *terminateSimulation = false;
        *earlyReturn = false;
        *lastSuccessfulTime = i.run().last_successful_time;
        s
    })
}
