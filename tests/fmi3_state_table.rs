//! Every FMI 3.0 Co-Simulation function called in every state an instance can be in, checked
//! against the FMI 3.0 state machine (section 4.2, "State Machine for Co-Simulation") as this
//! FMU implements it (no Event Mode, Configuration Mode or Intermediate Update Mode: the
//! functions only those states allow are refused everywhere), written once below as data.
mod common;

use common::fmi3::*;
use common::Model;

#[derive(Clone, Copy, Debug, PartialEq)]
enum S {
    Instantiated,
    InitializationMode,
    StepMode,
    /// Step Mode after a step answered terminateSimulation (no further step).
    StepModeTerminated,
    Terminated,
    Error,
}
use S::*;

const ALL: &[S] = &[
    Instantiated,
    InitializationMode,
    StepMode,
    StepModeTerminated,
    Terminated,
    Error,
];
const MODEL: Model = Model::InvertedPendulumLqr;

/// The closed loop driven into `state` (figure 8's start, so that a step can diverge).
fn instance_in(state: S) -> (Fmu3, f64) {
    let fmu = Fmu3::co_simulation(MODEL);
    let api = fmu.api;
    let to_step_mode = |fmu: &Fmu3| {
        // SAFETY: a live instance.
        unsafe {
            assert_eq!(
                (api.fmi3EnterInitializationMode)(fmu.c, false, 0.0, 0.0, false, 0.0),
                fmi3OK
            );
            assert_eq!(
                fmu.set(
                    &[MODEL.vr("x"), MODEL.vr("x_dot"), MODEL.vr("theta")],
                    &[0.0, 0.0, 1.5]
                ),
                fmi3OK
            );
            assert_eq!((api.fmi3ExitInitializationMode)(fmu.c), fmi3OK);
        }
    };
    let mut t = 0.0;
    match state {
        Instantiated => {}
        // SAFETY: a live instance.
        InitializationMode => unsafe {
            assert_eq!(
                (api.fmi3EnterInitializationMode)(fmu.c, false, 0.0, 0.0, false, 0.0),
                fmi3OK
            );
        },
        StepMode => to_step_mode(&fmu),
        StepModeTerminated => {
            to_step_mode(&fmu);
            loop {
                let (status, terminate, _, last) = fmu.do_step(t, 0.1);
                t = last;
                if terminate {
                    assert_eq!(status, fmi3Warning);
                    break;
                }
            }
        }
        Terminated => {
            to_step_mode(&fmu);
            // SAFETY: a live instance.
            assert_eq!(unsafe { (api.fmi3Terminate)(fmu.c) }, fmi3OK);
        }
        Error => {
            to_step_mode(&fmu);
            assert_eq!(
                fmu.do_step(5.0, 0.1).0,
                fmi3Error,
                "a wrong communication point"
            );
        }
    }
    (fmu, t)
}

type Call = fn(&Fmu3, f64) -> fmi3Status;

// SAFETY (every call below): `f.c` is a live instance; each pointer is to as many valid values
// as the length passed with it; a state taken is freed once.
fn set_debug_logging(f: &Fmu3, _: f64) -> fmi3Status {
    // SAFETY: see above (zero categories, a NULL array).
    unsafe { (f.api.fmi3SetDebugLogging)(f.c, true, 0, std::ptr::null()) }
}
fn enter_initialization_mode(f: &Fmu3, _: f64) -> fmi3Status {
    // SAFETY: see above.
    unsafe { (f.api.fmi3EnterInitializationMode)(f.c, false, 0.0, 0.0, false, 0.0) }
}
fn exit_initialization_mode(f: &Fmu3, _: f64) -> fmi3Status {
    // SAFETY: see above.
    unsafe { (f.api.fmi3ExitInitializationMode)(f.c) }
}
fn terminate(f: &Fmu3, _: f64) -> fmi3Status {
    // SAFETY: see above.
    unsafe { (f.api.fmi3Terminate)(f.c) }
}
fn reset(f: &Fmu3, _: f64) -> fmi3Status {
    // SAFETY: see above.
    unsafe { (f.api.fmi3Reset)(f.c) }
}
fn get_fmu_state(f: &Fmu3, _: f64) -> fmi3Status {
    let mut s = std::ptr::null_mut();
    // SAFETY: see above.
    unsafe {
        let status = (f.api.fmi3GetFMUState)(f.c, &mut s);
        if !s.is_null() {
            (f.api.fmi3FreeFMUState)(f.c, &mut s);
        }
        status
    }
}
fn directional_derivative(f: &Fmu3, _: f64) -> fmi3Status {
    let (unknown, known, seed, mut out) = (MODEL.vr("F"), MODEL.vr("x_ref"), 1.0, 0.0);
    // SAFETY: see above (one of each).
    unsafe {
        (f.api.fmi3GetDirectionalDerivative)(f.c, &unknown, 1, &known, 1, &seed, 1, &mut out, 1)
    }
}
fn enter_event_mode(f: &Fmu3, _: f64) -> fmi3Status {
    // SAFETY: see above.
    unsafe { (f.api.fmi3EnterEventMode)(f.c) }
}
fn enter_step_mode(f: &Fmu3, _: f64) -> fmi3Status {
    // SAFETY: see above.
    unsafe { (f.api.fmi3EnterStepMode)(f.c) }
}
fn enter_continuous_time_mode(f: &Fmu3, _: f64) -> fmi3Status {
    // SAFETY: see above.
    unsafe { (f.api.fmi3EnterContinuousTimeMode)(f.c) }
}
fn get_clock(f: &Fmu3, _: f64) -> fmi3Status {
    let mut c = false;
    // SAFETY: see above (one of each).
    unsafe { (f.api.fmi3GetClock)(f.c, &MODEL.vr("x"), 1, &mut c) }
}

/// Each function with the states the standard allows it in (and this FMU serves).
fn table() -> Vec<(&'static str, Call, &'static [S])> {
    const GET: &[S] = &[
        InitializationMode,
        StepMode,
        StepModeTerminated,
        Terminated,
        Error,
    ];
    vec![
        ("fmi3SetDebugLogging", set_debug_logging, ALL),
        (
            "fmi3EnterInitializationMode",
            enter_initialization_mode,
            &[Instantiated],
        ),
        (
            "fmi3ExitInitializationMode",
            exit_initialization_mode,
            &[InitializationMode],
        ),
        ("fmi3Terminate", terminate, &[StepMode, StepModeTerminated]),
        ("fmi3Reset", reset, ALL),
        // Instantiated too (its start value), where FMI 2.0 does not allow fmi2GetReal.
        ("fmi3GetFloat64", |f, _| f.get(&[MODEL.vr("x")]).0, ALL),
        (
            "fmi3SetFloat64",
            |f, _| f.set(&[MODEL.vr("x_ref")], &[0.1]),
            &[Instantiated, InitializationMode, StepMode],
        ),
        ("fmi3DoStep", |f, t| f.do_step(t, 0.01).0, &[StepMode]),
        ("fmi3GetFMUState", get_fmu_state, ALL),
        ("fmi3GetDirectionalDerivative", directional_derivative, GET),
        ("fmi3EnterEventMode", enter_event_mode, &[]),
        ("fmi3EnterStepMode", enter_step_mode, &[]),
        (
            "fmi3EnterContinuousTimeMode",
            enter_continuous_time_mode,
            &[],
        ),
        ("fmi3GetClock", get_clock, &[]),
        // Model Exchange only: "Not allowed in Co-Simulation and Scheduled Execution" (2.3).
        (
            "fmi3GetNumberOfContinuousStates",
            number_of_continuous_states,
            &[],
        ),
        (
            "fmi3GetNumberOfEventIndicators",
            number_of_event_indicators,
            &[],
        ),
    ]
}

#[test]
fn every_co_simulation_function_in_every_state() {
    for (name, call, allowed) in table() {
        for &state in ALL {
            let (fmu, t) = instance_in(state);
            let status = call(&fmu, t);
            if allowed.contains(&state) {
                assert!(
                    status <= fmi3Warning,
                    "{name} in {state:?}: {status}, {:?}",
                    fmu.log.messages()
                );
            } else {
                assert_eq!(status, fmi3Error, "{name} in {state:?}");
                let refused = fmu.log.messages();
                assert!(
                    refused.iter().any(|m| m.starts_with(&format!("{name}: "))),
                    "{name} in {state:?}: {refused:?}"
                );
            }
        }
    }
}

/// The Model Exchange states (of the swing-up closed loop, which has event indicators).
#[derive(Clone, Copy, Debug, PartialEq)]
enum M {
    MeInstantiated,
    MeInitializationMode,
    EventMode,
    ContinuousTimeMode,
    MeTerminated,
    MeError,
}
use M::*;

const ME_ALL: &[M] = &[
    MeInstantiated,
    MeInitializationMode,
    EventMode,
    ContinuousTimeMode,
    MeTerminated,
    MeError,
];
const ME_MODEL: Model = Model::InvertedPendulumSwingUp;

fn me_instance_in(state: M) -> Fmu3 {
    let fmu = Fmu3::model_exchange(ME_MODEL);
    // SAFETY: a live instance.
    unsafe {
        match state {
            MeInstantiated => {}
            MeInitializationMode => {
                assert_eq!(enter_initialization_mode(&fmu, 0.0), fmi3OK);
            }
            EventMode => fmu.init(0.0, None),
            ContinuousTimeMode => {
                fmu.init(0.0, None);
                assert_eq!((fmu.api.fmi3EnterContinuousTimeMode)(fmu.c), fmi3OK);
            }
            MeTerminated => {
                fmu.init(0.0, None);
                assert_eq!((fmu.api.fmi3Terminate)(fmu.c), fmi3OK);
            }
            MeError => {
                fmu.init(0.0, None);
                assert_eq!((fmu.api.fmi3SetTime)(fmu.c, f64::NAN), fmi3Error);
            }
        }
    }
    fmu
}

fn update_discrete_states(f: &Fmu3, _: f64) -> fmi3Status {
    let (mut a, mut b, mut c, mut d, mut e, mut t) = (false, false, false, false, false, 0.0);
    // SAFETY: see above (one writable value each).
    unsafe { (f.api.fmi3UpdateDiscreteStates)(f.c, &mut a, &mut b, &mut c, &mut d, &mut e, &mut t) }
}
fn completed_integrator_step(f: &Fmu3, _: f64) -> fmi3Status {
    let (mut enter, mut terminate) = (false, false);
    // SAFETY: see above.
    unsafe { (f.api.fmi3CompletedIntegratorStep)(f.c, true, &mut enter, &mut terminate) }
}
fn set_time(f: &Fmu3, _: f64) -> fmi3Status {
    // SAFETY: see above.
    unsafe { (f.api.fmi3SetTime)(f.c, 0.0) }
}
fn set_continuous_states(f: &Fmu3, _: f64) -> fmi3Status {
    let x = [0.0, 0.0, 3.0, 0.0];
    // SAFETY: see above (four values, the number of continuous states).
    unsafe { (f.api.fmi3SetContinuousStates)(f.c, x.as_ptr(), 4) }
}
fn derivatives(f: &Fmu3, _: f64) -> fmi3Status {
    let mut dx = [0.0; 4];
    // SAFETY: see above.
    unsafe { (f.api.fmi3GetContinuousStateDerivatives)(f.c, dx.as_mut_ptr(), 4) }
}
fn event_indicators(f: &Fmu3, _: f64) -> fmi3Status {
    let mut z = [0.0; 3];
    // SAFETY: see above (three values, the number of event indicators).
    unsafe { (f.api.fmi3GetEventIndicators)(f.c, z.as_mut_ptr(), 3) }
}
fn continuous_states(f: &Fmu3, _: f64) -> fmi3Status {
    let mut x = [0.0; 4];
    // SAFETY: see above.
    unsafe { (f.api.fmi3GetContinuousStates)(f.c, x.as_mut_ptr(), 4) }
}
fn nominals(f: &Fmu3, _: f64) -> fmi3Status {
    let mut n = [0.0; 4];
    // SAFETY: see above (four values, the number of continuous states).
    unsafe { (f.api.fmi3GetNominalsOfContinuousStates)(f.c, n.as_mut_ptr(), 4) }
}
fn number_of_continuous_states(f: &Fmu3, _: f64) -> fmi3Status {
    let mut n = 0;
    // SAFETY: see above.
    unsafe { (f.api.fmi3GetNumberOfContinuousStates)(f.c, &mut n) }
}
fn number_of_event_indicators(f: &Fmu3, _: f64) -> fmi3Status {
    let mut n = 0;
    // SAFETY: see above.
    unsafe { (f.api.fmi3GetNumberOfEventIndicators)(f.c, &mut n) }
}

fn me_table() -> Vec<(&'static str, Call, &'static [M])> {
    const READ: &[M] = &[
        MeInitializationMode,
        EventMode,
        ContinuousTimeMode,
        MeTerminated,
        MeError,
    ];
    vec![
        // Continuous-Time Mode only (FMI 3.0, 3.2.1), where FMI 2.0's table also lets Event
        // Mode enter Event Mode again.
        (
            "fmi3EnterEventMode",
            enter_event_mode,
            &[ContinuousTimeMode],
        ),
        (
            "fmi3UpdateDiscreteStates",
            update_discrete_states,
            &[EventMode],
        ),
        (
            "fmi3EnterContinuousTimeMode",
            enter_continuous_time_mode,
            &[EventMode],
        ),
        (
            "fmi3CompletedIntegratorStep",
            completed_integrator_step,
            &[ContinuousTimeMode],
        ),
        ("fmi3SetTime", set_time, &[EventMode, ContinuousTimeMode]),
        (
            "fmi3SetContinuousStates",
            set_continuous_states,
            &[ContinuousTimeMode],
        ),
        (
            "fmi3GetContinuousStateDerivatives",
            derivatives,
            // Initialization Mode too, where FMI 2.0 does not allow fmi2GetDerivatives.
            READ,
        ),
        // Not in Instantiated, where FMI 2.0 allows fmi2GetNominalsOfContinuousStates.
        ("fmi3GetNominalsOfContinuousStates", nominals, READ),
        ("fmi3GetEventIndicators", event_indicators, READ),
        ("fmi3GetContinuousStates", continuous_states, READ),
        // Instantiated and Event Mode only (2.3: "State: Instantiated" defines them, Event
        // Mode's list has them; no other state's list does).
        (
            "fmi3GetNumberOfContinuousStates",
            number_of_continuous_states,
            &[MeInstantiated, EventMode],
        ),
        (
            "fmi3GetNumberOfEventIndicators",
            number_of_event_indicators,
            &[MeInstantiated, EventMode],
        ),
        ("fmi3Terminate", terminate, &[EventMode, ContinuousTimeMode]),
        (
            "fmi3GetFloat64",
            |f, _| f.get(&[ME_MODEL.vr("x")]).0,
            ME_ALL,
        ),
        ("fmi3DoStep", |f, _| f.do_step(0.0, 0.01).0, &[]),
        ("fmi3EnterStepMode", enter_step_mode, &[]),
    ]
}

#[test]
fn every_model_exchange_function_in_every_state() {
    for (name, call, allowed) in me_table() {
        for &state in ME_ALL {
            let fmu = me_instance_in(state);
            let status = call(&fmu, 0.0);
            if allowed.contains(&state) {
                assert!(
                    status <= fmi3Warning,
                    "{name} in {state:?}: {status}, {:?}",
                    fmu.log.messages()
                );
            } else {
                assert_eq!(status, fmi3Error, "{name} in {state:?}");
                let refused = fmu.log.messages();
                assert!(
                    refused.iter().any(|m| m.starts_with(&format!("{name}: "))),
                    "{name} in {state:?}: {refused:?}"
                );
            }
        }
    }
}

/// FMI 3.0 has no Error state: "If any function called in super state FMU State Settable returns
/// fmi3Error, the FMU enters state Terminated" (2.3). So a refused call leaves an instance that
/// allows exactly what Terminated allows, in both interfaces.
#[test]
fn after_an_error_the_calls_allowed_are_those_of_terminated() {
    for (name, _, allowed) in table() {
        assert_eq!(
            allowed.contains(&Error),
            allowed.contains(&Terminated),
            "{name}"
        );
    }
    for (name, _, allowed) in me_table() {
        assert_eq!(
            allowed.contains(&MeError),
            allowed.contains(&MeTerminated),
            "{name}"
        );
    }
}
