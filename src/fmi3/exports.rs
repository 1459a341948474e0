//! Every function of `fmi3Functions.h` (FMI 3.0), exported beside FMI 2.0's from the same
//! binary. Each is thin: catch panics, check the pointers and lengths, find the instance, call
//! the shared [`Instance`]. What this FMU does not have (clocks, Scheduled Execution,
//! Configuration Mode, intermediate update, output derivatives, variable types no model has)
//! answers `fmi3Error` with a logged reason naming the function.
//!
//! # Safety
//!
//! Every function that takes a pointer is `unsafe`: it relies on the caller keeping the FMI 3.0
//! contract (FMI 3.0, 2.2 and 2.3), which is this module's one safety statement:
//! - an `fmi3Instance` is NULL or a value returned by `fmi3InstantiateModelExchange` or
//!   `fmi3InstantiateCoSimulation` and not yet passed to `fmi3FreeInstance`, and no two calls
//!   use one instance at the same time;
//! - an array argument is NULL or points to as many valid elements as its length argument says
//!   (`nValueReferences`, `nValues`, `nContinuousStates`, `nSeed`, `size`, ...), writable where
//!   the function writes to it, for the call;
//! - a string is NULL or NUL-terminated and lives for the call;
//! - an `fmi3FMUState` is NULL or a state this FMU returned and not yet freed; an out-pointer
//!   (`fmi3FMUState*`, `size_t*`, `fmi3Boolean*`, `fmi3Float64*`) is NULL or points to one
//!   writable value.
//!
//! Within that contract the functions check what can be checked (NULL, lengths, handles against
//! the live registries, the magic of an instance, the standard it was created by) and refuse the
//! rest with a status and a message.
#![allow(non_snake_case)]

use super::types::*;
use crate::fmi::ffi::{
    guarded, install_panic_hook, instance, null_argument, slice, slice_mut, string,
};
use crate::fmi::instance::{allowed, Count, Instance, Interface};
use crate::fmi::logger::Logger;
use crate::fmi::{ModelFactory, Standard, VariableKind};
use crate::text::Number;
use std::os::raw::c_char;
use std::ptr;

/// Calls `body` on the FMI 3.0 instance behind `instance` with panics caught.
///
/// # Safety
/// `c` must be NULL or a live instance of ours (the FMI contract).
unsafe fn with_instance(
    c: fmi3Instance,
    function: &str,
    body: impl FnOnce(&mut Instance) -> fmi3Status,
) -> fmi3Status {
    // SAFETY: passed on from this function's contract.
    unsafe { crate::fmi::ffi::with_instance(Standard::Fmi3, c, function, body) }
}

fn flag(b: bool) -> fmi3Boolean {
    if b {
        fmi3True
    } else {
        fmi3False
    }
}

/// Refuses `nValues` other than `nValueReferences`: every variable of this FMU is a scalar.
#[inline]
fn check_n_values(i: &mut Instance, f: &str, n_refs: usize, n_values: usize) -> Option<fmi3Status> {
    (n_refs != n_values).then(|| n_values_refused(i, f, n_refs, n_values))
}

#[cold]
#[inline(never)]
fn n_values_refused(i: &mut Instance, f: &str, n_refs: usize, n_values: usize) -> fmi3Status {
    i.fail(
        f,
        &format!("nValues = {n_values}, but nValueReferences = {n_refs}: every variable of this FMU is a scalar (no arrays)"),
    )
}

#[no_mangle]
pub extern "C" fn fmi3GetVersion() -> *const c_char {
    c"3.0".as_ptr()
}

/// `fmi3SetDebugLogging` of FMI 3.0.
///
/// # Safety
/// The FMI 3.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi3SetDebugLogging(
    instance: fmi3Instance,
    loggingOn: fmi3Boolean,
    nCategories: usize,
    categories: *const fmi3String,
) -> fmi3Status {
    const F: &str = "fmi3SetDebugLogging";
    with_instance(instance, F, |i| {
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
        i.set_debug_logging(loggingOn != fmi3False, &names)
    })
}

/// The model whose instantiationToken (the FMI 2.0 GUID, contract item 1) is `token`, or why not.
fn model_of(token: Option<&str>) -> Result<&'static ModelFactory, String> {
    let Some(token) = token else {
        return Err("instantiationToken is NULL".into());
    };
    crate::registered_models()
        .iter()
        .find(|f| f.info.guid == token)
        .ok_or_else(|| {
            let known: Vec<String> = crate::registered_models()
                .iter()
                .map(|f| format!("{} {}", f.info.model_identifier, f.info.guid))
                .collect();
            format!(
                "instantiationToken {token} matches none of this binary's models ({}): the modelDescription.xml and the binary do not belong together",
                known.join(", ")
            )
        })
}

/// What both instantiate functions share: the checks of the name and token, the logger, the
/// instance. `refusal` adds the interface's own reasons to refuse.
///
/// # Safety
/// The FMI 3.0 contract: the strings are NULL or NUL-terminated.
#[allow(clippy::too_many_arguments)] // the instantiate functions' own arguments, passed on
unsafe fn instantiate(
    function: &str,
    instanceName: fmi3String,
    instantiationToken: fmi3String,
    loggingOn: fmi3Boolean,
    environment: fmi3InstanceEnvironment,
    logMessage: fmi3LogMessageCallback,
    interface: Interface,
    refusal: impl FnOnce(&ModelFactory) -> Option<String>,
) -> fmi3Instance {
    install_panic_hook();
    guarded(|| {
        let refuse = |message: &str| {
            Logger::message(logMessage, environment, &["logStatusError"], false)
                .log(fmi3Error, &format!("{function}: {message}"));
            ptr::null_mut()
        };
        // SAFETY: the FMI contract: strings are NULL or NUL-terminated.
        let name = unsafe { string(instanceName) }
            .map(|s| s.into_owned())
            .unwrap_or_default();
        if name.is_empty() {
            return refuse("instanceName must be a non-empty string");
        }
        // SAFETY: as above.
        let token = unsafe { string(instantiationToken) };
        let factory = match model_of(token.as_deref()) {
            Ok(factory) => factory,
            Err(why) => return refuse(&why),
        };
        if let Some(why) = refusal(factory) {
            return refuse(&why);
        }
        let logger = Logger::message(
            logMessage,
            environment,
            factory.info.log_categories,
            loggingOn != fmi3False,
        );
        let instance = Box::new(Instance::of_standard(
            Standard::Fmi3,
            factory.create,
            logger,
            interface,
        ));
        instance.trace(|| {
            format!(
                "{function}: {} ({})",
                factory.info.model_identifier, factory.info.guid
            )
        });
        Box::into_raw(instance) as fmi3Instance
    })
    .unwrap_or(ptr::null_mut())
}

/// `fmi3InstantiateModelExchange` of FMI 3.0.
///
/// # Safety
/// The FMI 3.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateModelExchange(
    instanceName: fmi3String,
    instantiationToken: fmi3String,
    _resourcePath: fmi3String,
    _visible: fmi3Boolean,
    loggingOn: fmi3Boolean,
    instanceEnvironment: fmi3InstanceEnvironment,
    logMessage: fmi3LogMessageCallback,
) -> fmi3Instance {
    const F: &str = "fmi3InstantiateModelExchange";
    // SAFETY: the FMI contract, passed on.
    unsafe {
        instantiate(
            F,
            instanceName,
            instantiationToken,
            loggingOn,
            instanceEnvironment,
            logMessage,
            Interface::ModelExchange,
            |factory| {
                (!factory.info.model_exchange).then(|| {
                    format!(
                        "{} has no Model Exchange interface",
                        factory.info.model_identifier
                    )
                })
            },
        )
    }
}

/// `fmi3InstantiateCoSimulation` of FMI 3.0. Events are handled inside fmi3DoStep
/// (`hasEventMode = false`), so `eventModeUsed = true` is refused; so are required intermediate
/// variables (`providesIntermediateUpdate = false`). `earlyReturnAllowed` decides whether a step
/// that ends early says so (see [`Instance::do_step_fmi3`]).
///
/// # Safety
/// The FMI 3.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateCoSimulation(
    instanceName: fmi3String,
    instantiationToken: fmi3String,
    _resourcePath: fmi3String,
    _visible: fmi3Boolean,
    loggingOn: fmi3Boolean,
    eventModeUsed: fmi3Boolean,
    earlyReturnAllowed: fmi3Boolean,
    _requiredIntermediateVariables: *const fmi3ValueReference,
    nRequiredIntermediateVariables: usize,
    instanceEnvironment: fmi3InstanceEnvironment,
    logMessage: fmi3LogMessageCallback,
    _intermediateUpdate: fmi3IntermediateUpdateCallback,
) -> fmi3Instance {
    const F: &str = "fmi3InstantiateCoSimulation";
    // SAFETY: the FMI contract, passed on.
    let c = unsafe {
        instantiate(
            F,
            instanceName,
            instantiationToken,
            loggingOn,
            instanceEnvironment,
            logMessage,
            Interface::CoSimulation,
            |factory| {
                if eventModeUsed != fmi3False {
                    return Some(format!("eventModeUsed = true, but {} has no Event Mode in Co-Simulation (hasEventMode = false): it handles its events inside fmi3DoStep", factory.info.model_identifier));
                }
                (nRequiredIntermediateVariables > 0).then(|| format!("nRequiredIntermediateVariables = {nRequiredIntermediateVariables}, but {} provides no intermediate update (providesIntermediateUpdate = false)", factory.info.model_identifier))
            },
        )
    };
    // SAFETY: NULL or the instance just created.
    if let Some(i) = unsafe { instance(c) } {
        i.set_early_return_allowed(earlyReturnAllowed != fmi3False);
    }
    c
}

/// `fmi3InstantiateScheduledExecution` of FMI 3.0: not provided (the model has no clocks and no
/// model partitions), refused with NULL and a logged reason.
///
/// # Safety
/// The FMI 3.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateScheduledExecution(
    _instanceName: fmi3String,
    _instantiationToken: fmi3String,
    _resourcePath: fmi3String,
    _visible: fmi3Boolean,
    _loggingOn: fmi3Boolean,
    instanceEnvironment: fmi3InstanceEnvironment,
    logMessage: fmi3LogMessageCallback,
    _clockUpdate: fmi3ClockUpdateCallback,
    _lockPreemption: fmi3LockPreemptionCallback,
    _unlockPreemption: fmi3UnlockPreemptionCallback,
) -> fmi3Instance {
    install_panic_hook();
    let _ = guarded(|| {
        Logger::message(logMessage, instanceEnvironment, &["logStatusError"], false).log(
            fmi3Error,
            "fmi3InstantiateScheduledExecution: this FMU does not provide Scheduled Execution (no clocks, no model partitions)",
        )
    });
    ptr::null_mut()
}

/// `fmi3FreeInstance` of FMI 3.0.
///
/// # Safety
/// The FMI 3.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi3FreeInstance(instance: fmi3Instance) {
    // SAFETY: the FMI contract: NULL or a live instance of ours, freed once.
    unsafe { crate::fmi::ffi::free_instance(instance) }
}

/// `fmi3EnterInitializationMode` of FMI 3.0, with the experiment's times.
///
/// # Safety
/// The FMI 3.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi3EnterInitializationMode(
    instance: fmi3Instance,
    _toleranceDefined: fmi3Boolean,
    _tolerance: fmi3Float64,
    startTime: fmi3Float64,
    stopTimeDefined: fmi3Boolean,
    stopTime: fmi3Float64,
) -> fmi3Status {
    with_instance(instance, "fmi3EnterInitializationMode", |i| {
        i.trace(|| format!("fmi3EnterInitializationMode(startTime = {}, stopTimeDefined = {stopTimeDefined}, stopTime = {})", Number(startTime), Number(stopTime)));
        // The tolerance is ignored: this FMU integrates with a fixed step.
        i.enter_initialization_mode_at(
            startTime,
            (stopTimeDefined != fmi3False).then_some(stopTime),
        )
    })
}

/// The functions of one instance argument and no other: `$name => $method`.
macro_rules! instance_only {
    ($($name:ident => $method:ident;)*) => {$(
        #[doc = concat!("`", stringify!($name), "` of FMI 3.0.")]
        ///
        /// # Safety
        /// The FMI 3.0 contract (see the [module documentation](self)).
        #[no_mangle]
        pub unsafe extern "C" fn $name(instance: fmi3Instance) -> fmi3Status {
            // SAFETY: the FMI contract (module documentation): NULL or a live instance.
            unsafe { with_instance(instance, stringify!($name), |i| i.$method()) }
        }
    )*};
}

instance_only! {
    fmi3ExitInitializationMode => exit_initialization_mode;
    fmi3EnterEventMode => enter_event_mode;
    fmi3Terminate => terminate;
    fmi3Reset => reset;
    fmi3EnterContinuousTimeMode => enter_continuous_time_mode;
}

/// `fmi3GetFloat64` of FMI 3.0.
///
/// # Safety
/// The FMI 3.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi3GetFloat64(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3Float64,
    nValues: usize,
) -> fmi3Status {
    const F: &str = "fmi3GetFloat64";
    with_instance(instance, F, |i| {
        // SAFETY: the FMI contract: the arrays hold nValueReferences and nValues elements.
        let (Some(vrs), Some(out)) = (
            unsafe { slice(valueReferences, nValueReferences) },
            unsafe { slice_mut(values, nValues) },
        ) else {
            return null_argument(i, F, "valueReferences or values");
        };
        if let Some(refused) = check_n_values(i, F, vrs.len(), out.len()) {
            return refused;
        }
        let status = i.get_real(vrs, out);
        i.trace(|| {
            format!(
                "{F}: {}",
                i.assignments(vrs, out.iter().map(|x| Number(*x)))
            )
        });
        status
    })
}

/// `fmi3SetFloat64` of FMI 3.0.
///
/// # Safety
/// The FMI 3.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi3SetFloat64(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3Float64,
    nValues: usize,
) -> fmi3Status {
    const F: &str = "fmi3SetFloat64";
    with_instance(instance, F, |i| {
        // SAFETY: the FMI contract: the arrays hold nValueReferences and nValues elements.
        let (Some(vrs), Some(input)) = (
            unsafe { slice(valueReferences, nValueReferences) },
            unsafe { slice(values, nValues) },
        ) else {
            return null_argument(i, F, "valueReferences or values");
        };
        if let Some(refused) = check_n_values(i, F, vrs.len(), input.len()) {
            return refused;
        }
        i.trace(|| {
            format!(
                "{F}: {}",
                i.assignments(vrs, input.iter().map(|x| Number(*x)))
            )
        });
        i.set_real(vrs, input)
    })
}

/// `fmi3GetInt32` of FMI 3.0 (FMI 2.0's Integer variables).
///
/// # Safety
/// The FMI 3.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi3GetInt32(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3Int32,
    nValues: usize,
) -> fmi3Status {
    const F: &str = "fmi3GetInt32";
    with_instance(instance, F, |i| {
        // SAFETY: the FMI contract: the arrays hold nValueReferences and nValues elements.
        let (Some(vrs), Some(out)) = (
            unsafe { slice(valueReferences, nValueReferences) },
            unsafe { slice_mut(values, nValues) },
        ) else {
            return null_argument(i, F, "valueReferences or values");
        };
        if let Some(refused) = check_n_values(i, F, vrs.len(), out.len()) {
            return refused;
        }
        let status = i.get_discrete(F, VariableKind::Integer, vrs, out);
        i.trace(|| format!("{F}: {}", i.assignments(vrs, out.iter())));
        status
    })
}

/// `fmi3SetInt32` of FMI 3.0.
///
/// # Safety
/// The FMI 3.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi3SetInt32(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3Int32,
    nValues: usize,
) -> fmi3Status {
    const F: &str = "fmi3SetInt32";
    with_instance(instance, F, |i| {
        // SAFETY: the FMI contract: the arrays hold nValueReferences and nValues elements.
        let (Some(vrs), Some(input)) = (
            unsafe { slice(valueReferences, nValueReferences) },
            unsafe { slice(values, nValues) },
        ) else {
            return null_argument(i, F, "valueReferences or values");
        };
        if let Some(refused) = check_n_values(i, F, vrs.len(), input.len()) {
            return refused;
        }
        i.trace(|| format!("{F}: {}", i.assignments(vrs, input)));
        i.set_discrete(F, VariableKind::Integer, vrs, input)
    })
}

/// `fmi3GetBoolean` of FMI 3.0 (one byte per value).
///
/// # Safety
/// The FMI 3.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi3GetBoolean(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3Boolean,
    nValues: usize,
) -> fmi3Status {
    const F: &str = "fmi3GetBoolean";
    with_instance(instance, F, |i| {
        // SAFETY: the FMI contract: the arrays hold nValueReferences and nValues elements.
        let (Some(vrs), Some(out)) = (
            unsafe { slice(valueReferences, nValueReferences) },
            unsafe { slice_mut(values, nValues) },
        ) else {
            return null_argument(i, F, "valueReferences or values");
        };
        if let Some(refused) = check_n_values(i, F, vrs.len(), out.len()) {
            return refused;
        }
        let mut ints = vec![0; vrs.len()];
        let status = i.get_discrete(F, VariableKind::Boolean, vrs, &mut ints);
        if status <= fmi3Warning {
            for (o, v) in out.iter_mut().zip(&ints) {
                *o = flag(*v != 0);
            }
        }
        i.trace(|| format!("{F}: {}", i.assignments(vrs, ints.iter())));
        status
    })
}

/// `fmi3SetBoolean` of FMI 3.0 (any non-zero byte is true).
///
/// # Safety
/// The FMI 3.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi3SetBoolean(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3Boolean,
    nValues: usize,
) -> fmi3Status {
    const F: &str = "fmi3SetBoolean";
    with_instance(instance, F, |i| {
        // SAFETY: the FMI contract: the arrays hold nValueReferences and nValues elements.
        let (Some(vrs), Some(input)) = (
            unsafe { slice(valueReferences, nValueReferences) },
            unsafe { slice(values, nValues) },
        ) else {
            return null_argument(i, F, "valueReferences or values");
        };
        if let Some(refused) = check_n_values(i, F, vrs.len(), input.len()) {
            return refused;
        }
        let ints: Vec<i32> = input.iter().map(|b| i32::from(*b != 0)).collect();
        i.trace(|| format!("{F}: {}", i.assignments(vrs, ints.iter())));
        i.set_discrete(F, VariableKind::Boolean, vrs, &ints)
    })
}

/// `fmi3GetString` of FMI 3.0: the pointers live until the next call on this instance.
///
/// # Safety
/// The FMI 3.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi3GetString(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3String,
    nValues: usize,
) -> fmi3Status {
    const F: &str = "fmi3GetString";
    with_instance(instance, F, |i| {
        // SAFETY: the FMI contract: the arrays hold nValueReferences and nValues elements.
        let (Some(vrs), Some(out)) = (
            unsafe { slice(valueReferences, nValueReferences) },
            unsafe { slice_mut(values, nValues) },
        ) else {
            return null_argument(i, F, "valueReferences or values");
        };
        if let Some(refused) = check_n_values(i, F, vrs.len(), out.len()) {
            return refused;
        }
        i.get_string(vrs, out)
    })
}

/// `fmi3SetString` of FMI 3.0.
///
/// # Safety
/// The FMI 3.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi3SetString(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3String,
    nValues: usize,
) -> fmi3Status {
    const F: &str = "fmi3SetString";
    with_instance(instance, F, |i| {
        // SAFETY: the FMI contract: the arrays hold nValueReferences and nValues elements.
        let (Some(vrs), Some(pointers)) = (
            unsafe { slice(valueReferences, nValueReferences) },
            unsafe { slice(values, nValues) },
        ) else {
            return null_argument(i, F, "valueReferences or values");
        };
        if let Some(refused) = check_n_values(i, F, vrs.len(), pointers.len()) {
            return refused;
        }
        if !i.info().has_kind(VariableKind::String) {
            return i.set_string(vrs, &[]); // refused by reference, the strings unread
        }
        let mut texts = Vec::with_capacity(pointers.len());
        for &p in pointers {
            // SAFETY: the FMI contract: each value is NULL or NUL-terminated.
            match unsafe { string(p) } {
                Some(text) => texts.push(text.into_owned()),
                None => return null_argument(i, F, "a value"),
            }
        }
        i.set_string(vrs, &texts)
    })
}

/// The getters and setters of the types no model of this FMU has: zero references are fine, any
/// reference is unknown (as FMI 2.0's access to a type a model lacks).
macro_rules! absent_type {
    ($($name:ident($ty:ty, $type_name:literal, $allowed:ident);)*) => {$(
        #[doc = concat!("`", stringify!($name), "` of FMI 3.0: no model of this FMU has ", $type_name, " variables.")]
        ///
        /// # Safety
        /// The FMI 3.0 contract (see the [module documentation](self)).
        #[no_mangle]
        pub unsafe extern "C" fn $name(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            _values: $ty,
            nValues: usize,
        ) -> fmi3Status {
            const F: &str = stringify!($name);
            with_instance(instance, F, |i| {
                // SAFETY: the FMI contract: valueReferences holds nValueReferences elements.
                let Some(vrs) = (unsafe { slice(valueReferences, nValueReferences) }) else {
                    return null_argument(i, F, "valueReferences");
                };
                if let Some(refused) = check_n_values(i, F, vrs.len(), nValues) {
                    return refused;
                }
                i.access_absent_type(F, allowed::$allowed, $type_name, vrs)
            })
        }
    )*};
}

absent_type! {
    fmi3GetFloat32(*mut fmi3Float32, "Float32", GET_FMI3);
    fmi3GetInt8(*mut fmi3Int8, "Int8", GET_FMI3);
    fmi3GetUInt8(*mut fmi3UInt8, "UInt8", GET_FMI3);
    fmi3GetInt16(*mut fmi3Int16, "Int16", GET_FMI3);
    fmi3GetUInt16(*mut fmi3UInt16, "UInt16", GET_FMI3);
    fmi3GetUInt32(*mut fmi3UInt32, "UInt32", GET_FMI3);
    fmi3GetInt64(*mut fmi3Int64, "Int64", GET_FMI3);
    fmi3GetUInt64(*mut fmi3UInt64, "UInt64", GET_FMI3);
    fmi3SetFloat32(*const fmi3Float32, "Float32", SET);
    fmi3SetInt8(*const fmi3Int8, "Int8", SET);
    fmi3SetUInt8(*const fmi3UInt8, "UInt8", SET);
    fmi3SetInt16(*const fmi3Int16, "Int16", SET);
    fmi3SetUInt16(*const fmi3UInt16, "UInt16", SET);
    fmi3SetUInt32(*const fmi3UInt32, "UInt32", SET);
    fmi3SetInt64(*const fmi3Int64, "Int64", SET);
    fmi3SetUInt64(*const fmi3UInt64, "UInt64", SET);
}

/// `fmi3GetBinary` of FMI 3.0: no model of this FMU has Binary variables.
///
/// # Safety
/// The FMI 3.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi3GetBinary(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    _valueSizes: *mut usize,
    _values: *mut fmi3Binary,
    nValues: usize,
) -> fmi3Status {
    // SAFETY: the FMI contract, passed on.
    unsafe {
        binary(
            "fmi3GetBinary",
            allowed::GET_FMI3,
            instance,
            valueReferences,
            nValueReferences,
            nValues,
        )
    }
}

/// `fmi3SetBinary` of FMI 3.0: no model of this FMU has Binary variables.
///
/// # Safety
/// The FMI 3.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi3SetBinary(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    _valueSizes: *const usize,
    _values: *const fmi3Binary,
    nValues: usize,
) -> fmi3Status {
    // SAFETY: the FMI contract, passed on.
    unsafe {
        binary(
            "fmi3SetBinary",
            allowed::SET,
            instance,
            valueReferences,
            nValueReferences,
            nValues,
        )
    }
}

/// # Safety
/// The FMI 3.0 contract: `valueReferences` holds `nValueReferences` elements.
unsafe fn binary(
    f: &str,
    mask: u8,
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    nValues: usize,
) -> fmi3Status {
    with_instance(instance, f, |i| {
        // SAFETY: the FMI contract: valueReferences holds nValueReferences elements.
        let Some(vrs) = (unsafe { slice(valueReferences, nValueReferences) }) else {
            return null_argument(i, f, "valueReferences");
        };
        if let Some(refused) = check_n_values(i, f, vrs.len(), nValues) {
            return refused;
        }
        i.access_absent_type(f, mask, "Binary", vrs)
    })
}

/// The functions of capabilities this FMU does not have: `fmi3Error` and the reason, logged.
macro_rules! refused {
    ($($name:ident($($arg:ident: $ty:ty),*) => $why:literal;)*) => {$(
        #[doc = concat!("`", stringify!($name), "` of FMI 3.0: refused, ", $why, ".")]
        ///
        /// # Safety
        /// The FMI 3.0 contract (see the [module documentation](self)).
        #[no_mangle]
        pub unsafe extern "C" fn $name(instance: fmi3Instance, $($arg: $ty),*) -> fmi3Status {
            $(let _ = $arg;)*
            const F: &str = stringify!($name);
            // SAFETY: the FMI contract (module documentation): NULL or a live instance.
            unsafe { with_instance(instance, F, |i| i.unsupported(F, allowed::ANY, $why)) }
        }
    )*};
}

refused! {
    fmi3GetClock(_vr: *const fmi3ValueReference, _n: usize, _values: *mut fmi3Clock) => "this FMU has no clocks";
    fmi3SetClock(_vr: *const fmi3ValueReference, _n: usize, _values: *const fmi3Clock) => "this FMU has no clocks";
    fmi3GetIntervalDecimal(_vr: *const fmi3ValueReference, _n: usize, _intervals: *mut fmi3Float64, _qualifiers: *mut fmi3IntervalQualifier) => "this FMU has no clocks";
    fmi3GetIntervalFraction(_vr: *const fmi3ValueReference, _n: usize, _counters: *mut fmi3UInt64, _resolutions: *mut fmi3UInt64, _qualifiers: *mut fmi3IntervalQualifier) => "this FMU has no clocks";
    fmi3GetShiftDecimal(_vr: *const fmi3ValueReference, _n: usize, _shifts: *mut fmi3Float64) => "this FMU has no clocks";
    fmi3GetShiftFraction(_vr: *const fmi3ValueReference, _n: usize, _counters: *mut fmi3UInt64, _resolutions: *mut fmi3UInt64) => "this FMU has no clocks";
    fmi3SetIntervalDecimal(_vr: *const fmi3ValueReference, _n: usize, _intervals: *const fmi3Float64) => "this FMU has no clocks";
    fmi3SetIntervalFraction(_vr: *const fmi3ValueReference, _n: usize, _counters: *const fmi3UInt64, _resolutions: *const fmi3UInt64) => "this FMU has no clocks";
    fmi3SetShiftDecimal(_vr: *const fmi3ValueReference, _n: usize, _shifts: *const fmi3Float64) => "this FMU has no clocks";
    fmi3SetShiftFraction(_vr: *const fmi3ValueReference, _n: usize, _counters: *const fmi3UInt64, _resolutions: *const fmi3UInt64) => "this FMU has no clocks";
    fmi3ActivateModelPartition(_clockReference: fmi3ValueReference, _activationTime: fmi3Float64) => "this FMU does not provide Scheduled Execution (no clocks, no model partitions)";
    fmi3EnterConfigurationMode() => "this FMU has no structural parameters (no Configuration Mode)";
    fmi3ExitConfigurationMode() => "this FMU has no structural parameters (no Configuration Mode)";
    fmi3GetNumberOfVariableDependencies(_valueReference: fmi3ValueReference, _nDependencies: *mut usize) => "this FMU does not provide per-element dependencies (providesPerElementDependencies = false): the dependencies are in its modelDescription.xml";
    fmi3GetVariableDependencies(_dependent: fmi3ValueReference, _elementIndicesOfDependent: *mut usize, _independents: *mut fmi3ValueReference, _elementIndicesOfIndependents: *mut usize, _dependencyKinds: *mut fmi3DependencyKind, _nDependencies: usize) => "this FMU does not provide per-element dependencies (providesPerElementDependencies = false): the dependencies are in its modelDescription.xml";
    fmi3EvaluateDiscreteStates() => "this FMU does not provide it (providesEvaluateDiscreteStates = false): fmi3UpdateDiscreteStates updates the discrete states";
    fmi3EnterStepMode() => "this FMU has no Event Mode in Co-Simulation (hasEventMode = false; eventModeUsed is refused at instantiation): fmi3ExitInitializationMode enters Step Mode";
    fmi3GetOutputDerivatives(_vr: *const fmi3ValueReference, _n: usize, _orders: *const fmi3Int32, _values: *mut fmi3Float64, _nValues: usize) => "output derivatives are not provided (maxOutputDerivativeOrder = 0)";
}

/// The FMU-state functions, each passing its arguments on to the core's function of the same
/// job, which FMI 2.0's call too: `$name($arguments) => $helper` ([`crate::fmi::ffi`]).
macro_rules! fmu_state {
    ($($name:ident($($arg:ident: $ty:ty),*) => $helper:ident;)*) => {$(
        #[doc = concat!("`", stringify!($name), "` of FMI 3.0 ([`crate::fmi::ffi::", stringify!($helper), "`]).")]
        ///
        /// # Safety
        /// The FMI 3.0 contract (see the [module documentation](self)).
        #[no_mangle]
        pub unsafe extern "C" fn $name($($arg: $ty),*) -> fmi3Status {
            // SAFETY: the helper's contract (a live instance of ours or NULL, pointers NULL or
            // valid for what their lengths say) is part of the FMI 3.0 contract.
            unsafe { crate::fmi::ffi::$helper(Standard::Fmi3, $($arg),*) }
        }
    )*};
}

fmu_state! {
    fmi3GetFMUState(instance: fmi3Instance, FMUState: *mut fmi3FMUState) => get_fmu_state;
    fmi3SetFMUState(instance: fmi3Instance, FMUState: fmi3FMUState) => set_fmu_state;
    fmi3FreeFMUState(instance: fmi3Instance, FMUState: *mut fmi3FMUState) => free_fmu_state;
    fmi3SerializedFMUStateSize(instance: fmi3Instance, FMUState: fmi3FMUState, size: *mut usize) => serialized_fmu_state_size;
    fmi3SerializeFMUState(instance: fmi3Instance, FMUState: fmi3FMUState, serializedState: *mut fmi3Byte, size: usize) => serialize_fmu_state;
    fmi3DeserializeFMUState(instance: fmi3Instance, serializedState: *const fmi3Byte, size: usize, FMUState: *mut fmi3FMUState) => deserialize_fmu_state;
}

/// TEST-ONLY (cargo feature `panic-probe`, never in an exported FMU): panics inside the guard
/// every FMI 3.0 function runs in, so that a test can show the panic is caught and answered with
/// `fmi3Error` and a log message on every platform (tests/python/test_win64.py, under wine), as
/// FMI 2.0's `pendulumTestPanic` shows for the FMI 2.0 guard.
///
/// # Safety
/// The FMI 3.0 contract (see the [module documentation](self)).
#[cfg(feature = "panic-probe")]
#[no_mangle]
pub unsafe extern "C" fn pendulumTestPanic3(instance: fmi3Instance) -> fmi3Status {
    // SAFETY: the FMI contract (module documentation): `instance` is NULL or a live instance.
    unsafe {
        with_instance(instance, "pendulumTestPanic3", |_| {
            panic!("pendulumTestPanic3")
        })
    }
}

/// The arrays of fmi3GetDirectionalDerivative and fmi3GetAdjointDerivative: `seed` holds
/// `n_seed` values, `sensitivity` `n_sensitivity`, which must be the lengths `expected`.
///
/// # Safety
/// The FMI 3.0 contract: each array holds as many elements as its length says.
#[allow(clippy::too_many_arguments)]
unsafe fn derivative(
    instance: fmi3Instance,
    f: &str,
    (unknowns, nUnknowns): (*const fmi3ValueReference, usize),
    (knowns, nKnowns): (*const fmi3ValueReference, usize),
    (seed, nSeed): (*const fmi3Float64, usize),
    (sensitivity, nSensitivity): (*mut fmi3Float64, usize),
    adjoint: bool,
) -> fmi3Status {
    with_instance(instance, f, |i| {
        let (want_seed, want_sensitivity, what) = if adjoint {
            (nUnknowns, nKnowns, ("nUnknowns", "nKnowns"))
        } else {
            (nKnowns, nUnknowns, ("nKnowns", "nUnknowns"))
        };
        if nSeed != want_seed || nSensitivity != want_sensitivity {
            return i.fail(f, &format!("nSeed = {nSeed} and nSensitivity = {nSensitivity} must be {} = {want_seed} and {} = {want_sensitivity}", what.0, what.1));
        }
        // SAFETY: the FMI contract: the arrays hold the elements their lengths say.
        let arrays = unsafe {
            (
                slice(unknowns, nUnknowns),
                slice(knowns, nKnowns),
                slice(seed, nSeed),
                slice_mut(sensitivity, nSensitivity),
            )
        };
        let (Some(unknowns), Some(knowns), Some(seed), Some(sensitivity)) = arrays else {
            return null_argument(i, f, "unknowns, knowns, seed or sensitivity");
        };
        if adjoint {
            i.adjoint_derivative(unknowns, knowns, seed, sensitivity)
        } else {
            i.directional_derivative(unknowns, knowns, seed, sensitivity)
        }
    })
}

/// `fmi3GetDirectionalDerivative` of FMI 3.0: `sensitivity = J seed`.
///
/// # Safety
/// The FMI 3.0 contract (see the [module documentation](self)).
#[no_mangle]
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
    // SAFETY: the FMI contract, passed on.
    unsafe {
        derivative(
            instance,
            "fmi3GetDirectionalDerivative",
            (unknowns, nUnknowns),
            (knowns, nKnowns),
            (seed, nSeed),
            (sensitivity, nSensitivity),
            false,
        )
    }
}

/// `fmi3GetAdjointDerivative` of FMI 3.0: `sensitivity = J^T seed`, of the same analytic `J`.
///
/// # Safety
/// The FMI 3.0 contract (see the [module documentation](self)).
#[no_mangle]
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
    // SAFETY: the FMI contract, passed on.
    unsafe {
        derivative(
            instance,
            "fmi3GetAdjointDerivative",
            (unknowns, nUnknowns),
            (knowns, nKnowns),
            (seed, nSeed),
            (sensitivity, nSensitivity),
            true,
        )
    }
}

/// Writes `value` through `out` if it is not NULL (the optional out-arguments).
///
/// # Safety
/// `out` is NULL or points to one writable `T`.
unsafe fn put<T>(out: *mut T, value: T) {
    if !out.is_null() {
        // SAFETY: per this function's contract.
        unsafe { *out = value };
    }
}

/// `fmi3UpdateDiscreteStates` of FMI 3.0.
///
/// # Safety
/// The FMI 3.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi3UpdateDiscreteStates(
    instance: fmi3Instance,
    discreteStatesNeedUpdate: *mut fmi3Boolean,
    terminateSimulation: *mut fmi3Boolean,
    nominalsOfContinuousStatesChanged: *mut fmi3Boolean,
    valuesOfContinuousStatesChanged: *mut fmi3Boolean,
    nextEventTimeDefined: *mut fmi3Boolean,
    nextEventTime: *mut fmi3Float64,
) -> fmi3Status {
    const F: &str = "fmi3UpdateDiscreteStates";
    with_instance(instance, F, |i| {
        let outs = [
            discreteStatesNeedUpdate,
            terminateSimulation,
            nominalsOfContinuousStatesChanged,
            valuesOfContinuousStatesChanged,
            nextEventTimeDefined,
        ];
        if outs.iter().any(|p| p.is_null()) || nextEventTime.is_null() {
            return null_argument(i, F, "an output argument");
        }
        let update = match i.new_discrete_states() {
            Ok(update) => update,
            Err(e) => return e,
        };
        // SAFETY: each checked non-NULL; the importer passes pointers to one value each.
        unsafe {
            put(
                discreteStatesNeedUpdate,
                flag(update.new_discrete_states_needed),
            );
            put(terminateSimulation, flag(update.terminate_simulation));
            put(nominalsOfContinuousStatesChanged, fmi3False);
            put(
                valuesOfContinuousStatesChanged,
                flag(update.values_of_continuous_states_changed),
            );
            put(nextEventTimeDefined, flag(update.next_event_time.is_some()));
            put(nextEventTime, update.next_event_time.unwrap_or(0.0));
        }
        fmi3OK
    })
}

/// `fmi3CompletedIntegratorStep` of FMI 3.0: no step events.
///
/// # Safety
/// The FMI 3.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi3CompletedIntegratorStep(
    instance: fmi3Instance,
    _noSetFMUStatePriorToCurrentPoint: fmi3Boolean,
    enterEventMode: *mut fmi3Boolean,
    terminateSimulation: *mut fmi3Boolean,
) -> fmi3Status {
    const F: &str = "fmi3CompletedIntegratorStep";
    with_instance(instance, F, |i| {
        if enterEventMode.is_null() || terminateSimulation.is_null() {
            return null_argument(i, F, "enterEventMode or terminateSimulation");
        }
        match i.completed_integrator_step() {
            Ok(enter) => {
                // SAFETY: checked non-NULL above.
                unsafe {
                    put(enterEventMode, flag(enter));
                    put(terminateSimulation, fmi3False);
                }
                fmi3OK
            }
            Err(e) => e,
        }
    })
}

/// `fmi3SetTime` of FMI 3.0.
///
/// # Safety
/// The FMI 3.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi3SetTime(instance: fmi3Instance, time: fmi3Float64) -> fmi3Status {
    // SAFETY: the FMI contract (module documentation): NULL or a live instance.
    unsafe { with_instance(instance, "fmi3SetTime", |i| i.set_time(time)) }
}

/// `fmi3SetContinuousStates` of FMI 3.0.
///
/// # Safety
/// The FMI 3.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi3SetContinuousStates(
    instance: fmi3Instance,
    continuousStates: *const fmi3Float64,
    nContinuousStates: usize,
) -> fmi3Status {
    const F: &str = "fmi3SetContinuousStates";
    with_instance(instance, F, |i| {
        // SAFETY: the FMI contract: continuousStates holds nContinuousStates values.
        let Some(x) = (unsafe { slice(continuousStates, nContinuousStates) }) else {
            return null_argument(i, F, "continuousStates");
        };
        i.set_continuous_states(x)
    })
}

/// The Model Exchange functions that fill one array of `n` values: `$name($array) => $method`.
macro_rules! vector_out {
    ($($name:ident($array:ident, $n:ident) => $method:ident;)*) => {$(
        #[doc = concat!("`", stringify!($name), "` of FMI 3.0.")]
        ///
        /// # Safety
        /// The FMI 3.0 contract (see the [module documentation](self)).
        #[no_mangle]
        pub unsafe extern "C" fn $name(instance: fmi3Instance, $array: *mut fmi3Float64, $n: usize) -> fmi3Status {
            const F: &str = stringify!($name);
            with_instance(instance, F, |i| {
                // SAFETY: the FMI contract: the array holds the values its length says.
                let Some(out) = (unsafe { slice_mut($array, $n) }) else {
                    return null_argument(i, F, stringify!($array));
                };
                i.$method(out)
            })
        }
    )*};
}

vector_out! {
    fmi3GetContinuousStateDerivatives(derivatives, nContinuousStates) => get_derivatives;
    fmi3GetEventIndicators(eventIndicators, nEventIndicators) => get_event_indicators;
    fmi3GetContinuousStates(continuousStates, nContinuousStates) => get_continuous_states;
    fmi3GetNominalsOfContinuousStates(nominals, nContinuousStates) => get_nominals;
}

/// The Model Exchange functions that count, as the model description declares:
/// `$name($out) => what they count`.
macro_rules! count_out {
    ($($name:ident($out:ident) => $what:ident;)*) => {$(
        #[doc = concat!("`", stringify!($name), "` of FMI 3.0 (as the model description declares).")]
        ///
        /// # Safety
        /// The FMI 3.0 contract (see the [module documentation](self)).
        #[no_mangle]
        pub unsafe extern "C" fn $name(instance: fmi3Instance, $out: *mut usize) -> fmi3Status {
            const F: &str = stringify!($name);
            with_instance(instance, F, |i| match i.count(F, Count::$what) {
                Ok(n) if !$out.is_null() => {
                    // SAFETY: checked non-NULL; a pointer to one size_t.
                    unsafe { *$out = n };
                    fmi3OK
                }
                Ok(_) => null_argument(i, F, stringify!($out)),
                Err(e) => e,
            })
        }
    )*};
}

count_out! {
    fmi3GetNumberOfEventIndicators(nEventIndicators) => EventIndicators;
    fmi3GetNumberOfContinuousStates(nContinuousStates) => ContinuousStates;
}

/// `fmi3DoStep` of FMI 3.0: see [`Instance::do_step_fmi3`] for what a step that cannot go on
/// answers. `eventHandlingNeeded` is always false (no Event Mode in Co-Simulation).
///
/// # Safety
/// The FMI 3.0 contract (see the [module documentation](self)).
#[no_mangle]
pub unsafe extern "C" fn fmi3DoStep(
    instance: fmi3Instance,
    currentCommunicationPoint: fmi3Float64,
    communicationStepSize: fmi3Float64,
    _noSetFMUStatePriorToCurrentPoint: fmi3Boolean,
    eventHandlingNeeded: *mut fmi3Boolean,
    terminateSimulation: *mut fmi3Boolean,
    earlyReturn: *mut fmi3Boolean,
    lastSuccessfulTime: *mut fmi3Float64,
) -> fmi3Status {
    const F: &str = "fmi3DoStep";
    with_instance(instance, F, |i| {
        if eventHandlingNeeded.is_null()
            || terminateSimulation.is_null()
            || earlyReturn.is_null()
            || lastSuccessfulTime.is_null()
        {
            return null_argument(
                i,
                F,
                "eventHandlingNeeded, terminateSimulation, earlyReturn or lastSuccessfulTime",
            );
        }
        i.trace(|| {
            format!(
                "{F}(currentCommunicationPoint = {}, communicationStepSize = {})",
                Number(currentCommunicationPoint),
                Number(communicationStepSize)
            )
        });
        // The flags are written before the step and rewritten only when it ends the simulation:
        // the common step then stores one value after the call (BENCHMARKS.md, row 2).
        // SAFETY: each checked non-NULL above; pointers to one value each.
        unsafe {
            *eventHandlingNeeded = fmi3False;
            *terminateSimulation = fmi3False;
            *earlyReturn = fmi3False;
        }
        let report = i.do_step_fmi3(currentCommunicationPoint, communicationStepSize);
        // SAFETY: as above.
        unsafe {
            *lastSuccessfulTime = report.last_successful_time;
            if report.terminate_simulation {
                *terminateSimulation = fmi3True;
                *earlyReturn = flag(report.early_return);
            }
        }
        report.status
    })
}
