//! The 44 functions of the FMI 2.0 C ABI (Co-Simulation and Model Exchange). Each is thin: catch panics, check the
//! pointers, find the instance, call [`Instance`]. No panic crosses the boundary and nothing is
//! printed: a panic (a bug) is caught, logged through the importer's logger and answered with
//! `fmi2Error`.
//!
//! # Safety
//!
//! Every function that takes a pointer is `unsafe`: it relies on the caller keeping the FMI 2.0
//! contract (FMI 2.0.4, 2.1), which is this module's one safety statement:
//! - an `fmi2Component` is NULL or a value returned by `fmi2Instantiate` and not yet passed to
//!   `fmi2FreeInstance`, and no two calls use one instance at the same time;
//! - an array argument is NULL or points to as many valid elements as its length argument says
//!   (`nvr`, `nx`, `ni`, `size`, ...), writable where the function writes to it, for the call;
//! - a string is NULL or NUL-terminated and lives for the call;
//! - an `fmi2FMUstate` is NULL or a state this FMU returned and not yet freed; an out-pointer
//!   (`fmi2FMUstate*`, `size_t*`, `fmi2EventInfo*`, ...) is NULL or points to one writable value.
//!
//! Within that contract the functions check what can be checked (NULL, handles against the live
//! registries, the magic of an instance) and refuse the rest with a status and a message.
#![allow(non_snake_case)]

use super::instance::{allowed, Instance, Interface};
use super::logger::Logger;
use super::types::*;
use super::variables::VariableKind;
use crate::fmi::ffi::{self, guarded, install_panic_hook, null_argument, slice, slice_mut, string};
use crate::fmi::Standard;
use crate::text::Number;
use std::os::raw::c_char;
use std::ptr;

/// Calls `body` on the FMI 2.0 instance behind `c` with panics caught ([`crate::fmi::ffi`]).
///
/// # Safety
/// `c` must be NULL or a live instance of ours (the FMI contract).
unsafe fn with_instance(
    c: fmi2Component,
    function: &str,
    body: impl FnOnce(&mut Instance) -> fmi2Status,
) -> fmi2Status {
    // SAFETY: passed on from this function's contract.
    unsafe { crate::fmi::ffi::with_instance(Standard::Fmi2, c, function, body) }
}

#[no_mangle]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

#[no_mangle]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

/// `fmi2Instantiate` of FMI 2.0.
///
/// # Safety
/// The FMI 2.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi2Instantiate(
    instanceName: fmi2String,
    fmuType: fmi2Type,
    fmuGUID: fmi2String,
    _fmuResourceLocation: fmi2String,
    functions: *const fmi2CallbackFunctions,
    _visible: fmi2Boolean,
    loggingOn: fmi2Boolean,
) -> fmi2Component {
    install_panic_hook();
    if functions.is_null() {
        return ptr::null_mut();
    }
    // SAFETY: non-NULL and, by the FMI contract, pointing to the importer's callback struct; we
    // copy it, since the standard does not promise that the struct outlives this call.
    let functions = unsafe { *functions };
    guarded(|| {
        // SAFETY: the FMI contract: strings are NULL or NUL-terminated.
        let name = unsafe { string(instanceName) }.map(|s| s.into_owned()).unwrap_or_default();
        let logger = |categories, on| Logger::printf(functions.logger, functions.componentEnvironment, &name, categories, on);
        let refuse = |message: &str| {
            logger(&["logStatusError"], false).log(fmi2Error, &format!("fmi2Instantiate: {message}"));
            ptr::null_mut()
        };
        if name.is_empty() {
            return refuse("instanceName must be a non-empty string");
        }
        // SAFETY: as above.
        let Some(guid) = (unsafe { string(fmuGUID) }) else { return refuse("fmuGUID is NULL") };
        let Some(factory) = crate::registered_models().iter().find(|f| f.info.guid == guid) else {
            let known: Vec<String> =
                crate::registered_models().iter().map(|f| format!("{} {}", f.info.model_identifier, f.info.guid)).collect();
            return refuse(&format!(
                "fmuGUID {guid} matches none of this binary's models ({}): the modelDescription.xml and the binary do not belong together",
                known.join(", ")
            ));
        };
        let interface = match fmuType {
            fmi2CoSimulation => Interface::CoSimulation,
            fmi2ModelExchange if factory.info.model_exchange => Interface::ModelExchange,
            _ => {
                return refuse(&format!(
                    "fmuType {fmuType} is not an interface {} implements (fmi2ModelExchange = 0{}, fmi2CoSimulation = 1)",
                    factory.info.model_identifier,
                    if factory.info.model_exchange { "" } else { " is not declared" }
                ))
            }
        };
        let logger = logger(factory.info.log_categories, loggingOn != fmi2False);
        let instance = Box::new(Instance::new(factory.create, logger, interface));
        instance.trace(|| format!("fmi2Instantiate: {} ({})", factory.info.model_identifier, factory.info.guid));
        Box::into_raw(instance) as fmi2Component
    })
    .unwrap_or(ptr::null_mut())
}

/// `fmi2FreeInstance` of FMI 2.0.
///
/// # Safety
/// The FMI 2.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeInstance(c: fmi2Component) {
    // SAFETY: the FMI contract: NULL or a live instance of ours, freed once.
    unsafe { crate::fmi::ffi::free_instance(c) }
}

/// `fmi2SetDebugLogging` of FMI 2.0.
///
/// # Safety
/// The FMI 2.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: fmi2Component,
    loggingOn: fmi2Boolean,
    nCategories: usize,
    categories: *const fmi2String,
) -> fmi2Status {
    const F: &str = "fmi2SetDebugLogging";
    with_instance(c, F, |i| {
        // SAFETY: the FMI contract: `categories` holds nCategories strings.
        let Some(list) = (unsafe { slice(categories, nCategories) }) else {
            return null_argument(i, F, "categories");
        };
        let mut names = Vec::with_capacity(list.len());
        for &s in list {
            // SAFETY: each entry is NULL or NUL-terminated.
            match unsafe { string(s) } {
                Some(name) => names.push(name.into_owned()),
                None => return null_argument(i, F, "a category name"),
            }
        }
        let names: Vec<&str> = names.iter().map(String::as_str).collect();
        i.set_debug_logging(loggingOn != fmi2False, &names)
    })
}

/// `fmi2SetupExperiment` of FMI 2.0.
///
/// # Safety
/// The FMI 2.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: fmi2Component,
    _toleranceDefined: fmi2Boolean,
    _tolerance: fmi2Real,
    startTime: fmi2Real,
    stopTimeDefined: fmi2Boolean,
    stopTime: fmi2Real,
) -> fmi2Status {
    with_instance(c, "fmi2SetupExperiment", |i| {
        i.trace(|| format!("fmi2SetupExperiment(startTime = {}, stopTimeDefined = {stopTimeDefined}, stopTime = {})", Number(startTime), Number(stopTime)));
        // The tolerance is ignored: this FMU integrates with a fixed step.
        i.setup_experiment(
            startTime,
            (stopTimeDefined != fmi2False).then_some(stopTime),
        )
    })
}

/// `fmi2EnterInitializationMode` of FMI 2.0.
///
/// # Safety
/// The FMI 2.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status {
    with_instance(c, "fmi2EnterInitializationMode", |i| {
        i.enter_initialization_mode()
    })
}

/// `fmi2ExitInitializationMode` of FMI 2.0.
///
/// # Safety
/// The FMI 2.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status {
    with_instance(c, "fmi2ExitInitializationMode", |i| {
        i.exit_initialization_mode()
    })
}

/// `fmi2Terminate` of FMI 2.0.
///
/// # Safety
/// The FMI 2.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi2Terminate(c: fmi2Component) -> fmi2Status {
    // SAFETY: the FMI contract (module documentation): `c` is NULL or a live instance.
    unsafe { with_instance(c, "fmi2Terminate", |i| i.terminate()) }
}

/// `fmi2Reset` of FMI 2.0.
///
/// # Safety
/// The FMI 2.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi2Reset(c: fmi2Component) -> fmi2Status {
    // SAFETY: the FMI contract (module documentation): `c` is NULL or a live instance.
    unsafe { with_instance(c, "fmi2Reset", |i| i.reset()) }
}

/// `fmi2GetReal` of FMI 2.0.
///
/// # Safety
/// The FMI 2.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Real,
) -> fmi2Status {
    const F: &str = "fmi2GetReal";
    with_instance(c, F, |i| {
        // SAFETY: the FMI contract: vr and value hold nvr elements each.
        let (Some(vrs), Some(values)) =
            (unsafe { slice(vr, nvr) }, unsafe { slice_mut(value, nvr) })
        else {
            return null_argument(i, F, "vr or value");
        };
        let status = i.get_real(vrs, values);
        i.trace(|| {
            format!(
                "{F}: {}",
                i.assignments(vrs, values.iter().map(|x| Number(*x)))
            )
        });
        status
    })
}

/// `fmi2SetReal` of FMI 2.0.
///
/// # Safety
/// The FMI 2.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi2SetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Real,
) -> fmi2Status {
    const F: &str = "fmi2SetReal";
    with_instance(c, F, |i| {
        // SAFETY: the FMI contract: vr and value hold nvr elements each.
        let (Some(vrs), Some(values)) = (unsafe { slice(vr, nvr) }, unsafe { slice(value, nvr) })
        else {
            return null_argument(i, F, "vr or value");
        };
        i.trace(|| {
            format!(
                "{F}: {}",
                i.assignments(vrs, values.iter().map(|x| Number(*x)))
            )
        });
        i.set_real(vrs, values)
    })
}

/// `fmi2GetInteger` and `fmi2GetBoolean` (both `int` in C): the declared variables of `kind`.
///
/// # Safety
/// The FMI contract: `vr` and `value` hold `nvr` elements each.
unsafe fn get_discrete(
    c: fmi2Component,
    function: &str,
    kind: VariableKind,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Integer,
) -> fmi2Status {
    with_instance(c, function, |i| {
        // SAFETY: the FMI contract: vr and value hold nvr elements each.
        let Some(vrs) = (unsafe { slice(vr, nvr) }) else {
            return null_argument(i, function, "vr");
        };
        // SAFETY: as above.
        let Some(values) = (unsafe { slice_mut(value, nvr) }) else {
            return null_argument(i, function, "value");
        };
        let status = i.get_discrete(function, kind, vrs, values);
        i.trace(|| format!("{function}: {}", i.assignments(vrs, values.iter())));
        status
    })
}

/// `fmi2SetInteger` and `fmi2SetBoolean`.
///
/// # Safety
/// The FMI contract: `vr` and `value` hold `nvr` elements each.
unsafe fn set_discrete(
    c: fmi2Component,
    function: &str,
    kind: VariableKind,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Integer,
) -> fmi2Status {
    with_instance(c, function, |i| {
        // SAFETY: the FMI contract: vr and value hold nvr elements each.
        let Some(vrs) = (unsafe { slice(vr, nvr) }) else {
            return null_argument(i, function, "vr");
        };
        // SAFETY: as above.
        let Some(values) = (unsafe { slice(value, nvr) }) else {
            return null_argument(i, function, "value");
        };
        i.trace(|| format!("{function}: {}", i.assignments(vrs, values)));
        i.set_discrete(function, kind, vrs, values)
    })
}

/// `fmi2GetInteger` of FMI 2.0.
///
/// # Safety
/// The FMI 2.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Integer,
) -> fmi2Status {
    // SAFETY: the FMI contract, passed on.
    unsafe { get_discrete(c, "fmi2GetInteger", VariableKind::Integer, vr, nvr, value) }
}

/// `fmi2GetBoolean` of FMI 2.0.
///
/// # Safety
/// The FMI 2.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetBoolean(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    // SAFETY: the FMI contract, passed on (fmi2Boolean is an int, like fmi2Integer).
    unsafe { get_discrete(c, "fmi2GetBoolean", VariableKind::Boolean, vr, nvr, value) }
}

/// `fmi2GetString` of FMI 2.0.
///
/// # Safety
/// The FMI 2.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetString(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2String,
) -> fmi2Status {
    const F: &str = "fmi2GetString";
    with_instance(c, F, |i| {
        // SAFETY: the FMI contract: vr and value hold nvr elements each.
        let Some(vrs) = (unsafe { slice(vr, nvr) }) else {
            return null_argument(i, F, "vr");
        };
        // SAFETY: as above.
        let Some(values) = (unsafe { slice_mut(value, nvr) }) else {
            return null_argument(i, F, "value");
        };
        i.get_string(vrs, values)
    })
}

/// `fmi2SetInteger` of FMI 2.0.
///
/// # Safety
/// The FMI 2.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi2SetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Integer,
) -> fmi2Status {
    // SAFETY: the FMI contract, passed on.
    unsafe { set_discrete(c, "fmi2SetInteger", VariableKind::Integer, vr, nvr, value) }
}

/// `fmi2SetBoolean` of FMI 2.0.
///
/// # Safety
/// The FMI 2.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi2SetBoolean(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Boolean,
) -> fmi2Status {
    // SAFETY: the FMI contract, passed on (fmi2Boolean is an int, like fmi2Integer).
    unsafe { set_discrete(c, "fmi2SetBoolean", VariableKind::Boolean, vr, nvr, value) }
}

/// `fmi2SetString` of FMI 2.0.
///
/// # Safety
/// The FMI 2.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi2SetString(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2String,
) -> fmi2Status {
    const F: &str = "fmi2SetString";
    with_instance(c, F, |i| {
        // SAFETY: the FMI contract: vr and value hold nvr elements each.
        let Some(vrs) = (unsafe { slice(vr, nvr) }) else {
            return null_argument(i, F, "vr");
        };
        // SAFETY: as above.
        let Some(pointers) = (unsafe { slice(value, nvr) }) else {
            return null_argument(i, F, "value");
        };
        if !i.info().has_kind(VariableKind::String) {
            return i.set_string(vrs, &[]); // refused by reference, the strings unread
        }
        let mut values = Vec::with_capacity(pointers.len());
        for &p in pointers {
            // SAFETY: the FMI contract: each value is NULL or NUL-terminated.
            match unsafe { string(p) } {
                Some(text) => values.push(text.into_owned()),
                None => return null_argument(i, F, "a value"),
            }
        }
        i.trace(|| {
            format!(
                "{F}: {}",
                i.assignments(vrs, values.iter().map(|s| format!("{s:?}")))
            )
        });
        i.set_string(vrs, &values)
    })
}

/// `fmi2GetFMUstate` of FMI 2.0 ([`ffi::get_fmu_state`], FMI 3.0's too).
///
/// # Safety
/// The FMI 2.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetFMUstate(
    c: fmi2Component,
    FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    // SAFETY: the helper's contract is part of the FMI 2.0 contract.
    unsafe { ffi::get_fmu_state(Standard::Fmi2, c, FMUstate) }
}

/// `fmi2SetFMUstate` of FMI 2.0 ([`ffi::set_fmu_state`], FMI 3.0's too).
///
/// # Safety
/// The FMI 2.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi2SetFMUstate(c: fmi2Component, FMUstate: fmi2FMUstate) -> fmi2Status {
    // SAFETY: the helper's contract is part of the FMI 2.0 contract.
    unsafe { ffi::set_fmu_state(Standard::Fmi2, c, FMUstate) }
}

/// `fmi2FreeFMUstate` of FMI 2.0 ([`ffi::free_fmu_state`], FMI 3.0's too).
///
/// # Safety
/// The FMI 2.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeFMUstate(
    c: fmi2Component,
    FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    // SAFETY: the helper's contract is part of the FMI 2.0 contract.
    unsafe { ffi::free_fmu_state(Standard::Fmi2, c, FMUstate) }
}

/// `fmi2SerializedFMUstateSize` of FMI 2.0 ([`ffi::serialized_fmu_state_size`], FMI 3.0's too).
///
/// # Safety
/// The FMI 2.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
    c: fmi2Component,
    FMUstate: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    // SAFETY: the helper's contract is part of the FMI 2.0 contract.
    unsafe { ffi::serialized_fmu_state_size(Standard::Fmi2, c, FMUstate, size) }
}

/// `fmi2SerializeFMUstate` of FMI 2.0 ([`ffi::serialize_fmu_state`], FMI 3.0's too).
///
/// # Safety
/// The FMI 2.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: fmi2Component,
    FMUstate: fmi2FMUstate,
    serializedState: *mut fmi2Byte,
    size: usize,
) -> fmi2Status {
    // SAFETY: the helper's contract is part of the FMI 2.0 contract.
    unsafe { ffi::serialize_fmu_state(Standard::Fmi2, c, FMUstate, serializedState.cast(), size) }
}

/// `fmi2DeSerializeFMUstate` of FMI 2.0 ([`ffi::deserialize_fmu_state`], FMI 3.0's too).
///
/// # Safety
/// The FMI 2.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: fmi2Component,
    serializedState: *const fmi2Byte,
    size: usize,
    FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    // SAFETY: the helper's contract is part of the FMI 2.0 contract.
    unsafe { ffi::deserialize_fmu_state(Standard::Fmi2, c, serializedState.cast(), size, FMUstate) }
}

/// `fmi2GetDirectionalDerivative` of FMI 2.0.
///
/// # Safety
/// The FMI 2.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: fmi2Component,
    vUnknown_ref: *const fmi2ValueReference,
    nUnknown: usize,
    vKnown_ref: *const fmi2ValueReference,
    nKnown: usize,
    dvKnown: *const fmi2Real,
    dvUnknown: *mut fmi2Real,
) -> fmi2Status {
    const F: &str = "fmi2GetDirectionalDerivative";
    with_instance(c, F, |i| {
        // SAFETY: the FMI contract: the arrays hold nUnknown and nKnown elements.
        let arrays = unsafe {
            (
                slice(vUnknown_ref, nUnknown),
                slice(vKnown_ref, nKnown),
                slice(dvKnown, nKnown),
                slice_mut(dvUnknown, nUnknown),
            )
        };
        let (Some(unknowns), Some(knowns), Some(dv_known), Some(dv_unknown)) = arrays else {
            return null_argument(i, F, "vUnknown_ref, vKnown_ref, dvKnown or dvUnknown");
        };
        i.directional_derivative(unknowns, knowns, dv_known, dv_unknown)
    })
}

/// `fmi2SetRealInputDerivatives` of FMI 2.0.
///
/// # Safety
/// The FMI 2.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    _nvr: usize,
    _order: *const fmi2Integer,
    _value: *const fmi2Real,
) -> fmi2Status {
    const F: &str = "fmi2SetRealInputDerivatives";
    with_instance(c, F, |i| {
        i.unsupported(
            F,
            allowed::SET_INPUT_DERIVATIVES,
            "inputs are held constant over a step (canInterpolateInputs = false)",
        )
    })
}

/// `fmi2GetRealOutputDerivatives` of FMI 2.0.
///
/// # Safety
/// The FMI 2.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    _nvr: usize,
    _order: *const fmi2Integer,
    _value: *mut fmi2Real,
) -> fmi2Status {
    const F: &str = "fmi2GetRealOutputDerivatives";
    with_instance(c, F, |i| {
        i.unsupported(
            F,
            allowed::GET_OUTPUT_DERIVATIVES,
            "output derivatives are not provided (maxOutputDerivativeOrder = 0)",
        )
    })
}

/// `fmi2DoStep` of FMI 2.0.
///
/// # Safety
/// The FMI 2.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi2DoStep(
    c: fmi2Component,
    currentCommunicationPoint: fmi2Real,
    communicationStepSize: fmi2Real,
    _noSetFMUStatePriorToCurrentPoint: fmi2Boolean,
) -> fmi2Status {
    with_instance(c, "fmi2DoStep", |i| {
        i.trace(|| {
            format!(
                "fmi2DoStep(currentCommunicationPoint = {}, communicationStepSize = {})",
                Number(currentCommunicationPoint),
                Number(communicationStepSize)
            )
        });
        i.do_step(currentCommunicationPoint, communicationStepSize)
    })
}

/// `fmi2CancelStep` of FMI 2.0.
///
/// # Safety
/// The FMI 2.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi2CancelStep(c: fmi2Component) -> fmi2Status {
    // Steps are synchronous, so the state in which cancelling is allowed (Step In Progress) never occurs.
    with_instance(c, "fmi2CancelStep", |i| {
        i.unsupported("fmi2CancelStep", 0, "steps are synchronous")
    })
}

/// `fmi2GetStatus` of FMI 2.0.
///
/// # Safety
/// The FMI 2.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Status,
) -> fmi2Status {
    const F: &str = "fmi2GetStatus";
    with_instance(c, F, |i| {
        if let Err(e) = i.status_check(F) {
            return e;
        }
        if value.is_null() {
            return null_argument(i, F, "value");
        }
        i.status_not_available(F, s)
    })
}

/// `fmi2GetRealStatus` of FMI 2.0.
///
/// # Safety
/// The FMI 2.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Real,
) -> fmi2Status {
    const F: &str = "fmi2GetRealStatus";
    with_instance(c, F, |i| {
        if let Err(e) = i.status_check(F) {
            return e;
        }
        if value.is_null() {
            return null_argument(i, F, "value");
        }
        if s != fmi2LastSuccessfulTime {
            return i.status_not_available(F, s);
        }
        // SAFETY: checked non-NULL; the importer passes a pointer to one fmi2Real.
        unsafe { *value = i.last_successful_time() };
        fmi2OK
    })
}

/// `fmi2GetIntegerStatus` of FMI 2.0.
///
/// # Safety
/// The FMI 2.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetIntegerStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Integer,
) -> fmi2Status {
    const F: &str = "fmi2GetIntegerStatus";
    with_instance(c, F, |i| {
        if let Err(e) = i.status_check(F) {
            return e;
        }
        if value.is_null() {
            return null_argument(i, F, "value");
        }
        i.status_not_available(F, s)
    })
}

/// `fmi2GetBooleanStatus` of FMI 2.0.
///
/// # Safety
/// The FMI 2.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetBooleanStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    const F: &str = "fmi2GetBooleanStatus";
    with_instance(c, F, |i| {
        if let Err(e) = i.status_check(F) {
            return e;
        }
        if value.is_null() {
            return null_argument(i, F, "value");
        }
        if s != fmi2Terminated {
            return i.status_not_available(F, s);
        }
        // SAFETY: checked non-NULL; the importer passes a pointer to one fmi2Boolean.
        unsafe { *value = if i.terminated() { fmi2True } else { fmi2False } };
        fmi2OK
    })
}

/// `fmi2GetStringStatus` of FMI 2.0.
///
/// # Safety
/// The FMI 2.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetStringStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2String,
) -> fmi2Status {
    const F: &str = "fmi2GetStringStatus";
    with_instance(c, F, |i| {
        if let Err(e) = i.status_check(F) {
            return e;
        }
        if value.is_null() {
            return null_argument(i, F, "value");
        }
        i.status_not_available(F, s)
    })
}

// ---------------------------------------------------------------- Model Exchange

/// `fmi2EnterEventMode` of FMI 2.0.
///
/// # Safety
/// The FMI 2.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi2EnterEventMode(c: fmi2Component) -> fmi2Status {
    // SAFETY: the FMI contract (module documentation): `c` is NULL or a live instance.
    unsafe { with_instance(c, "fmi2EnterEventMode", |i| i.enter_event_mode()) }
}

/// `fmi2NewDiscreteStates` of FMI 2.0.
///
/// # Safety
/// The FMI 2.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi2NewDiscreteStates(
    c: fmi2Component,
    eventInfo: *mut fmi2EventInfo,
) -> fmi2Status {
    const F: &str = "fmi2NewDiscreteStates";
    with_instance(c, F, |i| {
        if eventInfo.is_null() {
            return null_argument(i, F, "fmi2EventInfo");
        }
        let update = match i.new_discrete_states() {
            Ok(update) => update,
            Err(e) => return e,
        };
        let flag = |b: bool| if b { fmi2True } else { fmi2False };
        let info = fmi2EventInfo {
            newDiscreteStatesNeeded: flag(update.new_discrete_states_needed),
            terminateSimulation: flag(update.terminate_simulation),
            nominalsOfContinuousStatesChanged: fmi2False,
            valuesOfContinuousStatesChanged: flag(update.values_of_continuous_states_changed),
            nextEventTimeDefined: flag(update.next_event_time.is_some()),
            nextEventTime: update.next_event_time.unwrap_or(0.0),
        };
        // SAFETY: checked non-NULL; the importer passes a pointer to one fmi2EventInfo.
        unsafe { *eventInfo = info };
        fmi2OK
    })
}

/// `fmi2EnterContinuousTimeMode` of FMI 2.0.
///
/// # Safety
/// The FMI 2.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi2EnterContinuousTimeMode(c: fmi2Component) -> fmi2Status {
    with_instance(c, "fmi2EnterContinuousTimeMode", |i| {
        i.enter_continuous_time_mode()
    })
}

/// `fmi2CompletedIntegratorStep` of FMI 2.0.
///
/// # Safety
/// The FMI 2.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi2CompletedIntegratorStep(
    c: fmi2Component,
    _noSetFMUStatePriorToCurrentPoint: fmi2Boolean,
    enterEventMode: *mut fmi2Boolean,
    terminateSimulation: *mut fmi2Boolean,
) -> fmi2Status {
    const F: &str = "fmi2CompletedIntegratorStep";
    with_instance(c, F, |i| {
        if enterEventMode.is_null() || terminateSimulation.is_null() {
            return null_argument(i, F, "enterEventMode or terminateSimulation");
        }
        match i.completed_integrator_step() {
            Ok(terminate) => {
                // SAFETY: both checked non-NULL; each points to one fmi2Boolean.
                unsafe {
                    *enterEventMode = fmi2False;
                    *terminateSimulation = if terminate { fmi2True } else { fmi2False };
                }
                fmi2OK
            }
            Err(e) => e,
        }
    })
}

/// `fmi2SetTime` of FMI 2.0.
///
/// # Safety
/// The FMI 2.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi2SetTime(c: fmi2Component, time: fmi2Real) -> fmi2Status {
    // SAFETY: the FMI contract (module documentation): `c` is NULL or a live instance.
    unsafe { with_instance(c, "fmi2SetTime", |i| i.set_time(time)) }
}

/// `fmi2SetContinuousStates` of FMI 2.0.
///
/// # Safety
/// The FMI 2.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi2SetContinuousStates(
    c: fmi2Component,
    x: *const fmi2Real,
    nx: usize,
) -> fmi2Status {
    const F: &str = "fmi2SetContinuousStates";
    with_instance(c, F, |i| {
        // SAFETY: the FMI contract: x holds nx values.
        let Some(x) = (unsafe { slice(x, nx) }) else {
            return null_argument(i, F, "x");
        };
        i.set_continuous_states(x)
    })
}

/// `fmi2GetDerivatives` of FMI 2.0.
///
/// # Safety
/// The FMI 2.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetDerivatives(
    c: fmi2Component,
    derivatives: *mut fmi2Real,
    nx: usize,
) -> fmi2Status {
    const F: &str = "fmi2GetDerivatives";
    with_instance(c, F, |i| {
        // SAFETY: the FMI contract: derivatives holds nx values.
        let Some(dx) = (unsafe { slice_mut(derivatives, nx) }) else {
            return null_argument(i, F, "derivatives");
        };
        i.get_derivatives(dx)
    })
}

/// `fmi2GetEventIndicators` of FMI 2.0.
///
/// # Safety
/// The FMI 2.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetEventIndicators(
    c: fmi2Component,
    eventIndicators: *mut fmi2Real,
    ni: usize,
) -> fmi2Status {
    const F: &str = "fmi2GetEventIndicators";
    with_instance(c, F, |i| {
        // SAFETY: the FMI contract: eventIndicators holds ni values.
        let Some(indicators) = (unsafe { slice_mut(eventIndicators, ni) }) else {
            return null_argument(i, F, "eventIndicators");
        };
        i.get_event_indicators(indicators)
    })
}

/// `fmi2GetContinuousStates` of FMI 2.0.
///
/// # Safety
/// The FMI 2.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetContinuousStates(
    c: fmi2Component,
    x: *mut fmi2Real,
    nx: usize,
) -> fmi2Status {
    const F: &str = "fmi2GetContinuousStates";
    with_instance(c, F, |i| {
        // SAFETY: the FMI contract: x holds nx values.
        let Some(x) = (unsafe { slice_mut(x, nx) }) else {
            return null_argument(i, F, "x");
        };
        i.get_continuous_states(x)
    })
}

/// `fmi2GetNominalsOfContinuousStates` of FMI 2.0.
///
/// # Safety
/// The FMI 2.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetNominalsOfContinuousStates(
    c: fmi2Component,
    x_nominal: *mut fmi2Real,
    nx: usize,
) -> fmi2Status {
    const F: &str = "fmi2GetNominalsOfContinuousStates";
    with_instance(c, F, |i| {
        // SAFETY: the FMI contract: x_nominal holds nx values.
        let Some(nominals) = (unsafe { slice_mut(x_nominal, nx) }) else {
            return null_argument(i, F, "x_nominal");
        };
        i.get_nominals(nominals)
    })
}

/// TEST-ONLY (cargo feature `panic-probe`, never in an exported FMU): panics inside the guard
/// every FMI function runs in, so that a test can show the panic is caught and answered with
/// `fmi2Error` and a log message on every platform (tests/python/test_win64.py, under wine).
///
/// # Safety
/// The FMI 2.0 contract (see the [module documentation](self)).
#[cfg(feature = "panic-probe")]
#[no_mangle]
pub unsafe extern "C" fn pendulumTestPanic(c: fmi2Component) -> fmi2Status {
    // SAFETY: the FMI contract (module documentation): `c` is NULL or a live instance.
    unsafe { with_instance(c, "pendulumTestPanic", |_| panic!("pendulumTestPanic")) }
}
