//! The panic guard of every export, through a real instance of the rlib (the same code as the
//! shared library): a panic inside one of our functions becomes an error status with the panic's
//! message through the importer's logger, never an unwinding across the C boundary, and the
//! instance is terminated after it. The shipped binaries have no call that panics (the fuzzer
//! looks for one), so the body that panics is given here to `with_instance`, the guard itself.

use pendulum_fmu::fmi::ffi::with_instance;
use pendulum_fmu::fmi::Standard;
use pendulum_fmu::fmi3::exports::{fmi3DoStep, fmi3FreeInstance, fmi3InstantiateCoSimulation};
use pendulum_fmu::fmi3::types::{fmi3Error, fmi3False, fmi3Status};
use std::ffi::{c_char, c_void, CStr, CString};
use std::sync::Mutex;

/// The messages one instance logged: its `instanceEnvironment`.
struct Log(Mutex<Vec<(fmi3Status, String)>>);

unsafe extern "C" fn log_message(
    env: *mut c_void,
    status: fmi3Status,
    _category: *const c_char,
    message: *const c_char,
) {
    // SAFETY: the environment is the test's live `Log`; the message is the FMU's NUL-terminated
    // string, alive for the call.
    let (log, message) = unsafe { (&*(env as *const Log), CStr::from_ptr(message)) };
    let record = (status, message.to_string_lossy().into_owned());
    log.0.lock().unwrap().push(record);
}

#[test]
fn a_panic_inside_a_call_is_its_error_status_and_message_and_the_instance_ends() {
    let log = Box::new(Log(Mutex::new(Vec::new())));
    let info = pendulum_fmu::models::find("InvertedPendulumLqr")
        .expect("the shipped model")
        .info;
    let token = CString::new(info.guid).unwrap();
    // SAFETY: valid strings, no intermediate variables, a logger and its live environment.
    let c = unsafe {
        fmi3InstantiateCoSimulation(
            c"guarded".as_ptr(),
            token.as_ptr(),
            std::ptr::null(),
            fmi3False,
            fmi3False,
            fmi3False,
            fmi3False,
            std::ptr::null(),
            0,
            &*log as *const Log as *mut c_void,
            Some(log_message),
            None,
        )
    };
    assert!(!c.is_null(), "fmi3InstantiateCoSimulation failed");
    // SAFETY: `c` is the live instance just created.
    let status = unsafe {
        with_instance(Standard::Fmi3, c, "fmi3Probe", |_| {
            panic!("the answer is not 42")
        })
    };
    assert_eq!(status, fmi3Error);
    let logged = log.0.lock().unwrap().clone();
    assert!(
        logged.iter().any(|(s, m)| *s == fmi3Error
            && m.starts_with("fmi3Probe: internal error (please report): ")
            && m.contains("the answer is not 42")),
        "{logged:?}"
    );
    let (mut event, mut terminate, mut early, mut last) = (fmi3False, fmi3False, fmi3False, 0.0);
    // SAFETY: the live instance and valid out-pointers.
    let after = unsafe {
        fmi3DoStep(
            c,
            0.0,
            0.1,
            fmi3False,
            &mut event,
            &mut terminate,
            &mut early,
            &mut last,
        )
    };
    assert_eq!(after, fmi3Error, "no step after the error (Terminated)");
    // SAFETY: freed once; the logger's environment outlives the instance.
    unsafe { fmi3FreeInstance(c) };
}
