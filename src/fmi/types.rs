//! The C types of FMI 2.0 (`fmi2TypesPlatform.h`, `fmi2FunctionTypes.h`) as Rust sees them.
//!
//! Enums that come *from* the host (`fmi2Type`, `fmi2StatusKind`) and the returned
//! `fmi2Status` are plain `c_int`: an out-of-range value in a Rust enum would be undefined
//! behaviour. `fmi2Boolean` is `int`, never Rust `bool`. Every callback field is an `Option`
//! (a NULL in a non-nullable `fn` is undefined behaviour) and the logger is C-variadic.

// The C types and constants of the standard, complete: not all are used by the exports.
#![cfg_attr(not(feature = "internals"), allow(dead_code))]
#![allow(non_camel_case_types, non_snake_case, non_upper_case_globals)]

use std::ffi::{c_char, c_int, c_uint, c_void};

pub type fmi2Component = *mut c_void;
pub type fmi2ComponentEnvironment = *mut c_void;
pub type fmi2FMUstate = *mut c_void;
pub type fmi2ValueReference = c_uint;
pub type fmi2Real = f64;
pub type fmi2Integer = c_int;
pub type fmi2Boolean = c_int;
pub type fmi2Char = c_char;
pub type fmi2String = *const fmi2Char;
pub type fmi2Byte = c_char;

/// `fmi2Status` (a C enum: `int`).
pub type fmi2Status = c_int;
pub const fmi2OK: fmi2Status = 0;
pub const fmi2Warning: fmi2Status = 1;
pub const fmi2Discard: fmi2Status = 2;
pub const fmi2Error: fmi2Status = 3;
pub const fmi2Fatal: fmi2Status = 4;
pub const fmi2Pending: fmi2Status = 5;

/// `fmi2Type` (a C enum: `int`).
pub type fmi2Type = c_int;
pub const fmi2ModelExchange: fmi2Type = 0;
pub const fmi2CoSimulation: fmi2Type = 1;

/// `fmi2StatusKind` (a C enum: `int`).
pub type fmi2StatusKind = c_int;
pub const fmi2DoStepStatus: fmi2StatusKind = 0;
pub const fmi2PendingStatus: fmi2StatusKind = 1;
pub const fmi2LastSuccessfulTime: fmi2StatusKind = 2;
pub const fmi2Terminated: fmi2StatusKind = 3;

pub const fmi2True: fmi2Boolean = 1;
pub const fmi2False: fmi2Boolean = 0;

/// `fmi2CallbackLogger`: C-variadic; we always call it with a pre-formatted, `%`-escaped
/// message and no variadic arguments.
pub type fmi2CallbackLogger =
    Option<unsafe extern "C" fn(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...)>;
pub type fmi2CallbackAllocateMemory = Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>;
pub type fmi2CallbackFreeMemory = Option<unsafe extern "C" fn(*mut c_void)>;
pub type fmi2StepFinished = Option<unsafe extern "C" fn(fmi2ComponentEnvironment, fmi2Status)>;

/// `fmi2CallbackFunctions`: five pointer-sized fields (natural layout under `pack(8)`).
#[repr(C)]
#[derive(Clone, Copy)]
pub struct fmi2CallbackFunctions {
    pub logger: fmi2CallbackLogger,
    pub allocateMemory: fmi2CallbackAllocateMemory,
    pub freeMemory: fmi2CallbackFreeMemory,
    pub stepFinished: fmi2StepFinished,
    pub componentEnvironment: fmi2ComponentEnvironment,
}

// The struct and the enums cannot be checked by the header compile (anonymous C types):
// pin their layout here.
const _: () = {
    use std::mem::{align_of, offset_of, size_of};
    let p = size_of::<*const c_void>();
    assert!(size_of::<fmi2CallbackFunctions>() == 5 * p);
    assert!(align_of::<fmi2CallbackFunctions>() == p);
    assert!(offset_of!(fmi2CallbackFunctions, logger) == 0);
    assert!(offset_of!(fmi2CallbackFunctions, allocateMemory) == p);
    assert!(offset_of!(fmi2CallbackFunctions, freeMemory) == 2 * p);
    assert!(offset_of!(fmi2CallbackFunctions, stepFinished) == 3 * p);
    assert!(offset_of!(fmi2CallbackFunctions, componentEnvironment) == 4 * p);
    assert!(size_of::<fmi2Boolean>() == 4);
    assert!(size_of::<fmi2ValueReference>() == 4);
    assert!(size_of::<fmi2Status>() == 4);
    assert!(size_of::<fmi2CallbackLogger>() == p);
};

/// Human-readable status name (for log messages).
pub fn status_name(s: fmi2Status) -> &'static str {
    match s {
        fmi2OK => "fmi2OK",
        fmi2Warning => "fmi2Warning",
        fmi2Discard => "fmi2Discard",
        fmi2Error => "fmi2Error",
        fmi2Fatal => "fmi2Fatal",
        fmi2Pending => "fmi2Pending",
        _ => "unknown status",
    }
}
