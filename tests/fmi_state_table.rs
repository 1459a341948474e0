//! Every FMI function called in every state an instance can be in, checked against the state
//! table of the FMI 2.0 standard (section 4.2.4, "Co-Simulation: state machine"), written once
//! below as data.

mod common;
use common::*;

#[derive(Clone, Copy, Debug, PartialEq)]
enum S {
    Instantiated,
    InitializationMode,
    StepComplete,
    StepFailed,
    Terminated,
    Error,
}
use S::*;

const ALL: &[S] = &[
    Instantiated,
    InitializationMode,
    StepComplete,
    StepFailed,
    Terminated,
    Error,
];

/// An instance of the closed loop driven into `state` (figure 8's start, so that a step can fail).
fn instance_in(state: S) -> Fmu {
    let fmu = Fmu::new(Model::InvertedPendulumLqr);
    let go_to_step_complete = |fmu: &Fmu| {
        assert_eq!(fmu.setup(0.0, None), fmi2OK);
        assert_eq!(fmu.enter_init(), fmi2OK);
        assert_eq!(
            fmu.set_reals(&[
                (fmu.model.vr("x"), 0.0),
                (fmu.model.vr("x_dot"), 0.0),
                (fmu.model.vr("theta"), 1.5)
            ]),
            fmi2OK
        );
        assert_eq!(fmu.exit_init(), fmi2OK);
    };
    match state {
        Instantiated => {}
        InitializationMode => {
            assert_eq!(fmu.setup(0.0, None), fmi2OK);
            assert_eq!(fmu.enter_init(), fmi2OK);
        }
        StepComplete => go_to_step_complete(&fmu),
        StepFailed => {
            go_to_step_complete(&fmu);
            let mut t = 0.0;
            loop {
                match fmu.do_step(t, 0.1) {
                    s if s == fmi2OK => t += 0.1,
                    s => {
                        assert_eq!(s, fmi2Discard);
                        break;
                    }
                }
                assert!(t < 10.0, "figure 8 did not diverge");
            }
        }
        Terminated => {
            go_to_step_complete(&fmu);
            assert_eq!(fmu.terminate(), fmi2OK);
        }
        Error => {
            go_to_step_complete(&fmu);
            assert_eq!(fmu.do_step(42.0, 0.1), fmi2Error);
        }
    }
    fmu.clear_log();
    fmu
}

type Call = fn(&Fmu) -> fmi2Status;

/// fmi2SetRealInputDerivatives of x_ref's first derivative (this FMU declares no input
/// derivatives: the call is refused, for the state or for the capability).
fn set_x_ref_derivative(f: &Fmu) -> fmi2Status {
    // SAFETY: `c` is live; one reference, one order, one value.
    unsafe {
        (f.api.fmi2SetRealInputDerivatives)(
            f.c,
            [f.model.vr("x_ref")].as_ptr(),
            1,
            [1].as_ptr(),
            [0.0].as_ptr(),
        )
    }
}

/// fmi2GetRealOutputDerivatives of F's first derivative (maxOutputDerivativeOrder is 0).
fn get_f_derivative(f: &Fmu) -> fmi2Status {
    let mut out = [0.0];
    // SAFETY: `c` is live; one reference, one order, one writable value.
    unsafe {
        (f.api.fmi2GetRealOutputDerivatives)(
            f.c,
            [f.model.vr("F")].as_ptr(),
            1,
            [1].as_ptr(),
            out.as_mut_ptr(),
        )
    }
}

/// (function, the states the standard allows it in, a call with valid arguments, the answer
/// when allowed).
fn table() -> Vec<(&'static str, &'static [S], Call, fmi2Status)> {
    const GET: &[S] = &[
        InitializationMode,
        StepComplete,
        StepFailed,
        Terminated,
        Error,
    ];
    const SET: &[S] = &[Instantiated, InitializationMode, StepComplete];
    const STATUS: &[S] = &[StepComplete, StepFailed, Terminated];
    vec![
        (
            "fmi2SetDebugLogging",
            ALL,
            |f| f.set_debug_logging(true, &[]),
            fmi2OK,
        ),
        (
            "fmi2SetupExperiment",
            &[Instantiated],
            |f| f.setup(0.0, None),
            fmi2OK,
        ),
        (
            "fmi2EnterInitializationMode",
            &[Instantiated],
            |f| f.enter_init(),
            fmi2OK,
        ),
        (
            "fmi2ExitInitializationMode",
            &[InitializationMode],
            |f| f.exit_init(),
            fmi2OK,
        ),
        (
            "fmi2Terminate",
            &[StepComplete, StepFailed],
            |f| f.terminate(),
            fmi2OK,
        ),
        ("fmi2Reset", ALL, |f| f.reset(), fmi2OK),
        (
            "fmi2GetReal",
            GET,
            |f| f.get_reals(&[f.model.vr("theta")]).0,
            fmi2OK,
        ),
        (
            "fmi2SetReal",
            SET,
            |f| f.set_reals(&[(f.model.vr("x_ref"), 0.0)]),
            fmi2OK,
        ),
        // SAFETY (these four): `c` is live; with nvr = 0 no array is read or written.
        (
            "fmi2GetInteger",
            GET,
            |f| unsafe { (f.api.fmi2GetInteger)(f.c, std::ptr::null(), 0, std::ptr::null_mut()) },
            fmi2OK,
        ),
        (
            "fmi2GetBoolean",
            GET,
            |f| unsafe { (f.api.fmi2GetBoolean)(f.c, std::ptr::null(), 0, std::ptr::null_mut()) },
            fmi2OK,
        ),
        (
            "fmi2SetInteger",
            SET,
            |f| unsafe { (f.api.fmi2SetInteger)(f.c, std::ptr::null(), 0, std::ptr::null()) },
            fmi2OK,
        ),
        (
            "fmi2SetString",
            SET,
            |f| unsafe { (f.api.fmi2SetString)(f.c, std::ptr::null(), 0, std::ptr::null()) },
            fmi2OK,
        ),
        (
            "fmi2GetFMUstate",
            ALL,
            |f| {
                let mut state: fmi2FMUstate = std::ptr::null_mut();
                // SAFETY: `c` is live; `state` is a valid handle slot.
                let status = unsafe { (f.api.fmi2GetFMUstate)(f.c, &mut state) };
                if !state.is_null() {
                    // SAFETY: a handle this library just returned.
                    unsafe { (f.api.fmi2FreeFMUstate)(f.c, &mut state) };
                }
                status
            },
            fmi2OK,
        ),
        (
            "fmi2SetFMUstate",
            ALL,
            |f| {
                // A state of another instance of the same model, taken in Step Complete.
                let donor = instance_in(StepComplete);
                let mut state: fmi2FMUstate = std::ptr::null_mut();
                // SAFETY: `donor.c` is live; `state` is a valid handle slot, then a handle of ours.
                unsafe {
                    assert_eq!((donor.api.fmi2GetFMUstate)(donor.c, &mut state), fmi2OK);
                    let status = (f.api.fmi2SetFMUstate)(f.c, state);
                    (donor.api.fmi2FreeFMUstate)(donor.c, &mut state);
                    status
                }
            },
            fmi2OK,
        ),
        (
            "fmi2SerializedFMUstateSize",
            ALL,
            |f| {
                let donor = instance_in(Instantiated);
                let mut state: fmi2FMUstate = std::ptr::null_mut();
                let mut size = 0usize;
                // SAFETY: as above; `size` is one writable size_t.
                unsafe {
                    assert_eq!((donor.api.fmi2GetFMUstate)(donor.c, &mut state), fmi2OK);
                    let status = (f.api.fmi2SerializedFMUstateSize)(f.c, state, &mut size);
                    (donor.api.fmi2FreeFMUstate)(donor.c, &mut state);
                    status
                }
            },
            fmi2OK,
        ),
        (
            "fmi2GetDirectionalDerivative",
            GET,
            |f| f.partials(&["F"], "x_ref").0,
            fmi2OK,
        ),
        // A state derivative (listed under <Derivatives>) is an unknown in every state where
        // the function is allowed, Step Mode included.
        (
            "fmi2GetDirectionalDerivative",
            GET,
            |f| f.partials(&["der(x_dot)"], "F_disturbance").0,
            fmi2OK,
        ),
        // A parameter is a known in Initialization Mode only (of the InitialUnknowns).
        (
            "fmi2GetDirectionalDerivative",
            &[InitializationMode],
            |f| f.partials(&["K_x"], "r").0,
            fmi2OK,
        ),
        // Every instance in Step Complete here is at t = 0.
        (
            "fmi2DoStep",
            &[StepComplete],
            |f| f.do_step(0.0, 0.01),
            fmi2OK,
        ),
        (
            "fmi2GetRealStatus",
            STATUS,
            |f| f.real_status(fmi2LastSuccessfulTime).0,
            fmi2OK,
        ),
        (
            "fmi2GetBooleanStatus",
            STATUS,
            |f| f.boolean_status(fmi2Terminated).0,
            fmi2OK,
        ),
        (
            "fmi2GetStatus",
            STATUS,
            |f| {
                let mut value = -1;
                // SAFETY: `value` is one writable fmi2Status.
                unsafe { (f.api.fmi2GetStatus)(f.c, fmi2DoStepStatus, &mut value) }
            },
            fmi2Discard,
        ), // no asynchronous steps: nothing to report
        // Capabilities not declared (canInterpolateInputs, maxOutputDerivativeOrder = 0): refused everywhere.
        (
            "fmi2SetRealInputDerivatives",
            &[],
            set_x_ref_derivative,
            fmi2OK,
        ),
        (
            "fmi2GetRealOutputDerivatives",
            &[],
            get_f_derivative,
            fmi2OK,
        ),
        (
            "fmi2CancelStep",
            &[],
            |f| {
                // SAFETY: `c` is live.
                unsafe { (f.api.fmi2CancelStep)(f.c) }
            },
            fmi2OK,
        ), // allowed only in Step In Progress, which never happens here
    ]
}

#[test]
fn every_function_in_every_state_answers_as_the_standard_table_says() {
    // Per state: (some function allowed, some function refused), so no state is checked only
    // one way.
    let mut both_ways = vec![(false, false); ALL.len()];
    for (function, allowed, call, answer) in table() {
        for (index, &state) in ALL.iter().enumerate() {
            let fmu = instance_in(state);
            let status = call(&fmu);
            if allowed.contains(&state) {
                assert_eq!(
                    status,
                    answer,
                    "{function} in {state:?}: {:?}",
                    fmu.records()
                );
            } else {
                assert_eq!(status, fmi2Error, "{function} in {state:?} must be refused");
                let errors = fmu.records_with(fmi2Error);
                assert!(
                    errors.iter().any(|r| r.message.contains(function)),
                    "{function} in {state:?}: the log must name the function: {errors:?}"
                );
                // After a refusal the instance is in the Error state: only fmi2Reset (or
                // fmi2SetFMUstate, fmi2FreeInstance) helps; fmi2GetReal still answers.
                assert_eq!(fmu.get_reals(&[fmu.model.vr("theta")]).0, fmi2OK);
                assert_eq!(fmu.exit_init(), fmi2Error);
                assert_eq!(fmu.reset(), fmi2OK);
                fmu.initialize();
            }
            if allowed.contains(&state) {
                both_ways[index].0 = true;
            } else {
                both_ways[index].1 = true;
            }
        }
    }
    for (state, (some_allowed, some_refused)) in ALL.iter().zip(both_ways) {
        assert!(
            some_allowed && some_refused,
            "{state:?}: allowed {some_allowed}, refused {some_refused}"
        );
    }
}

#[test]
fn the_refusal_message_names_the_state() {
    let fmu = instance_in(Terminated);
    assert_eq!(fmu.do_step(0.0, 0.1), fmi2Error);
    assert!(fmu
        .records_with(fmi2Error)
        .iter()
        .any(|r| r.message.contains("fmi2DoStep") && r.message.contains("Terminated")));
}

// ------------------------------------------------------------------ Model Exchange
// The Model Exchange state machine (FMI 2.0, section 3.2.3): Instantiated, Initialization Mode,
// Event Mode, Continuous-Time Mode, Terminated, Error; its functions resolved from the library.

#[derive(Clone, Copy, Debug, PartialEq)]
enum M {
    Instantiated,
    InitializationMode,
    EventMode,
    ContinuousTimeMode,
    Terminated,
    Error,
}

const ME_ALL: &[M] = &[
    M::Instantiated,
    M::InitializationMode,
    M::EventMode,
    M::ContinuousTimeMode,
    M::Terminated,
    M::Error,
];

type Unary = unsafe extern "C" fn(fmi2Component) -> fmi2Status;
type WithTime = unsafe extern "C" fn(fmi2Component, f64) -> fmi2Status;
type WithVector = unsafe extern "C" fn(fmi2Component, *mut f64, usize) -> fmi2Status;
type WithEventInfo = unsafe extern "C" fn(fmi2Component, *mut [u8; 32]) -> fmi2Status;
type Completed = unsafe extern "C" fn(
    fmi2Component,
    fmi2Boolean,
    *mut fmi2Boolean,
    *mut fmi2Boolean,
) -> fmi2Status;

/// A Model Exchange function of the built library.
fn me_symbol<T: Copy>(name: &str) -> T {
    static LIBRARY: std::sync::OnceLock<libloading::Library> = std::sync::OnceLock::new();
    // SAFETY: our own library; kept loaded for the process (static).
    let library = LIBRARY.get_or_init(|| {
        unsafe { libloading::Library::new(library_path()) }.expect("load the library")
    });
    let symbol = format!("{name}\0");
    // SAFETY: the caller names a function of fmi2FunctionTypes.h and gives `T` its C signature.
    *unsafe { library.get::<T>(symbol.as_bytes()) }.expect(name)
}

fn me_instance_in(state: M) -> Fmu {
    let fmu = Fmu::model_exchange(Model::InvertedPendulumLqr);
    let to_event_mode = |fmu: &Fmu| {
        assert_eq!(fmu.setup(0.0, None), fmi2OK);
        assert_eq!(fmu.enter_init(), fmi2OK);
        assert_eq!(fmu.exit_init(), fmi2OK);
    };
    match state {
        M::Instantiated => {}
        M::InitializationMode => {
            assert_eq!(fmu.setup(0.0, None), fmi2OK);
            assert_eq!(fmu.enter_init(), fmi2OK);
        }
        M::EventMode => to_event_mode(&fmu),
        M::ContinuousTimeMode => {
            to_event_mode(&fmu);
            // SAFETY: `c` is live.
            assert_eq!(
                unsafe { me_symbol::<Unary>("fmi2EnterContinuousTimeMode")(fmu.c) },
                fmi2OK
            );
        }
        M::Terminated => {
            to_event_mode(&fmu);
            assert_eq!(fmu.terminate(), fmi2OK);
        }
        M::Error => {
            to_event_mode(&fmu);
            assert_eq!(fmu.set("M", 1.0), fmi2Error); // a fixed parameter after initialization
        }
    }
    fmu.clear_log();
    fmu
}

type MeCall = fn(&Fmu) -> fmi2Status;

/// (function, the states the standard allows it in, a call with valid arguments, the answer).
fn me_table() -> Vec<(&'static str, &'static [M], MeCall, fmi2Status)> {
    use M::*;
    const GET: &[M] = &[
        InitializationMode,
        EventMode,
        ContinuousTimeMode,
        Terminated,
        Error,
    ];
    // SAFETY (every call below): `c` is live and each array holds the length passed.
    vec![
        (
            "fmi2SetupExperiment",
            &[Instantiated],
            |f| f.setup(0.0, None),
            fmi2OK,
        ),
        (
            "fmi2EnterInitializationMode",
            &[Instantiated],
            |f| f.enter_init(),
            fmi2OK,
        ),
        (
            "fmi2ExitInitializationMode",
            &[InitializationMode],
            |f| f.exit_init(),
            fmi2OK,
        ),
        (
            "fmi2Terminate",
            &[EventMode, ContinuousTimeMode],
            |f| f.terminate(),
            fmi2OK,
        ),
        ("fmi2Reset", ME_ALL, |f| f.reset(), fmi2OK),
        (
            "fmi2GetReal",
            GET,
            |f| f.get_reals(&[f.model.vr("theta")]).0,
            fmi2OK,
        ),
        (
            "fmi2SetReal",
            &[
                Instantiated,
                InitializationMode,
                EventMode,
                ContinuousTimeMode,
            ],
            |f| f.set_reals(&[(f.model.vr("x_ref"), 0.0)]),
            fmi2OK,
        ),
        (
            "fmi2EnterEventMode",
            &[EventMode, ContinuousTimeMode],
            |f| unsafe { me_symbol::<Unary>("fmi2EnterEventMode")(f.c) },
            fmi2OK,
        ),
        (
            "fmi2NewDiscreteStates",
            &[EventMode],
            |f| {
                let mut info = [0u8; 32];
                unsafe { me_symbol::<WithEventInfo>("fmi2NewDiscreteStates")(f.c, &mut info) }
            },
            fmi2OK,
        ),
        (
            "fmi2EnterContinuousTimeMode",
            &[EventMode],
            |f| unsafe { me_symbol::<Unary>("fmi2EnterContinuousTimeMode")(f.c) },
            fmi2OK,
        ),
        (
            "fmi2CompletedIntegratorStep",
            &[ContinuousTimeMode],
            |f| {
                let (mut enter, mut terminate) = (0, 0);
                unsafe {
                    me_symbol::<Completed>("fmi2CompletedIntegratorStep")(
                        f.c,
                        fmi2True,
                        &mut enter,
                        &mut terminate,
                    )
                }
            },
            fmi2OK,
        ),
        (
            "fmi2SetTime",
            &[EventMode, ContinuousTimeMode],
            |f| unsafe { me_symbol::<WithTime>("fmi2SetTime")(f.c, 0.5) },
            fmi2OK,
        ),
        (
            "fmi2SetContinuousStates",
            &[ContinuousTimeMode],
            |f| {
                let mut x = [0.1, 0.0, 0.2, 0.0];
                unsafe {
                    me_symbol::<WithVector>("fmi2SetContinuousStates")(f.c, x.as_mut_ptr(), 4)
                }
            },
            fmi2OK,
        ),
        (
            "fmi2GetEventIndicators",
            GET,
            |f| unsafe {
                me_symbol::<WithVector>("fmi2GetEventIndicators")(f.c, std::ptr::null_mut(), 0)
            },
            fmi2OK,
        ),
        (
            "fmi2GetContinuousStates",
            GET,
            |f| {
                let mut x = [0.0; 4];
                unsafe {
                    me_symbol::<WithVector>("fmi2GetContinuousStates")(f.c, x.as_mut_ptr(), 4)
                }
            },
            fmi2OK,
        ),
        (
            "fmi2GetDerivatives",
            &[EventMode, ContinuousTimeMode, Terminated, Error],
            |f| {
                let mut dx = [0.0; 4];
                unsafe { me_symbol::<WithVector>("fmi2GetDerivatives")(f.c, dx.as_mut_ptr(), 4) }
            },
            fmi2OK,
        ),
        (
            "fmi2GetNominalsOfContinuousStates",
            &[
                Instantiated,
                EventMode,
                ContinuousTimeMode,
                Terminated,
                Error,
            ],
            |f| {
                let mut nominal = [0.0; 4];
                unsafe {
                    me_symbol::<WithVector>("fmi2GetNominalsOfContinuousStates")(
                        f.c,
                        nominal.as_mut_ptr(),
                        4,
                    )
                }
            },
            fmi2OK,
        ),
        (
            "fmi2GetDirectionalDerivative",
            GET,
            |f| f.partials(&["der(theta_dot)"], "theta").0,
            fmi2OK,
        ),
        // A parameter is a known in Initialization Mode only (of the InitialUnknowns).
        (
            "fmi2GetDirectionalDerivative",
            &[InitializationMode],
            |f| f.partials(&["der(theta_dot)", "K_x"], "r").0,
            fmi2OK,
        ),
        // Co-Simulation functions: never allowed for a Model Exchange instance.
        ("fmi2DoStep", &[], |f| f.do_step(0.0, 0.01), fmi2OK),
        (
            "fmi2GetBooleanStatus",
            &[],
            |f| f.boolean_status(fmi2Terminated).0,
            fmi2OK,
        ),
    ]
}

#[test]
fn every_model_exchange_function_in_every_state_answers_as_the_standard_table_says() {
    // Per state: (some function allowed, some function refused), so no state is checked only
    // one way.
    let mut both_ways = vec![(false, false); ME_ALL.len()];
    for (function, allowed, call, answer) in me_table() {
        for (index, &state) in ME_ALL.iter().enumerate() {
            let fmu = me_instance_in(state);
            let status = call(&fmu);
            if allowed.contains(&state) {
                assert_eq!(
                    status,
                    answer,
                    "{function} in {state:?}: {:?}",
                    fmu.records()
                );
            } else {
                assert_eq!(status, fmi2Error, "{function} in {state:?} must be refused");
                let errors = fmu.records_with(fmi2Error);
                assert!(
                    errors.iter().any(|r| r.message.contains(function)),
                    "{function} in {state:?}: the log must name the function: {errors:?}"
                );
            }
            if allowed.contains(&state) {
                both_ways[index].0 = true;
            } else {
                both_ways[index].1 = true;
            }
        }
    }
    for (state, (some_allowed, some_refused)) in ME_ALL.iter().zip(both_ways) {
        assert!(
            some_allowed && some_refused,
            "{state:?}: allowed {some_allowed}, refused {some_refused}"
        );
    }
}

/// The two capabilities this FMU does not declare are refused in every state, but for two
/// reasons: where the standard's table allows the call, for the capability itself (its message
/// says which attribute is false); where it does not, for the state. The states are the table's
/// (FMI 2.0, 4.2.4): fmi2SetRealInputDerivatives in Instantiated, Initialization Mode and Step
/// Complete; fmi2GetRealOutputDerivatives in Step Complete, Step Failed, Terminated and Error.
#[test]
fn an_undeclared_capability_is_refused_for_itself_in_the_states_the_table_allows_it() {
    let derivative_calls: [(&str, &[S], &str, Call); 2] = [
        (
            "fmi2SetRealInputDerivatives",
            &[Instantiated, InitializationMode, StepComplete],
            "canInterpolateInputs = false",
            set_x_ref_derivative,
        ),
        (
            "fmi2GetRealOutputDerivatives",
            &[StepComplete, StepFailed, Terminated, Error],
            "maxOutputDerivativeOrder = 0",
            get_f_derivative,
        ),
    ];
    for (function, allowed, capability, call) in derivative_calls {
        for &state in ALL {
            let fmu = instance_in(state);
            assert_eq!(call(&fmu), fmi2Error, "{function} in {state:?}");
            let errors = fmu.records_with(fmi2Error);
            let said = |what: &str| errors.iter().any(|r| r.message.contains(what));
            if allowed.contains(&state) {
                assert!(
                    said(capability) && !said("not allowed in state"),
                    "{function} in {state:?} must be refused for {capability}: {errors:?}"
                );
            } else {
                assert!(
                    said("not allowed in state") && !said(capability),
                    "{function} in {state:?} must be refused for the state: {errors:?}"
                );
            }
        }
    }
}
