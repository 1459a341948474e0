//! The FMI layer's generic paths, proven through the exported C functions with a test model that
//! is not shipped (`tests/models/BouncingBall.xml`): an event indicator and Event Mode in Model
//! Exchange, Integer and Boolean variables, declared nominals, discrete modes in Co-Simulation,
//! and FMU states holding Integer and Boolean values. References come from the closed-form motion
//! under constant gravity (h0 = 1 m, g = 10 m/s^2, e = 0.5): the first contact at
//! t1 = sqrt(2 h0 / g) = 0.4472 s, then flights of 2 e^k v1 / g.

use super::exports::*;
use super::types::*;
use crate::models::test_models::bouncing_ball::{vr, GUID};
use std::ptr;

fn instantiate(interface: fmi2Type) -> fmi2Component {
    let functions = fmi2CallbackFunctions {
        logger: None,
        allocateMemory: None,
        freeMemory: None,
        stepFinished: None,
        componentEnvironment: ptr::null_mut(),
    };
    let guid = std::ffi::CString::new(GUID).expect("GUID");
    // SAFETY: valid strings and callbacks for the duration of the call.
    let c = unsafe {
        fmi2Instantiate(
            c"ball".as_ptr(),
            interface,
            guid.as_ptr(),
            ptr::null(),
            &functions,
            fmi2False,
            fmi2False,
        )
    };
    assert!(
        !c.is_null(),
        "the test model is served by the library's tests"
    );
    c
}

/// Instantiated, set up at t = 0 and initialized.
fn initialized(interface: fmi2Type) -> fmi2Component {
    let c = instantiate(interface);
    // SAFETY: `c` is a live instance (here and in every call below).
    unsafe {
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), fmi2OK);
        assert_eq!(fmi2EnterInitializationMode(c), fmi2OK);
        assert_eq!(fmi2ExitInitializationMode(c), fmi2OK);
    }
    c
}

fn integer(c: fmi2Component, r: u32) -> i32 {
    let mut value = -1;
    // SAFETY: one reference, one value.
    assert_eq!(unsafe { fmi2GetInteger(c, &r, 1, &mut value) }, fmi2OK);
    value
}

fn boolean(c: fmi2Component, r: u32) -> bool {
    let mut value = -1;
    // SAFETY: one reference, one value.
    assert_eq!(unsafe { fmi2GetBoolean(c, &r, 1, &mut value) }, fmi2OK);
    value == fmi2True
}

fn real(c: fmi2Component, r: u32) -> f64 {
    let mut value = f64::NAN;
    // SAFETY: one reference, one value.
    assert_eq!(unsafe { fmi2GetReal(c, &r, 1, &mut value) }, fmi2OK);
    value
}

const T1: f64 = 0.447_213_595_499_958; // sqrt(2 * 1 / 10)

#[test]
fn model_exchange_serves_event_indicators_event_mode_and_discrete_states() {
    let c = initialized(fmi2ModelExchange);
    let mut info = fmi2EventInfo {
        newDiscreteStatesNeeded: fmi2True,
        terminateSimulation: fmi2True,
        nominalsOfContinuousStatesChanged: fmi2True,
        valuesOfContinuousStatesChanged: fmi2True,
        nextEventTimeDefined: fmi2True,
        nextEventTime: 0.0,
    };
    let (mut x, mut dx, mut z, mut nominals) = ([0.0; 2], [0.0; 2], [0.0; 1], [0.0; 2]);
    // SAFETY: every pointer points to as many values as passed (here and below).
    unsafe {
        assert_eq!(fmi2NewDiscreteStates(c, &mut info), fmi2OK);
        assert_eq!(info.valuesOfContinuousStatesChanged, fmi2False);
        assert_eq!(info.newDiscreteStatesNeeded, fmi2False);
        assert_eq!(fmi2EnterContinuousTimeMode(c), fmi2OK);
        assert_eq!(
            fmi2GetNominalsOfContinuousStates(c, nominals.as_mut_ptr(), 2),
            fmi2OK
        );
        assert_eq!(nominals, [2.0, 1.0], "declared: h nominal 2, v none (1)");
        assert_eq!(fmi2GetEventIndicators(c, z.as_mut_ptr(), 2), fmi2Error);
    }
    // The refused call put the instance into Error: start again.
    // SAFETY: a live instance, freed once.
    unsafe { fmi2FreeInstance(c) };
    let c = initialized(fmi2ModelExchange);
    // SAFETY: as above.
    unsafe {
        assert_eq!(fmi2NewDiscreteStates(c, &mut info), fmi2OK);
        assert_eq!(fmi2EnterContinuousTimeMode(c), fmi2OK);
    }
    // Explicit Euler, an importer's simplest solver, with event detection on the indicator.
    let dt = 1e-5;
    let mut t = 0.0;
    let mut events = Vec::new();
    while t < 1.5 {
        // SAFETY: as above.
        unsafe {
            assert_eq!(fmi2GetContinuousStates(c, x.as_mut_ptr(), 2), fmi2OK);
            assert_eq!(fmi2GetDerivatives(c, dx.as_mut_ptr(), 2), fmi2OK);
            t += dt;
            assert_eq!(fmi2SetTime(c, t), fmi2OK);
            let next = [x[0] + dt * dx[0], x[1] + dt * dx[1]];
            assert_eq!(fmi2SetContinuousStates(c, next.as_ptr(), 2), fmi2OK);
            assert_eq!(fmi2GetEventIndicators(c, z.as_mut_ptr(), 1), fmi2OK);
            if z[0] <= 0.0 {
                assert_eq!(fmi2EnterEventMode(c), fmi2OK);
                assert_eq!(fmi2NewDiscreteStates(c, &mut info), fmi2OK);
                assert_eq!(info.valuesOfContinuousStatesChanged, fmi2True);
                assert_eq!(fmi2EnterContinuousTimeMode(c), fmi2OK);
                events.push((t, integer(c, vr::bounces), real(c, vr::v)));
            }
        }
    }
    assert_eq!(events.len(), 3, "max_bounces = 3: {events:?}");
    let (t1, bounces, v1) = events[0];
    assert!(
        (t1 - T1).abs() < 1e-3,
        "first contact at {t1}, expected {T1}"
    );
    assert_eq!(bounces, 1);
    assert!(
        (v1 - 0.5 * 10.0 * T1).abs() < 1e-3,
        "v after the bounce: {v1}"
    );
    let (t2, bounces, _) = events[1];
    assert!((t2 - 2.0 * T1).abs() < 2e-3, "second contact at {t2}");
    assert_eq!(bounces, 2);
    assert_eq!(events[2].1, 3);
    assert!(boolean(c, vr::resting), "resting after max_bounces");
    // SAFETY: as above.
    unsafe {
        assert_eq!(fmi2GetDerivatives(c, dx.as_mut_ptr(), 2), fmi2OK);
        assert_eq!(dx, [0.0, 0.0], "a resting ball does not move");
        // A discrete input cannot be set in Continuous-Time Mode (FMI 2.0, 3.2.3).
        let frozen = fmi2True;
        assert_eq!(fmi2SetBoolean(c, &vr::frozen, 1, &frozen), fmi2Error);
        fmi2FreeInstance(c);
    }
}

#[test]
fn co_simulation_of_a_model_with_discrete_modes() {
    let c = initialized(fmi2CoSimulation);
    let mut t = 0.0;
    let mut bounces_at = Vec::new();
    for _ in 0..150 {
        // SAFETY: a live instance.
        assert_eq!(unsafe { fmi2DoStep(c, t, 0.01, fmi2True) }, fmi2OK);
        t += 0.01;
        bounces_at.push((t, integer(c, vr::bounces)));
    }
    // Contacts at t1, 2 t1 and 2.5 t1 (flights halve with e = 0.5).
    for (t, bounces) in bounces_at {
        let expected = [T1, 2.0 * T1, 2.5 * T1]
            .iter()
            .filter(|&&contact| contact < t)
            .count() as i32;
        if [T1, 2.0 * T1, 2.5 * T1]
            .iter()
            .all(|contact| (contact - t).abs() > 2e-3)
        {
            assert_eq!(bounces, expected, "bounces at t = {t}");
        }
    }
    assert!(boolean(c, vr::resting));
    assert_eq!(real(c, vr::h), 0.0);
    // SAFETY: a live instance, freed once.
    unsafe { fmi2FreeInstance(c) };
}

#[test]
fn integer_and_boolean_variables_are_set_read_and_kept_in_fmu_states() {
    let c = instantiate(fmi2CoSimulation);
    // SAFETY: every pointer points to as many values as passed; `c` is live throughout.
    unsafe {
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), fmi2OK);
        assert_eq!(fmi2EnterInitializationMode(c), fmi2OK);
        let one = 1;
        assert_eq!(fmi2SetInteger(c, &vr::max_bounces, 1, &one), fmi2OK);
        // A Real reference through the Integer functions is refused.
        let mut value = 0;
        assert_eq!(fmi2GetInteger(c, &vr::h, 1, &mut value), fmi2Error);
        fmi2FreeInstance(c);
    }
    let c = instantiate(fmi2CoSimulation);
    // SAFETY: as above.
    unsafe {
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), fmi2OK);
        assert_eq!(fmi2EnterInitializationMode(c), fmi2OK);
        let two = 2;
        assert_eq!(fmi2SetInteger(c, &vr::max_bounces, 1, &two), fmi2OK);
        assert_eq!(fmi2ExitInitializationMode(c), fmi2OK);
        assert_eq!(integer(c, vr::max_bounces), 2);
        assert_eq!(fmi2DoStep(c, 0.0, 0.5, fmi2True), fmi2OK);
        assert_eq!(integer(c, vr::bounces), 1);
        let mut state: fmi2FMUstate = ptr::null_mut();
        assert_eq!(fmi2GetFMUstate(c, &mut state), fmi2OK);
        // Frozen, the ball stays where it is.
        let frozen = fmi2True;
        assert_eq!(fmi2SetBoolean(c, &vr::frozen, 1, &frozen), fmi2OK);
        assert!(boolean(c, vr::frozen));
        let h = real(c, vr::h);
        assert_eq!(fmi2DoStep(c, 0.5, 0.5, fmi2True), fmi2OK);
        assert_eq!(real(c, vr::h), h);
        // Serialized and back: the Integer and Boolean values come with the state.
        let (_, mut restored) = serialized_and_back(c, state);
        assert_eq!(fmi2SetFMUstate(c, restored), fmi2OK);
        assert!(!boolean(c, vr::frozen));
        assert_eq!(integer(c, vr::bounces), 1);
        assert_eq!(fmi2DoStep(c, 0.5, 1.0, fmi2True), fmi2OK);
        assert_eq!(
            integer(c, vr::bounces),
            2,
            "stepped on from the restored state"
        );
        assert!(boolean(c, vr::resting));
        assert_eq!(fmi2FreeFMUstate(c, &mut state), fmi2OK);
        assert_eq!(fmi2FreeFMUstate(c, &mut restored), fmi2OK);
        fmi2FreeInstance(c);
    }
}

/// `state` serialized, and deserialized again: the bytes and the new state (to be freed).
///
/// # Safety
/// `c` is a live instance and `state` a live state of it.
unsafe fn serialized_and_back(
    c: fmi2Component,
    state: fmi2FMUstate,
) -> (Vec<fmi2Byte>, fmi2FMUstate) {
    let mut size = 0;
    let mut restored: fmi2FMUstate = ptr::null_mut();
    // SAFETY: per this function's contract; every buffer has the size passed.
    unsafe {
        assert_eq!(fmi2SerializedFMUstateSize(c, state, &mut size), fmi2OK);
        let mut bytes = vec![0 as fmi2Byte; size];
        assert_eq!(
            fmi2SerializeFMUstate(c, state, bytes.as_mut_ptr(), size),
            fmi2OK
        );
        assert_eq!(
            fmi2DeSerializeFMUstate(c, bytes.as_ptr(), size, &mut restored),
            fmi2OK
        );
        (bytes, restored)
    }
}

fn text(c: fmi2Component, r: u32) -> String {
    let mut value: fmi2String = ptr::null();
    // SAFETY: one reference, one value; the string lives until the next call on `c`.
    unsafe {
        assert_eq!(fmi2GetString(c, &r, 1, &mut value), fmi2OK);
        std::ffi::CStr::from_ptr(value)
            .to_string_lossy()
            .into_owned()
    }
}

#[test]
fn string_variables_are_set_read_and_kept_in_fmu_states() {
    let c = initialized(fmi2CoSimulation);
    assert_eq!(text(c, vr::label), "ball", "the start value");
    let red = c"red ball";
    // SAFETY: every pointer points to as many values as passed; `c` is live throughout.
    unsafe {
        let mut state: fmi2FMUstate = ptr::null_mut();
        assert_eq!(fmi2GetFMUstate(c, &mut state), fmi2OK);
        // A tunable parameter may be set in Step Complete.
        assert_eq!(fmi2SetString(c, &vr::label, 1, &red.as_ptr()), fmi2OK);
        assert_eq!(text(c, vr::label), "red ball");
        // Serialized and back, the String comes with the state.
        let (bytes, mut restored) = serialized_and_back(c, state);
        assert_eq!(fmi2SetFMUstate(c, restored), fmi2OK);
        assert_eq!(text(c, vr::label), "ball");
        // A truncated String section is refused.
        let mut cut: fmi2FMUstate = ptr::null_mut();
        assert_eq!(
            fmi2DeSerializeFMUstate(c, bytes.as_ptr(), bytes.len() - 9, &mut cut),
            fmi2Error
        );
        assert_eq!(fmi2FreeFMUstate(c, &mut state), fmi2OK);
        assert_eq!(fmi2FreeFMUstate(c, &mut restored), fmi2OK);
        fmi2FreeInstance(c);
    }
    let c = initialized(fmi2CoSimulation);
    // SAFETY: as above.
    unsafe {
        // A NULL string, and a String reference through the Real functions, are refused.
        let null: fmi2String = ptr::null();
        assert_eq!(fmi2SetString(c, &vr::label, 1, &null), fmi2Error);
        fmi2FreeInstance(c);
    }
    let c = initialized(fmi2CoSimulation);
    let mut x = 0.0;
    // SAFETY: as above.
    unsafe {
        assert_eq!(fmi2GetReal(c, &vr::label, 1, &mut x), fmi2Error);
        fmi2FreeInstance(c);
    }
}

/// `fmi2GetDirectionalDerivative` of `unknowns` by one known, seed 1: the status and partials.
fn partials(c: fmi2Component, unknowns: &[u32], known: u32) -> (fmi2Status, Vec<f64>) {
    let mut out = vec![f64::NAN; unknowns.len()];
    // SAFETY: `unknowns.len()` unknowns and results, one known and its seed.
    let status = unsafe {
        fmi2GetDirectionalDerivative(
            c,
            unknowns.as_ptr(),
            unknowns.len(),
            &known,
            1,
            &1.0,
            out.as_mut_ptr(),
        )
    };
    (status, out)
}

/// A model that writes no Initialization Mode hook of its own: its partials by the states and
/// inputs are served there as after it, a parameter as a known is refused (not answered 0), and
/// only Real variables take part.
#[test]
fn initialization_mode_partials_default_to_the_states_and_inputs() {
    for interface in [fmi2CoSimulation, fmi2ModelExchange] {
        let c = instantiate(interface);
        // SAFETY: `c` is a live instance.
        unsafe {
            assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), fmi2OK);
            assert_eq!(fmi2EnterInitializationMode(c), fmi2OK);
        }
        assert_eq!(partials(c, &[vr::der_h], vr::v), (fmi2OK, vec![1.0]));
        assert_eq!(partials(c, &[vr::der_h], vr::g).0, fmi2Error);
        // SAFETY: `c` is live, and freed once.
        unsafe { fmi2FreeInstance(c) };
        let c = instantiate(interface);
        // SAFETY: as above.
        unsafe {
            assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), fmi2OK);
            assert_eq!(fmi2EnterInitializationMode(c), fmi2OK);
        }
        assert_eq!(partials(c, &[vr::bounces], vr::v).0, fmi2Error);
        // SAFETY: as above.
        unsafe { fmi2FreeInstance(c) };
    }
}
