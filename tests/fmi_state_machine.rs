//! The FMI 2.0 Co-Simulation state machine (FMI 2.0.4, 4.2.4) and the fault rule: a refused call
//! returns fmi2Error, logs a message naming the function, changes nothing, and leaves the
//! instance in the Error state, from which only fmi2Reset and fmi2FreeInstance lead out. And the
//! logging contract: the importer's callback, its componentEnvironment, the XML's categories,
//! "%s" as format, `#` doubled, fmi2SetDebugLogging.

mod common;
use common::*;
use std::ffi::CString;

/// Every record of `fmu` follows the logging contract.
fn assert_log_contract(fmu: &Fmu) {
    let categories = fmu.model.log_categories();
    for r in fmu.records() {
        assert_eq!(r.format, "%s", "{r:?}");
        assert_eq!(r.instance, fmu.name, "{r:?}");
        assert!(
            categories.contains(&r.category),
            "category {} is not in the XML's LogCategories: {r:?}",
            r.category
        );
        assert!(
            !r.message.replace("##", "").contains('#'),
            "a lone # in {r:?}"
        );
    }
}

/// Runs `provoke` on a fresh instance and checks it is refused, and logged naming `function`.
fn refused(model: Model, function: &str, provoke: impl Fn(&Fmu) -> fmi2Status) {
    let fmu = Fmu::new(model);
    fmu.clear_log();
    let status = provoke(&fmu);
    assert_eq!(
        status,
        fmi2Error,
        "{model:?}: {function} must be refused; log {:?}",
        fmu.records()
    );
    fmu.assert_error_logged(function);
    assert_log_contract(&fmu);
}

fn to_init(f: &Fmu) {
    assert_eq!(f.setup(0.0, None), fmi2OK);
    assert_eq!(f.enter_init(), fmi2OK);
}

/// The last output of a model that has no start value (calculated): `E` of the plants, `F` of
/// the controller.
fn calculated_output(model: Model) -> Option<String> {
    let variables = model.variables().into_iter().rev();
    let mut outputs = variables.filter(|v| v.causality == "output" && v.start.is_none());
    outputs.next().map(|v| v.name)
}

/// The model's first fixed parameter (`M` of the cart-pole FMUs), if it has one.
fn fixed_parameter(model: Model) -> Option<String> {
    let mut fixed = (model.variables().into_iter())
        .filter(|v| v.causality == "parameter" && v.variability == "fixed");
    fixed.next().map(|v| v.name)
}

#[test]
fn calls_out_of_order_are_refused_and_named() {
    for model in MODELS {
        refused(model, "fmi2DoStep", |f| f.do_step(0.0, 0.01));
        refused(model, "fmi2GetReal", |f| f.get_reals(&[0]).0);
        refused(model, "fmi2ExitInitializationMode", |f| f.exit_init());
        refused(model, "fmi2Terminate", |f| f.terminate());
        refused(model, "fmi2EnterInitializationMode", |f| {
            to_init(f);
            f.enter_init()
        });
        refused(model, "fmi2SetupExperiment", |f| {
            to_init(f);
            f.setup(0.0, None)
        });
        refused(model, "fmi2SetupExperiment", |f| {
            f.initialize();
            f.setup(0.0, None)
        });
        refused(model, "fmi2DoStep", |f| {
            to_init(f);
            f.do_step(0.0, 0.01)
        });
        refused(model, "fmi2Terminate", |f| {
            f.initialize();
            assert_eq!(f.terminate(), fmi2OK);
            f.terminate()
        });
        refused(model, "fmi2DoStep", |f| {
            f.initialize();
            assert_eq!(f.terminate(), fmi2OK);
            f.do_step(0.0, 0.01)
        });
        if let Some(output) = calculated_output(model) {
            // A calculated output, in every state where fmi2SetReal is allowed at all.
            let output = output.as_str();
            refused(model, "fmi2SetReal", |f| f.set(output, 1.0));
            refused(model, "fmi2SetReal", |f| {
                to_init(f);
                f.set(output, 1.0)
            });
            refused(model, "fmi2SetReal", |f| {
                f.initialize();
                f.set(output, 1.0)
            });
        }
        if let Some(parameter) = fixed_parameter(model) {
            // A fixed parameter after initialization, refused with a message naming it.
            let parameter = parameter.as_str();
            refused(model, "fmi2SetReal", |f| {
                f.initialize();
                f.set(parameter, 1.0)
            });
            let fmu = Fmu::new(model);
            fmu.initialize();
            assert_eq!(fmu.set(parameter, 2.0), fmi2Error);
            assert!(
                fmu.records_with(fmi2Error)
                    .iter()
                    .any(|r| names_word(&r.message, parameter)),
                "{:?}",
                fmu.records()
            );
        }
    }
    // Every cart-pole FMU has both (M and its calculated outputs).
    for model in PENDULUM_MODELS {
        assert_eq!(fixed_parameter(model).as_deref(), Some("M"));
        assert!(calculated_output(model).is_some(), "{model:?}");
    }
    // Outputs with initial="exact" are start values: settable up to Initialization Mode, not after.
    for model in [Model::InvertedPendulum, Model::InvertedPendulumLqr] {
        refused(model, "fmi2SetReal", |f| {
            f.initialize();
            f.set("theta", 0.2)
        });
    }
    refused(Model::InvertedPendulum, "fmi2SetReal", |f| {
        f.initialize();
        f.set("h", 0.01)
    });
    for output in ["K_x", "F"] {
        refused(Model::InvertedPendulumLqr, "fmi2SetReal", |f| {
            f.set(output, 0.2)
        });
    }
}

#[test]
fn what_may_be_set_when() {
    // Parameters and exact outputs before and in Initialization Mode; inputs always (FMI 2.0.4,
    // 2.2.7 and 4.2.4).
    let fmu = Fmu::new(Model::InvertedPendulum);
    assert_eq!(fmu.set("theta", 0.3), fmi2OK);
    assert_eq!(
        fmu.set("F", 1.0),
        fmi2OK,
        "an input set before Initialization Mode is its start value"
    );
    assert_eq!(fmu.set("M", 0.6), fmi2OK);
    to_init(&fmu);
    assert_eq!(fmu.get("F"), 1.0);
    assert_eq!(fmu.get("theta"), 0.3);
    assert_eq!(fmu.get("M"), 0.6);
    assert_eq!(
        fmu.set("x", 0.5),
        fmi2OK,
        "exact outputs may be set in Initialization Mode"
    );
    assert_eq!(
        fmu.set("l", 0.4),
        fmi2OK,
        "fixed parameters may be set in Initialization Mode"
    );
    assert_eq!(fmu.exit_init(), fmi2OK);
    assert_eq!(fmu.state(), [0.5, 0.0, 0.3, 0.0]);
    assert_eq!(fmu.get("l"), 0.4);
    assert_eq!(
        fmu.set("F", -1.0),
        fmi2OK,
        "inputs may be set in Step Complete"
    );
    assert_eq!(fmu.get("F"), -1.0);
    assert_eq!(fmu.do_step(0.0, 0.01), fmi2OK);
    assert!(
        fmu.records_with(fmi2Error).is_empty(),
        "{:?}",
        fmu.records()
    );
    assert_log_contract(&fmu);
}

#[test]
fn setup_experiment_checks_its_arguments() {
    refused(Model::InvertedPendulum, "fmi2SetupExperiment", |f| {
        f.setup(1.0, Some(0.5))
    });
    refused(Model::InvertedPendulum, "fmi2SetupExperiment", |f| {
        f.setup(f64::NAN, None)
    });
    refused(Model::InvertedPendulum, "fmi2SetupExperiment", |f| {
        f.setup(0.0, Some(f64::INFINITY))
    });
    // stopTime == startTime is a legal (empty) experiment.
    let fmu = Fmu::new(Model::InvertedPendulum);
    assert_eq!(fmu.setup(2.0, Some(2.0)), fmi2OK);
    // fmi2SetupExperiment is optional: the start time is then 0.
    let fmu = Fmu::new(Model::InvertedPendulum);
    assert_eq!(fmu.enter_init(), fmi2OK);
    assert_eq!(fmu.exit_init(), fmi2OK);
    assert_eq!(fmu.do_step(0.0, 0.5), fmi2OK);
    assert_eq!(fmu.real_status(fmi2LastSuccessfulTime), (fmi2OK, 0.5));
}

/// After an error only fmi2Reset and fmi2FreeInstance help; fmi2Reset gives back the start values.
#[test]
fn error_state_and_reset() {
    for model in MODELS {
        let fmu = Fmu::new(model);
        let vars: Vec<_> = model
            .variables()
            .into_iter()
            .filter(|v| v.var_type == VarType::Real)
            .collect();
        // Change every start value that may be changed before initialization.
        let mut changes = Vec::new();
        for v in vars.iter().filter(|v| v.var_type == VarType::Real) {
            if let Some(start) = v.start_number() {
                // Keep the parameters valid: scale up positive ones, shift the zero ones.
                let new = if start > 0.0 {
                    start * 1.5
                } else {
                    start + 0.25
                };
                changes.push((v.value_reference, new));
            }
        }
        assert_eq!(
            fmu.set_reals(&changes),
            fmi2OK,
            "{model:?}: {:?}",
            fmu.records()
        );
        fmu.initialize();
        assert_eq!(
            fmu.do_step(0.0, 0.1),
            fmi2OK,
            "{model:?}: {:?}",
            fmu.records()
        );
        // An error: a clearly wrong communication point.
        assert_eq!(fmu.do_step(5.0, 0.1), fmi2Error);
        fmu.assert_error_logged("fmi2DoStep");
        // Nothing but reset/free works now.
        fmu.clear_log();
        assert_eq!(
            fmu.do_step(0.1, 0.1),
            fmi2Error,
            "{model:?}: DoStep in Error"
        );
        assert_eq!(
            fmu.setup(0.0, None),
            fmi2Error,
            "{model:?}: SetupExperiment in Error"
        );
        assert_eq!(
            fmu.enter_init(),
            fmi2Error,
            "{model:?}: EnterInitializationMode in Error"
        );
        assert_eq!(
            fmu.exit_init(),
            fmi2Error,
            "{model:?}: ExitInitializationMode in Error"
        );
        assert_eq!(fmu.terminate(), fmi2Error, "{model:?}: Terminate in Error");
        // An input where the model has one (else any Real: no variable may be set in Error).
        let input = (vars.iter().find(|v| v.causality == "input"))
            .or_else(|| vars.iter().find(|v| v.var_type == VarType::Real))
            .expect("a Real variable");
        assert_eq!(
            fmu.set_reals(&[(input.value_reference, 1.0)]),
            fmi2Error,
            "{model:?}: SetReal in Error"
        );
        for function in [
            "fmi2DoStep",
            "fmi2SetupExperiment",
            "fmi2EnterInitializationMode",
            "fmi2ExitInitializationMode",
            "fmi2Terminate",
            "fmi2SetReal",
        ] {
            fmu.assert_error_logged(function);
        }
        // Reset: back to Instantiated with every start value.
        assert_eq!(fmu.reset(), fmi2OK, "{model:?}: {:?}", fmu.records());
        assert_eq!(fmu.setup(0.0, None), fmi2OK);
        assert_eq!(fmu.enter_init(), fmi2OK);
        for v in vars.iter().filter(|v| v.var_type != VarType::String) {
            let (status, value) = fmu.get_number(v);
            assert_eq!(status, fmi2OK, "{model:?} {}", v.name);
            if let Some(start) = v.start_number() {
                assert_eq!(value, start, "{model:?} {} after fmi2Reset", v.name);
            }
        }
        assert_eq!(fmu.exit_init(), fmi2OK);
        assert_eq!(fmu.real_status(fmi2LastSuccessfulTime), (fmi2OK, 0.0));
        // The time was reset too: a step from 0 is accepted, one from 0.1 is not.
        assert_eq!(
            fmu.do_step(0.0, 0.1),
            fmi2OK,
            "{model:?}: {:?}",
            fmu.records()
        );
        assert_eq!(fmu.terminate(), fmi2OK);
        // Reset from Terminated, then a whole run again.
        assert_eq!(fmu.reset(), fmi2OK);
        fmu.initialize();
        fmu.run(0.0, 0.05, 4);
        assert_log_contract(&fmu);
    }
}

/// fmi2Reset is allowed in every state, Instantiated and Initialization Mode included.
#[test]
fn reset_from_every_state() {
    let fmu = Fmu::new(Model::LqrController);
    assert_eq!(fmu.reset(), fmi2OK, "from Instantiated");
    to_init(&fmu);
    assert_eq!(fmu.set("q_x", 5.0), fmi2OK);
    assert_eq!(fmu.reset(), fmi2OK, "from Initialization Mode");
    to_init(&fmu);
    assert_eq!(fmu.get("q_x"), 1.0, "q_x is back at its start value");
    assert_eq!(fmu.exit_init(), fmi2OK);
    assert_eq!(fmu.reset(), fmi2OK, "from Step Complete");
    fmu.initialize();
    assert_eq!(fmu.terminate(), fmi2OK);
    assert_eq!(fmu.reset(), fmi2OK, "from Terminated");
    assert!(
        fmu.records_with(fmi2Error).is_empty(),
        "{:?}",
        fmu.records()
    );
}

/// A plant run after fmi2Reset equals a run of a new instance (nothing survives a reset).
#[test]
fn reset_run_equals_fresh_run() {
    let reference = Fmu::new(Model::InvertedPendulumLqr);
    reference.initialize();
    reference.run(0.0, 0.01, 50);
    let expected = reference.state();

    let fmu = Fmu::new(Model::InvertedPendulumLqr);
    assert_eq!(
        fmu.set_reals(&[(fmu.model.vr("q_x"), 7.0), (fmu.model.vr("theta"), 0.2)]),
        fmi2OK
    );
    fmu.initialize();
    assert_eq!(fmu.set("F_disturbance", 3.0), fmi2OK);
    fmu.run(0.0, 0.01, 20);
    assert_eq!(fmu.reset(), fmi2OK);
    fmu.initialize();
    fmu.run(0.0, 0.01, 50);
    assert_eq!(fmu.state(), expected);
}

#[test]
fn null_component_and_null_arrays() {
    let api = api();
    let null = std::ptr::null_mut();
    let vr = [0u32];
    let mut value = [0.0f64];
    // SAFETY: NULL component: every function must refuse it without touching anything.
    unsafe {
        (api.fmi2FreeInstance)(null); // harmless
        assert_eq!(
            (api.fmi2SetDebugLogging)(null, fmi2True, 0, std::ptr::null()),
            fmi2Error
        );
        assert_eq!(
            (api.fmi2SetupExperiment)(null, fmi2False, 0.0, 0.0, fmi2False, 0.0),
            fmi2Error
        );
        assert_eq!((api.fmi2EnterInitializationMode)(null), fmi2Error);
        assert_eq!((api.fmi2ExitInitializationMode)(null), fmi2Error);
        assert_eq!((api.fmi2Terminate)(null), fmi2Error);
        assert_eq!((api.fmi2Reset)(null), fmi2Error);
        assert_eq!(
            (api.fmi2GetReal)(null, vr.as_ptr(), 1, value.as_mut_ptr()),
            fmi2Error
        );
        assert_eq!(
            (api.fmi2SetReal)(null, vr.as_ptr(), 1, value.as_ptr()),
            fmi2Error
        );
        assert_eq!(
            (api.fmi2GetInteger)(null, vr.as_ptr(), 0, std::ptr::null_mut()),
            fmi2Error
        );
        assert_eq!(
            (api.fmi2SetBoolean)(null, vr.as_ptr(), 0, std::ptr::null()),
            fmi2Error
        );
        assert_eq!((api.fmi2DoStep)(null, 0.0, 0.01, fmi2True), fmi2Error);
        assert_eq!((api.fmi2CancelStep)(null), fmi2Error);
        assert_eq!(
            (api.fmi2GetRealStatus)(null, fmi2LastSuccessfulTime, value.as_mut_ptr()),
            fmi2Error
        );
        let mut b = 0;
        assert_eq!(
            (api.fmi2GetBooleanStatus)(null, fmi2Terminated, &mut b),
            fmi2Error
        );
        let mut state: fmi2FMUstate = std::ptr::null_mut();
        assert_eq!((api.fmi2GetFMUstate)(null, &mut state), fmi2Error);
    }
    assert!(stray_records().is_empty(), "{:?}", stray_records());

    for model in MODELS {
        let fmu = Fmu::new(model);
        to_init(&fmu);
        let c = fmu.c;
        // SAFETY: `c` is live; with nvr = 0 nothing is read or written.
        unsafe {
            assert_eq!(
                (api.fmi2GetReal)(c, std::ptr::null(), 0, std::ptr::null_mut()),
                fmi2OK
            );
            assert_eq!(
                (api.fmi2SetReal)(c, std::ptr::null(), 0, std::ptr::null()),
                fmi2OK
            );
            assert_eq!(
                (api.fmi2SetDebugLogging)(c, fmi2False, 0, std::ptr::null()),
                fmi2OK
            );
        }
        assert!(
            fmu.records_with(fmi2Error).is_empty(),
            "{:?}",
            fmu.records()
        );
        // Two Real variables with start values (`M`, `m` of the cart-pole FMUs).
        let started: Vec<(u32, f64)> = (model.variables().iter())
            .filter(|v| v.var_type == VarType::Real)
            .filter_map(|v| Some((v.value_reference, v.start_number()?)))
            .take(2)
            .collect();
        let vr = [started[0].0, started[1].0];
        let starts = [started[0].1, started[1].1];
        type Call = (&'static str, Box<dyn Fn(fmi2Component) -> fmi2Status>);
        let calls: Vec<Call> = vec![
            (
                "fmi2GetReal",
                // SAFETY: `c` is live; one array is NULL with nvr = 2 (what is tested), the other holds 2 elements.
                Box::new(|c| unsafe {
                    (api.fmi2GetReal)(c, std::ptr::null(), 2, [0.0; 2].as_mut_ptr())
                }),
            ),
            (
                "fmi2GetReal",
                // SAFETY: `c` is live; one array is NULL with nvr = 2 (what is tested), the other holds 2 elements.
                Box::new(move |c| unsafe {
                    (api.fmi2GetReal)(c, vr.as_ptr(), 2, std::ptr::null_mut())
                }),
            ),
            (
                "fmi2SetReal",
                // SAFETY: `c` is live; one array is NULL with nvr = 2 (what is tested), the other holds 2 elements.
                Box::new(|c| unsafe {
                    (api.fmi2SetReal)(c, std::ptr::null(), 2, [0.5; 2].as_ptr())
                }),
            ),
            (
                "fmi2SetReal",
                // SAFETY: `c` is live; one array is NULL with nvr = 2 (what is tested), the other holds 2 elements.
                Box::new(move |c| unsafe {
                    (api.fmi2SetReal)(c, vr.as_ptr(), 2, std::ptr::null())
                }),
            ),
            (
                "fmi2SetDebugLogging",
                // SAFETY: `c` is live; one array is NULL with nvr = 2 (what is tested), the other holds 2 elements.
                Box::new(|c| unsafe {
                    (api.fmi2SetDebugLogging)(c, fmi2True, 2, std::ptr::null())
                }),
            ),
        ];
        for (function, call) in &calls {
            let fmu = Fmu::new(model);
            to_init(&fmu);
            assert_eq!(
                call(fmu.c),
                fmi2Error,
                "{model:?} {function} with a NULL array"
            );
            fmu.assert_error_logged(function);
            // Nothing was set.
            assert_eq!(fmu.reset(), fmi2OK);
            to_init(&fmu);
            let (status, values) = fmu.get_reals(&vr);
            assert_eq!(status, fmi2OK);
            assert_eq!(values, starts, "{model:?}: {vr:?} keep their start values");
        }
    }
}

#[test]
fn unknown_value_references() {
    for model in MODELS {
        let n = model.variables().len() as u32;
        for bad in [n, n + 1, 999, u32::MAX] {
            refused(model, "fmi2GetReal", |f| {
                to_init(f);
                f.get_reals(&[0, bad]).0
            });
            refused(model, "fmi2SetReal", |f| f.set_reals(&[(bad, 1.0)]));
        }
        let fmu = Fmu::new(model);
        to_init(&fmu);
        assert_eq!(fmu.get_reals(&[999]).0, fmi2Error);
        assert!(
            fmu.records_with(fmi2Error)
                .iter()
                .any(|r| r.message.contains("999")),
            "{:?}",
            fmu.records()
        );
    }
}

/// A refused fmi2SetReal changes nothing, not even the valid values before the bad one.
///
/// What is checked: the call is refused, the instance is then in the Error state, and
/// fmi2GetReal (which the standard allows in the Error state, for diagnosis) still reads the old
/// values of all variables of the call. For inputs set in Step Complete the same is checked there.
#[test]
fn refused_set_real_changes_nothing() {
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        // Before initialization: [x = 5 (valid), theta = bad].
        let fmu = Fmu::new(Model::InvertedPendulum);
        let (x, theta) = (fmu.model.vr("x"), fmu.model.vr("theta"));
        assert_eq!(
            fmu.set_reals(&[(x, 5.0), (theta, bad)]),
            fmi2Error,
            "theta = {bad}"
        );
        let errors = fmu.assert_error_logged("fmi2SetReal");
        assert!(
            errors.iter().any(|r| names_word(&r.message, "theta")),
            "{errors:?}"
        );
        let (_, values) = fmu.get_reals(&[x, theta]);
        assert_eq!(
            values,
            [0.0, 0.1],
            "theta = {bad}: x and theta keep their start values"
        );
        assert_log_contract(&fmu);

        // Step Complete, inputs: [F_disturbance = 1 (valid), x_ref = bad].
        let fmu = Fmu::new(Model::InvertedPendulumLqr);
        fmu.initialize();
        let (d, xr) = (fmu.model.vr("F_disturbance"), fmu.model.vr("x_ref"));
        assert_eq!(fmu.set_reals(&[(d, 1.0), (xr, bad)]), fmi2Error);
        fmu.assert_error_logged("fmi2SetReal");
        let (_, values) = fmu.get_reals(&[d, xr]);
        assert_eq!(
            values,
            [0.0, 0.0],
            "x_ref = {bad}: F_disturbance was not applied"
        );

        // A parameter in Initialization Mode.
        let fmu = Fmu::new(Model::LqrController);
        to_init(&fmu);
        assert_eq!(
            fmu.set_reals(&[(fmu.model.vr("q_x"), 2.0), (fmu.model.vr("r"), bad)]),
            fmi2Error
        );
        let (_, values) = fmu.get_reals(&[fmu.model.vr("q_x"), fmu.model.vr("r")]);
        assert_eq!(values, [1.0, 1.0]);
    }
    // [valid, unknown reference] and [valid, not settable now].
    let fmu = Fmu::new(Model::InvertedPendulum);
    let x = fmu.model.vr("x");
    assert_eq!(fmu.set_reals(&[(x, 5.0), (12345, 1.0)]), fmi2Error);
    assert_eq!(fmu.get_reals(&[x]).1, [0.0]);
    let fmu = Fmu::new(Model::InvertedPendulum);
    fmu.initialize();
    let (f, e) = (fmu.model.vr("F"), fmu.model.vr("E"));
    assert_eq!(fmu.set_reals(&[(f, 2.0), (e, 1.0)]), fmi2Error);
    assert_eq!(fmu.get_reals(&[f]).1, [0.0], "F was not applied");
}

// ----------------------------------------------------------------------------------------------
// Logging.

#[test]
fn messages_reach_the_right_environment_with_the_instance_name() {
    let a = Fmu::with(Model::InvertedPendulum, "first instance", false);
    let b = Fmu::with(Model::InvertedPendulum, "second instance", false);
    assert_eq!(a.do_step(0.0, 0.1), fmi2Error);
    assert_eq!(b.get_reals(&[0]).0, fmi2Error);
    assert_eq!(b.terminate(), fmi2Error);
    let (ra, rb) = (a.records(), b.records());
    assert_eq!(ra.len(), 1, "{ra:?}");
    assert!(ra[0].message.contains("fmi2DoStep"));
    assert_eq!(rb.len(), 2, "{rb:?}");
    assert!(
        rb[0].message.contains("fmi2GetReal") && rb[1].message.contains("fmi2Terminate"),
        "{rb:?}"
    );
    for r in ra.iter().chain(&rb) {
        assert_eq!(r.status, fmi2Error);
        assert_eq!(r.category, "logStatusError");
    }
    assert_log_contract(&a);
    assert_log_contract(&b);
    assert!(stray_records().is_empty(), "{:?}", stray_records());
}

#[test]
fn hash_is_doubled_and_percent_is_not_interpreted() {
    // The only messages that can carry text chosen by the importer: an unknown log category
    // (fmi2SetDebugLogging) and an unknown GUID (fmi2Instantiate).
    let fmu = Fmu::new(Model::LqrController);
    assert_eq!(
        fmu.set_debug_logging(true, &["no#such#category %s %n %d"]),
        fmi2Error
    );
    let errors = fmu.assert_error_logged("fmi2SetDebugLogging");
    assert!(
        errors
            .iter()
            .any(|r| r.message.contains("no##such##category %s %n %d")),
        "# doubled, % passed through verbatim: {errors:?}"
    );
    assert_log_contract(&fmu);

    let probe = instantiate_raw(
        Some("hash"),
        fmi2CoSimulation,
        Some("{#r1#-not-a-guid}"),
        None,
        true,
        false,
    );
    assert!(probe.c.is_null());
    let records = probe.log.records();
    assert!(
        records
            .iter()
            .any(|r| r.message.contains("{##r1##-not-a-guid}")),
        "{records:?}"
    );
    assert!(
        records
            .iter()
            .all(|r| !r.message.replace("##", "").contains('#')),
        "{records:?}"
    );
}

#[test]
fn set_debug_logging_switches_categories() {
    let fmu = Fmu::with(Model::InvertedPendulum, "switchable", false);
    fmu.initialize();
    assert!(
        fmu.records().is_empty(),
        "loggingOn = false: no call trace, got {:?}",
        fmu.records()
    );

    // Unknown category: refused (and the instance is in the Error state).
    refused(Model::InvertedPendulum, "fmi2SetDebugLogging", |f| {
        f.set_debug_logging(true, &["logEverything"])
    });
    let probe = Fmu::new(Model::InvertedPendulum);
    assert_eq!(
        probe.set_debug_logging(true, &["logCalls", "bogus"]),
        fmi2Error
    );
    assert!(
        probe
            .records_with(fmi2Error)
            .iter()
            .any(|r| r.message.contains("bogus")),
        "{:?}",
        probe.records()
    );

    // logCalls on: calls are traced, with status fmi2OK.
    assert_eq!(fmu.set_debug_logging(true, &["logCalls"]), fmi2OK);
    fmu.clear_log();
    assert_eq!(fmu.set("F", 0.5), fmi2OK);
    assert_eq!(fmu.do_step(0.0, 0.01), fmi2OK);
    let traces = fmu.records();
    assert!(
        traces.iter().any(|r| r.message.contains("fmi2DoStep")),
        "{traces:?}"
    );
    assert!(
        traces.iter().any(|r| r.message.contains("fmi2SetReal")),
        "{traces:?}"
    );
    assert!(
        traces
            .iter()
            .all(|r| r.category == "logCalls" && r.status == fmi2OK),
        "{traces:?}"
    );
    assert_log_contract(&fmu);

    // logCalls off again: silence.
    assert_eq!(fmu.set_debug_logging(false, &["logCalls"]), fmi2OK);
    fmu.clear_log();
    assert_eq!(fmu.do_step(0.01, 0.01), fmi2OK);
    assert!(fmu.records().is_empty(), "{:?}", fmu.records());

    // Errors switched off: still refused, but not logged.
    assert_eq!(fmu.set_debug_logging(false, &["logStatusError"]), fmi2OK);
    assert_eq!(fmu.do_step(99.0, 0.01), fmi2Error);
    assert!(
        fmu.records().is_empty(),
        "logStatusError is off: {:?}",
        fmu.records()
    );

    // nCategories = 0 switches every category.
    let all = Fmu::new(Model::InvertedPendulum);
    assert_eq!(all.set_debug_logging(true, &[]), fmi2OK);
    all.clear_log();
    assert_eq!(all.setup(0.0, None), fmi2OK);
    assert!(
        all.records()
            .iter()
            .any(|r| r.category == "logCalls" && r.message.contains("fmi2SetupExperiment")),
        "{:?}",
        all.records()
    );
    assert_eq!(all.set_debug_logging(false, &[]), fmi2OK);
    all.clear_log();
    assert_eq!(all.do_step(0.0, 0.01), fmi2Error);
    assert!(
        all.records().is_empty(),
        "every category off: {:?}",
        all.records()
    );
}

/// The category names the XML declares are accepted one by one by fmi2SetDebugLogging.
#[test]
fn every_declared_category_is_accepted() {
    for model in MODELS {
        let fmu = Fmu::new(model);
        for category in model.log_categories() {
            assert_eq!(
                fmu.set_debug_logging(true, &[category.as_str()]),
                fmi2OK,
                "{model:?} {category}"
            );
        }
        // A NULL entry in the list is refused, not dereferenced.
        let name = CString::new("logCalls").expect("name");
        let list = [name.as_ptr(), std::ptr::null()];
        // SAFETY: `fmu.c` is live; the list holds 2 entries, the second NULL (what is tested).
        let status = unsafe { (api().fmi2SetDebugLogging)(fmu.c, fmi2True, 2, list.as_ptr()) };
        assert_eq!(status, fmi2Error, "{model:?}: NULL category name");
    }
}

/// Values set within range can still overflow what is computed from them: the energy of a cart at
/// 1e200 m/s. Such a value is refused, never reported with fmi2OK (found by fuzzing).
#[test]
fn an_output_that_overflows_is_an_error_not_an_ok_infinity() {
    let fmu = Fmu::new(Model::InvertedPendulum);
    assert_eq!(fmu.setup(0.0, None), fmi2OK);
    assert_eq!(fmu.enter_init(), fmi2OK);
    assert_eq!(fmu.set("x_dot", 1e200), fmi2OK);
    let (status, _) = fmu.get_reals(&[fmu.model.vr("E")]);
    assert_eq!(status, fmi2Error);
    assert!(fmu
        .records_with(fmi2Error)
        .iter()
        .any(|r| r.message.contains("fmi2GetReal") && r.message.contains("E = inf")));
    // The state itself is still readable, and finite.
    assert_eq!(fmu.get("x_dot"), 1e200);
}

/// `fmi2GetReal(time)` and `fmi2DoStep`'s times agree, in every Co-Simulation state where
/// fmi2GetReal is allowed: Initialization Mode (the start time), Step Complete, Step Failed (the
/// last successful time), Terminated and Error.
#[test]
fn get_real_of_time_is_the_instances_time_in_co_simulation() {
    for model in MODELS {
        let fmu = Fmu::new(model);
        let time = |f: &Fmu| f.get("time");
        assert_eq!(fmu.setup(0.25, Some(10.0)), fmi2OK);
        assert_eq!(fmu.enter_init(), fmi2OK);
        assert_eq!(time(&fmu), 0.25, "{model:?}: Initialization Mode");
        assert_eq!(fmu.exit_init(), fmi2OK);
        assert_eq!(time(&fmu), 0.25, "{model:?}: after initialization");
        let t = fmu.run(0.25, 0.1, 3);
        assert_eq!(time(&fmu), t, "{model:?}: Step Complete");
        assert_eq!(fmu.do_step(t, 0.0625), fmi2OK);
        assert_eq!(time(&fmu), t + 0.0625, "{model:?}: a step of another size");
        // Read with other variables, in one call.
        let (status, values) = fmu.get_reals(&[model.vr("x"), model.vr("time")]);
        assert_eq!((status, values[1]), (fmi2OK, t + 0.0625), "{model:?}");
        assert_eq!(fmu.terminate(), fmi2OK);
        assert_eq!(time(&fmu), t + 0.0625, "{model:?}: Terminated");
        // A refused call puts the instance into Error: the time is still readable, unchanged.
        assert_eq!(fmu.do_step(t + 0.0625, 0.1), fmi2Error);
        assert_eq!(time(&fmu), t + 0.0625, "{model:?}: Error");
        // After fmi2Reset the start time is 0 again.
        assert_eq!(fmu.reset(), fmi2OK);
        assert_eq!(fmu.setup(0.0, None), fmi2OK);
        assert_eq!(fmu.enter_init(), fmi2OK);
        assert_eq!(time(&fmu), 0.0, "{model:?}: after reset");
    }
    // Step Failed (figure 8 diverges): the time is the last successful time.
    let fmu = Fmu::new(Model::InvertedPendulumLqr);
    assert_eq!(fmu.set("theta", 1.5), fmi2OK);
    assert_eq!(fmu.set("x", 0.0), fmi2OK);
    assert_eq!(fmu.set("x_dot", 0.0), fmi2OK);
    fmu.initialize();
    let mut t = 0.0;
    while fmu.do_step(t, 0.01) == fmi2OK {
        t += 0.01;
        assert!(t < 10.0, "figure 8 did not diverge");
    }
    let (status, last) = fmu.real_status(fmi2LastSuccessfulTime);
    assert_eq!(status, fmi2OK);
    assert!(last >= t && last < t + 0.01, "{last} in the step from {t}");
    assert_eq!(fmu.get("time"), last, "Step Failed");
}

/// Brings a fresh instance into a state.
type Reach = fn(&Fmu);

/// fmi2SetReal on the independent variable is refused in every state where fmi2SetReal is
/// allowed, with fmi2Error and a message that says why, and changes nothing (not even the other
/// variables of the call).
#[test]
fn set_real_of_time_is_refused_and_changes_nothing() {
    let reach: [(&str, Reach); 3] = [
        ("Instantiated", |_| {}),
        ("Initialization Mode", |f| {
            assert_eq!(f.setup(0.5, None), fmi2OK);
            assert_eq!(f.enter_init(), fmi2OK);
        }),
        ("Step Complete", |f| {
            f.initialize_at(0.5, None);
            f.run(0.5, 0.1, 1);
        }),
    ];
    for model in PENDULUM_MODELS {
        assert!(model.variables().iter().any(|v| v.causality == "input"));
    }
    for model in MODELS {
        // The last input, if any: `F` of the plant, `x_ref` of the controller, `F_disturbance`
        // of the loop; set with time in one call.
        let input = (model.variables().into_iter().rev())
            .find(|v| v.causality == "input")
            .map(|v| v.name);
        let read: Vec<&str> = ["time"].into_iter().chain(input.as_deref()).collect();
        let batch: Vec<(u32, f64)> = (input.iter().map(|i| (model.vr(i), 0.75)))
            .chain([(model.vr("time"), 3.0)])
            .collect();
        for (state, to) in reach {
            let fmu = Fmu::new(model);
            to(&fmu);
            let before = (state != "Instantiated").then(|| fmu.get_all(&read));
            fmu.clear_log();
            let status = fmu.set_reals(&batch);
            assert_eq!(status, fmi2Error, "{model:?} in {state}");
            let errors = fmu.assert_error_logged("fmi2SetReal");
            assert!(
                errors.iter().any(|r| r.message.contains(
                    "time is the independent variable (causality independent): it cannot be set with fmi2SetReal"
                )),
                "{model:?} in {state}: {errors:?}"
            );
            if let Some(before) = before {
                assert_eq!(fmu.get_all(&read), before, "{model:?} in {state}");
            }
            // Alone, too.
            assert_eq!(fmu.reset(), fmi2OK);
            to(&fmu);
            assert_eq!(fmu.set("time", 3.0), fmi2Error, "{model:?} in {state}");
        }
    }
}

/// ∂/∂time through fmi2GetDirectionalDerivative in Co-Simulation: the controller's gains and
/// force follow the finite-horizon table's slope (the same value as in Model Exchange, checked
/// against differences there), and nothing depends on time under an infinite horizon.
#[test]
fn directional_derivatives_with_respect_to_time_in_co_simulation() {
    let partial = |fmu: &Fmu, unknown: &str| {
        let (status, out) = fmu.partials(&[unknown], "time");
        assert_eq!(status, fmi2OK, "d{unknown}/dt: {:?}", fmu.records());
        out[0]
    };
    // A controller at `t`, reached in one step from 0.
    let controller_at = |horizon: f64, t: f64| {
        let fmu = Fmu::new(Model::LqrController);
        for (name, value) in [
            ("horizon", horizon),
            ("h_riccati", 0.01),
            ("x", 0.3),
            ("theta", -0.1),
        ] {
            assert_eq!(fmu.set(name, value), fmi2OK);
        }
        fmu.initialize();
        assert_eq!(fmu.do_step(0.0, t), fmi2OK);
        fmu
    };
    for horizon in [0.0, 2.0] {
        let t = 0.123_456_7; // between two grid points of the gain table
        let eps = 1e-4;
        // A forward difference over a shorter interval of the same grid cell: the table is
        // linear there, so the slope is exact up to rounding.
        let (now, later) = (controller_at(horizon, t), controller_at(horizon, t + eps));
        let (k0, f0) = (now.gain(), now.get("F"));
        let (k1, f1) = (later.gain(), later.get("F"));
        let names = ["K_x", "K_x_dot", "K_theta", "K_theta_dot", "F"];
        let before = k0.iter().chain([&f0]);
        let after = k1.iter().chain([&f1]);
        for ((name, a), b) in names.iter().zip(before).zip(after) {
            let d = partial(&now, name);
            let fd = (b - a) / eps;
            assert!(
                (d - fd).abs() < 1e-6 * (1.0 + fd.abs()),
                "d{name}/dt = {d}, difference {fd}"
            );
            assert_eq!(
                d == 0.0,
                horizon == 0.0,
                "horizon {horizon}: d{name}/dt = {d}"
            );
        }
    }
    // The plant does not depend on time.
    let plant = Fmu::new(Model::InvertedPendulum);
    plant.initialize();
    let outputs = ["x", "x_dot", "theta", "theta_dot", "E"];
    assert_eq!(plant.partials(&outputs, "time"), (fmi2OK, vec![0.0; 5]));
    // time is a known, never an unknown.
    let fmu = controller_at(0.0, 0.1);
    assert_eq!(fmu.partials(&["time"], "x").0, fmi2Error);
    fmu.assert_error_logged("fmi2GetDirectionalDerivative");
}
