//! The C types of the FMI 3.0 headers (fmi3PlatformTypes.h, fmi3FunctionTypes.h), written from
//! the standard.
#![allow(non_camel_case_types, non_upper_case_globals)]

use std::os::raw::{c_char, c_void};

pub type fmi3Instance = *mut c_void;
pub type fmi3InstanceEnvironment = *mut c_void;
pub type fmi3FMUState = *mut c_void;
pub type fmi3ValueReference = u32;
pub type fmi3Float32 = f32;
pub type fmi3Float64 = f64;
pub type fmi3Int8 = i8;
pub type fmi3UInt8 = u8;
pub type fmi3Int16 = i16;
pub type fmi3UInt16 = u16;
pub type fmi3Int32 = i32;
pub type fmi3UInt32 = u32;
pub type fmi3Int64 = i64;
pub type fmi3UInt64 = u64;
/// C's `bool`, one byte. Read as a byte (any non-zero is true), so that a caller's byte that is
/// neither 0 nor 1 is no undefined behaviour here.
pub type fmi3Boolean = u8;
pub type fmi3Char = c_char;
pub type fmi3String = *const fmi3Char;
pub type fmi3Byte = u8;
pub type fmi3Binary = *const fmi3Byte;
/// C's `bool`, as [`fmi3Boolean`].
pub type fmi3Clock = u8;

pub const fmi3True: fmi3Boolean = 1;
pub const fmi3False: fmi3Boolean = 0;

/// `fmi3Status`: the values of [`crate::fmi::status`] (no Pending in FMI 3.0).
pub type fmi3Status = crate::fmi::Status;
pub const fmi3OK: fmi3Status = crate::fmi::status::OK;
pub const fmi3Warning: fmi3Status = crate::fmi::status::WARNING;
pub const fmi3Discard: fmi3Status = crate::fmi::status::DISCARD;
pub const fmi3Error: fmi3Status = crate::fmi::status::ERROR;
pub const fmi3Fatal: fmi3Status = crate::fmi::status::FATAL;

/// `fmi3DependencyKind` (a C enum).
pub type fmi3DependencyKind = std::os::raw::c_int;
/// `fmi3IntervalQualifier` (a C enum).
pub type fmi3IntervalQualifier = std::os::raw::c_int;

/// `(instanceEnvironment, status, category, message)`: the core's
/// [`MessageLogger`](crate::fmi::logger::MessageLogger).
pub type fmi3LogMessageCallback = crate::fmi::logger::MessageLogger;
pub type fmi3ClockUpdateCallback = Option<unsafe extern "C" fn(fmi3InstanceEnvironment)>;
pub type fmi3IntermediateUpdateCallback = Option<
    unsafe extern "C" fn(
        fmi3InstanceEnvironment,
        fmi3Float64,
        fmi3Boolean,
        fmi3Boolean,
        fmi3Boolean,
        fmi3Boolean,
        *mut fmi3Boolean,
        *mut fmi3Float64,
    ),
>;
pub type fmi3LockPreemptionCallback = Option<unsafe extern "C" fn()>;
pub type fmi3UnlockPreemptionCallback = Option<unsafe extern "C" fn()>;
